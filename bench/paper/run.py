#!/usr/bin/env python3
"""The paper's evaluation (IV 2018, section IV), reproduced on held-out simulator seeds.

For every world and seed: the scenario is simulated, then its sorties are ingested in time order
(`perennial ingest`: offline localization, rich or observation session, summarization to the
budget after a rich session) into one map per budget. Before each sortie is ingested it is
localized against the map of its time with Omega(f_0, 1.0), Omega(f_rank, 0.2), Omega(f_rand, 0.2)
and Omega(f_orig, 0.2) (`perennial localize --policies`, r_obs against the f_0 run), and, for the r_obs figure,
f_rank and f_orig at sr 0.1 and 0.3 and f_rank at 0.2 on the rich sessions' co-observations only
(`frank:0.2:rich`), on the maps of the paper's budget. After the last sortie every sortie is localized again against
each final map (the paper's "regression"). Every figure goes to results.json; report.py turns it
into report.md and the plots.

The maps of different budgets are the same map until the unsummarized one first exceeds a budget
(a summarization under its budget keeps every landmark), so each budget's chain forks from the
unsummarized chain at that step and only what differs is computed.

Usage: bench/paper/run.py [--seeds 2 3 4] [--worlds city parking-lot] [--work DIR] [--out DIR]
                          [--jobs 2] [--stride 6] [--ingest-stride 2] [--keep]
Seed 1 is the development seed: the defaults report on seeds that no choice was tuned on.
"""
import argparse
import concurrent.futures
import json
import os
import shutil
import subprocess
import sys
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.environ.get("PERENNIAL_BIN", os.path.join(ROOT, "build", "bin", "perennial"))

# The paper's budgets (section IV-A), and None: no summarization.
BUDGETS = {"city": [None, 75000, 50000], "parking-lot": [None, 150000, 100000],
           # A smoke test of this script: at seed 1 and --ingest-stride 2 its first session has 7,098
           # landmarks and the night makes 7,791, so both budgets fork.
           "quick": [None, 7500, 6000]}
PAPER_BUDGET = {"city": 75000, "parking-lot": 150000, "quick": 7500}
# The four policies of the RMS figure, on every map of every step and on the final maps; r_obs of
# each against Omega(f_0, 1.0) (`perennial localize --policies`: per frame, against the f_0 run).
POLICIES = ["f0:1.0", "frank:0.2", "frand:0.2", "forig:0.2"]
# The r_obs figure's other runs (sr 0.1 and 0.3; f_rank on the rich sessions' co-observations
# only), on the maps of the paper's budget.
ROBS_EXTRA = ["frank:0.1", "frank:0.3", "forig:0.1", "forig:0.3", "frank:0.2:rich"]


def budget_name(budget):
    return "none" if budget is None else f"{budget // 1000}k"


class Runner:
    """Runs perennial commands, at most `jobs` at a time, and shows progress."""

    def __init__(self, jobs, log_dir):
        self.slots = threading.Semaphore(jobs)
        self.lock = threading.Lock()
        self.log_dir = log_dir
        self.done = 0
        self.seconds = 0.0
        self.start = time.time()

    def run(self, args, name):
        with self.slots:
            t0 = time.time()
            err_path = os.path.join(self.log_dir, name + ".err")
            with open(err_path, "w") as err:
                p = subprocess.run([BIN] + args, stdout=subprocess.PIPE, stderr=err, text=True)
            dt = time.time() - t0
        with self.lock:
            self.done += 1
            self.seconds += dt
            print(f"[{time.time() - self.start:7.0f} s] {self.done:5d} done, {name}: {dt:.1f} s", file=sys.stderr,
                  flush=True)
        if p.returncode != 0:
            with open(err_path) as f:
                tail = f.read()[-2000:]
            raise RuntimeError(f"perennial {' '.join(args)} failed ({p.returncode}):\n{tail}")
        return json.loads(p.stdout)


def summarize_localization(d):
    """What the report needs of one `perennial localize` result."""
    return {k: d.get(k) for k in ("iterations", "localized", "false_localized", "rms_gt_m", "rms_prior_m",
                                  "r_obs_vs_f0", "r_sel", "relocalizations", "ms_per_iteration")}


