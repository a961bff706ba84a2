// The summarization ILP at the scale of the paper's Parking Lot map: a synthetic map (default
// 350k landmarks, 10k vertices, 3 rich + 2 observation sessions, ~5M observations) summarized to
// a budget (default 150k) by
//   - CBC (exact MILP under a time limit): wall time against the limit, objective, bound, gap;
//   - Ipopt (relaxation + rounding and repair): time, gap to its own bound and to CBC's;
//   - CBC on spatial blocks (SummarizerOptions::block_columns, "blocks"): the same, and its
//     objective against the monolithic CBC's bound when that ran (--cbc-time-limit);
//   - lp_solve 5.5 (the solver of the maplab peer) on the same formulation, with set_timeout:
//     time, objective, and the ratios to CBC.
// Every selection is checked against the exact ILP: exactly the budget kept, and its objective
// recomputed with Evaluate from the kept ids. Prints a table on stderr and a JSON summary on
// stdout (and to --json when given). Figures and commands: bench/summarization/README.md.
//
// Targets: CBC gap < 0.5 % within 60 s on 350k -> 150k; at fleet scale (1M -> 350k, and 350k ->
// 150k at b = 300) a gap <= 0.1 % within 30 s.
#include <time.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/map/invariants.h"
#include "perennial/map/synthetic.h"
#include "perennial/summarization/problem.h"
#include "perennial/summarization/summarizer.h"

#ifdef PERENNIAL_HAVE_LPSOLVE
#include <lp_lib.h>
#endif

namespace {

namespace map = perennial::map;
namespace summ = perennial::summarization;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

double CpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }


// How the cost q shapes the selection: mean |Z_l| and observation count of kept vs removed.
nlohmann::json SelectionProfile(const map::Map& m, const summ::SummarizationResult& r) {
  double z_kept = 0, z_removed = 0, o_kept = 0, o_removed = 0;
  for (const map::LandmarkId id : r.kept) {
    const uint32_t i = m.LandmarkIndex(id);
    z_kept += static_cast<double>(m.SessionsObserving(i).size());
    o_kept += static_cast<double>(m.TotalObservationCount(i));
  }
  for (const map::LandmarkId id : r.removed) {
    const uint32_t i = m.LandmarkIndex(id);
    z_removed += static_cast<double>(m.SessionsObserving(i).size());
    o_removed += static_cast<double>(m.TotalObservationCount(i));
  }
  const double nk = std::max<double>(1.0, static_cast<double>(r.kept.size()));
  const double nr = std::max<double>(1.0, static_cast<double>(r.removed.size()));
  return {{"mean_sessions_kept", z_kept / nk},
          {"mean_sessions_removed", z_removed / nr},
          {"mean_observations_kept", o_kept / nk},
          {"mean_observations_removed", o_removed / nr}};
}

// The result as a selection of the instance's columns, checked against the exact ILP: exactly the
// budget kept, and the objective the result reports is that of its kept ids (Evaluate).
void CheckSelection(const map::Map& m, const summ::SummarizationProblem& p,
                    const summ::SummarizationResult& r) {
  std::vector<uint8_t> keep(p.num_columns(), 0);
  for (const map::LandmarkId id : r.kept) keep[m.LandmarkIndex(id)] = 1;
  const summ::Evaluation e = summ::Evaluate(p, keep);
  if (e.kept != p.budget || r.kept.size() + r.removed.size() != p.num_columns()) {
    throw perennial::InvariantError("bench_summarization: " + std::to_string(e.kept) +
                                    " landmarks kept for a budget of " + std::to_string(p.budget));
  }
  // Both are the same sum over the same selection, in another order: 1e-9 relative is rounding.
  if (std::abs(e.objective - r.objective) > 1e-9 * std::max(1.0, std::abs(e.objective)) ||
      e.total_slack != r.total_slack) {
    throw perennial::InvariantError("bench_summarization: the reported objective is not the selection's");
  }
}

