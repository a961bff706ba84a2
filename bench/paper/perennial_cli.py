"""The `perennial` binary as the bench/paper scripts call it: one command, timed, its JSON output."""
import json
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.environ.get("PERENNIAL_BIN", os.path.join(ROOT, "build", "bin", "perennial"))


def perennial(args, what, script):
    """Runs `perennial ARGS`, prints how long `what` took under `script`'s name, exits on failure."""
    t0 = time.time()
    p = subprocess.run([BIN] + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    print(f"{script}: {what}: {time.time() - t0:.1f} s", file=sys.stderr, flush=True)
    if p.returncode != 0:
        raise SystemExit(f"{script}: perennial {' '.join(args)} failed:\n{p.stderr[-2000:]}")
    return json.loads(p.stdout) if p.stdout.strip() else None