class World:
    def __init__(self, runner, world, seed, work, stride, ingest_stride):
        self.runner, self.world, self.seed = runner, world, seed
        self.dir = os.path.join(work, f"{world}_seed{seed}")
        self.stride, self.ingest_stride = stride, ingest_stride
        self.lock = threading.Lock()
        # steps[budget][k]: the ingest of sortie k into that budget's map, and what sortie k did
        # against the map before it ({policy: result}); shared steps are stored under each budget.
        self.steps = {budget_name(b): {} for b in BUDGETS[world]}
        self.maps = {}  # budget name -> per-session landmark counts after each rich step
        self.regression = {}
        self.pool = concurrent.futures.ThreadPoolExecutor(max_workers=16)

    def simulate(self):
        sim = os.path.join(self.dir, "sorties")
        if not os.path.exists(os.path.join(sim, "manifest.json")):
            shutil.rmtree(sim, ignore_errors=True)
            os.makedirs(self.dir, exist_ok=True)
            with self.runner.slots:
                subprocess.run([BIN, "simulate", "--scenario", self.world, "--seed", str(self.seed), "--out", sim,
                                "--quiet", "--no-sync"], check=True, stdout=subprocess.DEVNULL)
        self.sorties = sorted(os.path.join(sim, f) for f in os.listdir(sim) if f.startswith("sortie_"))

    def localize(self, map_path, k, policies, tag):
        """Sortie k against the map at map_path, each policy a run of one `perennial localize`."""
        args = ["localize", "--quiet", "--map", map_path, "--sortie", self.sorties[k], "--frames",
                f"::{self.stride}", "--policies", ",".join(policies)]
        out = self.runner.run(args, f"{self.world}{self.seed}_{tag}_{k:02d}_localize")
        return {name: summarize_localization(r) for name, r in out["policies"].items()}

    def map_info(self, map_path):
        p = subprocess.run([BIN, "map", "info", map_path], check=True, stdout=subprocess.PIPE, text=True)
        return json.loads(p.stdout)

    def chain(self, budget, start, map_path, shared_evaluation=None):
        """Sorties start.. into the map at map_path with `budget`; the unsummarized chain forks the
        others. shared_evaluation: sortie start's evaluation, done by the parent on the same map.
        Sortie k is evaluated on a copy of the map before k while k is ingested."""
        name = budget_name(budget)
        paper = PAPER_BUDGET[self.world]
        forks = []
        for k in range(start, len(self.sorties)):
            snapshot = os.path.join(self.dir, f"map_{name}_before_{k:02d}.db")
            evaluation = None
            if k == start and shared_evaluation is not None:
                evaluation = shared_evaluation
            elif os.path.exists(map_path):
                shutil.copyfile(map_path, snapshot)  # the writer is done: its WAL is checkpointed
                # This map is the paper budget's while that budget has not forked from it.
                extra = budget == paper or (budget is None and paper not in self.forked)
                evaluation = self.pool.submit(self.localize, snapshot, k, POLICIES + (ROBS_EXTRA if extra else []),
                                              name)
            args = ["ingest", "--quiet", "--map", map_path, "--sortie", self.sorties[k], "--frames",
                    f"::{self.ingest_stride}"]
            if budget is not None:
                args += ["--budget", str(budget)]
            ingest = self.runner.run(args, f"{self.world}{self.seed}_{name}_{k:02d}_ingest")
            info = self.map_info(map_path) if ingest["kind"] != "observation" else None
            if isinstance(evaluation, concurrent.futures.Future):
                evaluation = evaluation.result()
            with self.lock:
                self.steps[name][k] = {"sortie": os.path.basename(self.sorties[k])[:-5], "ingest": ingest,
                                       "evaluation": evaluation, "map": info}
                if budget is None:
                    for b in BUDGETS[self.world][1:]:
                        if b in self.forked or ingest["landmarks_total"] <= b:
                            continue
                        # Until now the map of budget b was this one; it differs from this step on.
                        self.forked.add(b)
                        fork_path = os.path.join(self.dir, f"map_{budget_name(b)}.db")
                        if k > 0:
                            shutil.copyfile(snapshot, fork_path)
                        for j in range(k):  # the unsummarized chain starts at 0
                            self.steps[budget_name(b)][j] = self.steps[name][j]
                        forks.append(self.pool.submit(self.chain, b, k, fork_path, evaluation))
            for suffix in ("", "-wal", "-shm"):  # what the reader left beside it too
                if os.path.exists(snapshot + suffix):
                    os.remove(snapshot + suffix)
        for f in forks:
            f.result()
        return map_path

    def run(self):
        self.simulate()
        self.forked = set()
        none_map = os.path.join(self.dir, "map_none.db")
        for suffix in ("-wal", "-shm", ""):
            if os.path.exists(none_map + suffix):
                os.remove(none_map + suffix)
        self.chain(None, 0, none_map)
        # Budgets the unsummarized map never exceeded: the same map throughout.
        finals = {"none": none_map}
        for b in BUDGETS[self.world][1:]:
            name = budget_name(b)
            if b in self.forked:
                finals[name] = os.path.join(self.dir, f"map_{name}.db")
            else:
                self.steps[name] = self.steps["none"]
                finals[name] = none_map
        # The regression: every sortie against each distinct final map, the four policies.
        distinct = {}
        for name, path in finals.items():
            distinct.setdefault(path, []).append(name)
        futures = {(path, k): self.pool.submit(self.localize, path, k, POLICIES, names[0] + "_final")
                   for path, names in distinct.items() for k in range(len(self.sorties))}
        for path, names in distinct.items():
            per_sortie = [futures[(path, k)].result() for k in range(len(self.sorties))]
            for name in names:
                self.regression[name] = per_sortie
        self.final_maps = {name: self.map_info(path) for name, path in finals.items()}
        self.same_as_unsummarized = [budget_name(b) for b in BUDGETS[self.world][1:] if b not in self.forked]
        return self.result()

    def result(self):
        return {"world": self.world, "seed": self.seed, "sorties": [os.path.basename(s)[:-5] for s in self.sorties],
                "stride": self.stride, "ingest_stride": self.ingest_stride,
                "steps": {b: [self.steps[b][k] for k in sorted(self.steps[b])] for b in self.steps},
                "regression": self.regression, "final_maps": self.final_maps,
                "same_as_unsummarized": self.same_as_unsummarized}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[2, 3, 4])
    parser.add_argument("--worlds", nargs="+", default=["city", "parking-lot"], choices=sorted(BUDGETS))
    parser.add_argument("--work", default=os.path.join(ROOT, "build", "paper"),
                        help="scenarios and maps (about 2.5 GB a world and seed; removed after each unless --keep)")
    parser.add_argument("--out", default=os.path.join(ROOT, "bench", "paper", "results"))
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    parser.add_argument("--stride", type=int, default=6,
                        help="localize every STRIDE-th frame of a sortie (6: 0.48 s, about 4 m in the City)")
    parser.add_argument("--ingest-stride", type=int, default=2, help="ingest every N-th frame of a sortie")
    parser.add_argument("--keep", action="store_true", help="keep the simulated sorties and maps")
    args = parser.parse_args()
    if 1 in args.seeds:
        print("run: seed 1 is the development seed; its figures are not held out", file=sys.stderr)
    if not os.access(BIN, os.X_OK):
        raise SystemExit(f"run: {BIN} is not built (cmake --build build)")
    os.makedirs(args.out, exist_ok=True)
    log_dir = os.path.join(args.work, "logs")
    os.makedirs(log_dir, exist_ok=True)
    runner = Runner(args.jobs, log_dir)
    commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "HEAD"], stdout=subprocess.PIPE, text=True).stdout.strip()
    dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--untracked-files=no"],
                           stdout=subprocess.PIPE, text=True).stdout.strip() != ""
    results = {"commit": commit, "dirty": dirty, "seeds": args.seeds, "worlds": args.worlds, "stride": args.stride,
               "ingest_stride": args.ingest_stride, "jobs": args.jobs, "runs": []}
    # Worlds and seeds run side by side so that the two cores stay busy while a chain waits on
    # its ingest; one world and seed at a time on disk per job.
    work_items = [(w, s) for w in args.worlds for s in args.seeds]  # the longest (City) first
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        def one(item):
            world = World(runner, item[0], item[1], args.work, args.stride, args.ingest_stride)
            result = world.run()
            if not args.keep:
                shutil.rmtree(world.dir, ignore_errors=True)
            return result
        for result in pool.map(one, work_items):
            results["runs"].append(result)
            with open(os.path.join(args.out, "results.json"), "w") as f:
                json.dump(results, f, indent=1)
    results["wall_seconds"] = time.time() - runner.start
    results["process_seconds"] = runner.seconds
    with open(os.path.join(args.out, "results.json"), "w") as f:
        json.dump(results, f, indent=1)
    print(f"run: {runner.done} commands, {results['wall_seconds']:.0f} s; {args.out}/results.json", file=sys.stderr)


if __name__ == "__main__":
    main()