nlohmann::json ResultJson(const summ::SummarizationResult& r, double cpu_s) {
  return {{"status", std::string(summ::StatusName(r.status))},
          {"message", r.message},
          {"seconds", r.solve_seconds},
          {"cpu_seconds", cpu_s},
          {"objective", Num(r.objective)},
          {"score", Num(r.score)},
          {"bound", Num(r.bound)},
          {"gap", Num(r.gap)},
          {"relaxation_objective", Num(r.relaxation_objective)},
          {"total_slack", r.total_slack},
          {"vertices_short", r.vertices_short},
          {"repair_swaps", r.repair_swaps},
          {"kept", r.kept.size()}};
}

#ifdef PERENNIAL_HAVE_LPSOLVE
// The same formulation in lp_solve: binary x, integer 0 <= ζ_j <= r_j, Σx = n, A x + ζ >= r.
nlohmann::json RunLpSolve(const summ::SummarizationProblem& p, double time_limit_s, double mip_gap,
                          bool verbose) {
  const Clock::time_point start = Clock::now();
  const double cpu0 = CpuSeconds();
  const int rows = static_cast<int>(p.num_rows() + 1);
  lprec* lp = make_lp(rows, 0);
  if (lp == nullptr) throw perennial::Error("lp_solve: make_lp failed");
  set_verbose(lp, verbose ? NORMAL : NEUTRAL);
  std::vector<double> values;
  std::vector<int> rownos;
  for (uint32_t i = 0; i < p.num_columns(); ++i) {
    values.assign(1, p.cost[i]);
    rownos.assign(1, 0);  // row 0: the objective
    values.push_back(1.0);
    rownos.push_back(1);  // row 1: the budget
    for (const uint32_t j : p.Column(i)) {
      values.push_back(1.0);
      rownos.push_back(static_cast<int>(j + 2));
    }
    add_columnex(lp, static_cast<int>(values.size()), values.data(), rownos.data());
  }
  for (uint32_t j = 0; j < p.num_rows(); ++j) {
    double v[2] = {p.slack_cost, 1.0};
    int r[2] = {0, static_cast<int>(j + 2)};
    add_columnex(lp, 2, v, r);
  }
  set_constr_type(lp, 1, EQ);
  set_rh(lp, 1, static_cast<double>(p.budget));
  for (uint32_t j = 0; j < p.num_rows(); ++j) {
    set_constr_type(lp, static_cast<int>(j + 2), GE);
    set_rh(lp, static_cast<int>(j + 2), p.rhs[j]);
  }
  for (uint32_t i = 0; i < p.num_columns(); ++i) set_binary(lp, static_cast<int>(i + 1), TRUE);
  for (uint32_t j = 0; j < p.num_rows(); ++j) {
    const int col = static_cast<int>(p.num_columns() + j + 1);
    set_int(lp, col, TRUE);
    set_upbo(lp, col, p.rhs[j]);
  }
  set_minim(lp);
  set_mip_gap(lp, FALSE, mip_gap);
  const double remaining = std::max(1.0, time_limit_s - Seconds(start));
  set_timeout(lp, static_cast<long>(std::ceil(remaining)));
  const double build_s = Seconds(start);
  const int ret = solve(lp);
  const double seconds = Seconds(start);
  nlohmann::json out = {{"return_code", ret}, {"build_seconds", build_s}, {"seconds", seconds},
                        {"cpu_seconds", CpuSeconds() - cpu0}};
  const char* names[] = {"optimal", "suboptimal", "infeasible", "unbounded", "degenerate",
                         "numfailure", "userabort", "timeout"};
  out["status"] = ret >= 0 && ret <= 7 ? names[ret] : std::to_string(ret);
  if (ret == OPTIMAL || ret == SUBOPTIMAL || ret == PRESOLVED) {
    std::vector<double> x(p.num_columns() + p.num_rows());
    get_variables(lp, x.data());
    std::vector<uint8_t> keep(p.num_columns());
    for (uint32_t i = 0; i < p.num_columns(); ++i) keep[i] = x[i] > 0.5 ? 1 : 0;
    const summ::Evaluation e = summ::Evaluate(p, keep);
    out["objective"] = e.objective;
    out["solver_objective"] = get_objective(lp);
    out["kept"] = e.kept;
    out["total_slack"] = e.total_slack;
    out["vertices_short"] = e.rows_short;
  } else {
    out["objective"] = nullptr;
  }
  delete_lp(lp);
  return out;
}
#endif

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Summarization ILP benchmark: CBC, Ipopt + rounding, lp_solve (peer)"};
  map::SyntheticMapOptions mo;
  uint64_t budget = 150000;
  double time_limit_s = 60.0;
  uint32_t b = 30;
  std::string solvers = "cbc,blocks,ipopt,lpsolve";
  double cbc_time_limit_s = 0.0;
  double mip_gap = summ::SummarizerOptions{}.mip_gap;
  uint32_t block_columns = summ::SummarizerOptions{}.block_columns;
  std::string json_path;
  bool verbose = false;
  bool check = false;
  std::vector<std::string> cbc_params;
  app.add_option("--landmarks", mo.num_landmarks, "landmarks of the synthetic map")->capture_default_str();
  app.add_option("--vertices", mo.num_vertices, "vertices over all rich sessions")->capture_default_str();
  app.add_option("--rich-sessions", mo.num_rich_sessions)->capture_default_str();
  app.add_option("--observation-sessions", mo.num_observation_sessions)->capture_default_str();
  app.add_option("--seed", mo.seed)->capture_default_str();
  app.add_option("--budget", budget, "landmarks to keep")->capture_default_str();
  app.add_option("--time-limit", time_limit_s, "per-solver time limit, seconds")->capture_default_str();
  app.add_option("--min-per-vertex", b, "b")->capture_default_str();
  app.add_option("--solvers", solvers, "comma-separated: cbc, blocks, ipopt, lpsolve")->capture_default_str();
  app.add_option("--mip-gap", mip_gap, "relative gap at which CBC (and lp_solve) stop")->capture_default_str();
  app.add_option("--cbc-time-limit", cbc_time_limit_s,
                 "time limit of the monolithic CBC, seconds (0: --time-limit)")->capture_default_str();
  app.add_option("--block-columns", block_columns, "landmarks per block of \"blocks\"")->capture_default_str();
  app.add_option("--json", json_path, "also write the JSON summary here");
  app.add_option("--cbc-param", cbc_params, "extra CBC parameter name=value (repeatable)");
  app.add_flag("--verbose", verbose, "solver logs");
  app.add_flag("--check-invariants", check, "run CheckInvariants on the generated map");
  CLI11_PARSE(app, argc, argv);
  const auto wants = [&](const std::string& s) {
    std::stringstream ss(solvers);
    std::string item;
    while (std::getline(ss, item, ',')) {
      if (item == s) return true;
    }
    return false;
  };

  try {
    Clock::time_point t = Clock::now();
    const map::Map m = map::SyntheticMapInMemory(mo);
    const double generate_s = Seconds(t);
    if (check) map::CheckInvariants(m);
    std::fprintf(stderr, "map: %zu landmarks, %zu vertices, %zu observations, %zu marks (%.1f s)\n",
                 m.landmarks().size(), m.vertices().size(), m.observations().size(),
                 m.marks().size(), generate_s);

    summ::SummarizerOptions so;
    so.problem.budget = budget;
    so.problem.min_landmarks_per_vertex = b;
    so.time_limit_s = time_limit_s;
    so.mip_gap = mip_gap;
    so.verbose = verbose;
    for (const std::string& kv : cbc_params) {
      const size_t eq = kv.find('=');
      if (eq == std::string::npos) throw perennial::InputError("--cbc-param wants name=value: " + kv);
      so.cbc_parameters.emplace_back(kv.substr(0, eq), kv.substr(eq + 1));
    }
    t = Clock::now();
    const summ::SummarizationProblem p = summ::BuildProblem(m, so.problem);
    const double build_s = Seconds(t);
    std::vector<map::LandmarkId> ids;
    for (const map::Landmark& l : m.landmarks()) ids.push_back(l.id);
    const double trivial_bound = summ::LagrangianBound(p, {});
    std::fprintf(stderr, "instance: %u columns, %u rows, %llu non-zeros (built in %.2f s)\n",
                 p.num_columns(), p.num_rows(), static_cast<unsigned long long>(p.num_nonzeros()),
                 build_s);

    nlohmann::json doc = {
        {"instance",
         {{"landmarks", m.landmarks().size()},
          {"vertices", m.vertices().size()},
          {"observations", m.observations().size()},
          {"marks", m.marks().size()},
          {"rich_sessions", mo.num_rich_sessions},
          {"observation_sessions", mo.num_observation_sessions},
          {"rows", p.num_rows()},
          {"nonzeros", p.num_nonzeros()},
          {"budget", budget},
          {"min_per_vertex", b},
          {"slack_cost", so.problem.slack_cost},
          {"time_limit_s", time_limit_s},
          {"mip_gap", mip_gap},
          {"generate_seconds", generate_s},
          {"build_seconds", build_s},
          {"zero_multiplier_bound", trivial_bound}}}};

    {
      // The rounding heuristic alone (from -q): what CBC starts from, and what certify_start
      // returns without CBC when the zero-multiplier bound proves it.
      t = Clock::now();
      std::vector<double> by_cost(p.num_columns());
      for (uint32_t i = 0; i < p.num_columns(); ++i) by_cost[i] = -p.cost[i];
      summ::RepairStats stats;
      const summ::Evaluation e = summ::Evaluate(p, summ::RoundAndRepair(p, by_cost, &stats));
      const double s = Seconds(t);
      doc["heuristic"] = {{"seconds", s},
                          {"objective", e.objective},
                          {"gap_to_zero_multiplier_bound", (e.objective - trivial_bound) / std::abs(trivial_bound)},
                          {"total_slack", e.total_slack},
                          {"coverage_swaps", stats.coverage_swaps},
                          {"score_swaps", stats.score_swaps}};
      std::fprintf(stderr, "heuristic            %8.2f s  objective %.6f  gap to zero-multiplier bound %.5f %%\n", s,
                   e.objective, 100 * (e.objective - trivial_bound) / std::abs(trivial_bound));
    }
    // CBC itself is measured: the certified shortcut of Summarize is switched off.
    so.certify_start = false;
    double cbc_objective = std::nan("");
    double cbc_bound = std::nan("");
    double cbc_seconds = std::nan("");
    if (wants("cbc")) {
      so.solver = summ::SummarizerSolver::kCbc;
      so.block_columns = 0;  // the monolithic MILP
      if (cbc_time_limit_s > 0.0) so.time_limit_s = cbc_time_limit_s;
      const double cpu0 = CpuSeconds();
      const summ::SummarizationResult r = summ::Summarize(p, ids, 0, so);
      const double cpu_s = CpuSeconds() - cpu0;
      so.time_limit_s = time_limit_s;
      CheckSelection(m, p, r);
      doc["cbc"] = ResultJson(r, cpu_s);
      doc["cbc"]["selection"] = SelectionProfile(m, r);
      // The limit is a promise about the wall clock of the whole call (the rounding heuristic,
      // the root LP and branch and cut): how far past it did the call end?
      const double cbc_limit = cbc_time_limit_s > 0.0 ? cbc_time_limit_s : time_limit_s;
      doc["cbc"]["time_limit_s"] = cbc_limit;
      doc["cbc"]["seconds_over_limit"] = r.solve_seconds - cbc_limit;
      cbc_objective = r.objective;
      cbc_bound = r.bound;
      cbc_seconds = r.solve_seconds;
      std::fprintf(stderr,
                   "cbc     %-18s %8.2f s wall (limit %.0f s, %+.2f s; cpu %.2f s)  objective %.6f  bound %.6f  "
                   "gap %.5f %%  slack %llu\n        %s\n",
                   std::string(summ::StatusName(r.status)).c_str(), r.solve_seconds, cbc_limit,
                   r.solve_seconds - cbc_limit, cpu_s, r.objective, r.bound, 100 * r.gap,
                   static_cast<unsigned long long>(r.total_slack), r.message.c_str());
    }
    if (wants("blocks")) {
      so.solver = summ::SummarizerSolver::kCbc;
      so.block_columns = block_columns;
      const double cpu0 = CpuSeconds();
      const summ::SummarizationResult r = summ::Summarize(p, ids, 0, so);
      const double cpu_s = CpuSeconds() - cpu0;
      so.block_columns = 0;
      CheckSelection(m, p, r);
      doc["blocks"] = ResultJson(r, cpu_s);
      doc["blocks"]["block_columns"] = block_columns;
      doc["blocks"]["time_limit_s"] = time_limit_s;
      doc["blocks"]["seconds_over_limit"] = r.solve_seconds - time_limit_s;
      std::string vs_monolithic;
      if (std::isfinite(cbc_bound)) {
        // The decomposition's selection against the bound of the whole problem that the
        // monolithic CBC proved (its root LP bound, raised by branch and cut when that finished).
        const double gap = (r.objective - cbc_bound) / std::abs(cbc_bound);
        doc["blocks"]["monolithic_bound"] = cbc_bound;
        doc["blocks"]["gap_to_monolithic_bound"] = gap;
        doc["blocks"]["objective_minus_monolithic_objective"] = r.objective - cbc_objective;
        doc["blocks"]["own_bound_below_monolithic_bound"] = (cbc_bound - r.bound) / std::abs(cbc_bound);
        char text[160];
        std::snprintf(text, sizeof(text), "  gap to the monolithic bound %.5f %% (own bound %.5f %% below it)",
                      100 * gap, 100 * (cbc_bound - r.bound) / std::abs(cbc_bound));
        vs_monolithic = text;
      }
      std::fprintf(stderr,
                   "blocks  %-18s %8.2f s wall (limit %.0f s, %+.2f s; cpu %.2f s)  objective %.6f  bound %.6f  "
                   "gap %.5f %%  slack %llu%s\n        %s\n",
                   std::string(summ::StatusName(r.status)).c_str(), r.solve_seconds, time_limit_s,
                   r.solve_seconds - time_limit_s, cpu_s, r.objective, r.bound, 100 * r.gap,
                   static_cast<unsigned long long>(r.total_slack), vs_monolithic.c_str(), r.message.c_str());
    }
    if (wants("ipopt")) {
      so.solver = summ::SummarizerSolver::kIpopt;
      const double cpu0 = CpuSeconds();
      const summ::SummarizationResult r = summ::Summarize(p, ids, 0, so);
      doc["ipopt"] = ResultJson(r, CpuSeconds() - cpu0);
      CheckSelection(m, p, r);
      if (std::isfinite(cbc_objective)) {
        doc["ipopt"]["gap_to_cbc_objective"] = (r.objective - cbc_objective) / std::abs(cbc_objective);
        const double best_bound = std::max(cbc_bound, r.bound);
        doc["ipopt"]["gap_to_best_bound"] = (r.objective - best_bound) / std::abs(best_bound);
        doc["ipopt"]["time_ratio_to_cbc"] = r.solve_seconds / cbc_seconds;
      }
      std::fprintf(stderr, "ipopt   %-18s %8.2f s  objective %.6f  bound %.6f  gap %.5f %%  slack %llu  (relaxation %.6f)\n",
                   std::string(summ::StatusName(r.status)).c_str(), r.solve_seconds, r.objective,
                   r.bound, 100 * r.gap, static_cast<unsigned long long>(r.total_slack),
                   r.relaxation_objective);
    }
    if (wants("lpsolve")) {
#ifdef PERENNIAL_HAVE_LPSOLVE
      nlohmann::json lps = RunLpSolve(p, time_limit_s, so.mip_gap, verbose);
      if (lps["objective"].is_number()) {
        const double obj = lps["objective"].get<double>();
        lps["gap_to_zero_multiplier_bound"] = (obj - trivial_bound) / std::abs(trivial_bound);
        if (std::isfinite(cbc_objective)) {
          lps["objective_ratio_to_cbc"] = obj / cbc_objective;
          lps["gap_to_cbc_bound"] = (obj - cbc_bound) / std::abs(cbc_bound);
        }
      }
      if (std::isfinite(cbc_seconds)) lps["time_ratio_to_cbc"] = lps["seconds"].get<double>() / cbc_seconds;
      std::fprintf(stderr, "lpsolve %-18s %8.2f s  objective %s\n", lps["status"].get<std::string>().c_str(),
                   lps["seconds"].get<double>(), lps["objective"].dump().c_str());
      doc["lpsolve"] = lps;
#else
      doc["lpsolve"] = {{"status", "not built (liblpsolve55-dev missing)"}};
#endif
    }
    const std::string text = doc.dump(2);
    std::printf("%s\n", text.c_str());
    if (!json_path.empty()) std::ofstream(json_path) << text << "\n";
  } catch (const perennial::Error& e) {
    std::fprintf(stderr, "bench_summarization: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
