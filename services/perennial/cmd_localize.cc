// perennial localize --map MAP --sortie FILE [...]: the localization loop over a whole sortie.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <vector>

#include "commands.h"
#include "perennial/common/error.h"
#include "perennial/common/progress.h"
#include "perennial/eval/trajectory.h"
#include "perennial/features/sortie_features.h"
#include "perennial/io/recording.h"
#include "perennial/io/sortie.h"
#include "perennial/localization/messages.h"
#include "perennial/localization/sortie_localizer.h"
#include "perennial/map/map_store.h"

namespace perennial::cli {
namespace {

struct LocalizeArgs {
  std::string map;
  std::string sortie;
  std::string ranking = "frank";
  double sr = 0.2;
  size_t max_landmarks = 0;
  double radius = 30.0;
  std::string frames = "::";
  bool reference = false;
  bool without_observation_sessions = false;
  std::string policies;
  std::string out;
  std::string trajectory;
  std::string initial = "reference";
  int keypoints = features::ExtractorOptions{}.keypoints_per_rig;
  uint32_t downlink_budget = 0;
  bool quiet = false;
};

// One policy of --policies: RANKING:SR, or RANKING:SR:rich for --without-observation-sessions.
struct Policy {
  std::string name;
  localization::RankingFunction ranking = localization::RankingFunction::kRank;
  double sr = 0.2;
  bool without_observation_sessions = false;
};

std::vector<Policy> ParsePolicies(const std::string& text) {
  std::vector<Policy> out;
  std::stringstream list(text);
  std::string item;
  while (std::getline(list, item, ',')) {
    std::vector<std::string> parts;
    std::stringstream fields(item);
    for (std::string field; std::getline(fields, field, ':');) parts.push_back(field);
    const auto bad = [&](const std::string& why) {
      return InputError("--policies: '" + item + "' " + why + " (expected RANKING:SR or RANKING:SR:rich, e.g. frank:0.2)");
    };
    if (parts.size() < 2 || parts.size() > 3) throw bad("is not a policy");
    Policy p;
    p.name = item;
    try {
      p.ranking = localization::ParseRankingFunction(parts[0]);
    } catch (const InputError& e) {
      throw bad(std::string("names no ranking: ") + e.what());
    }
    size_t used = 0;
    try {
      p.sr = std::stod(parts[1], &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != parts[1].size() || !(p.sr > 0.0 && p.sr <= 1.0)) throw bad("has no selection ratio in (0, 1]");
    if (parts.size() == 3) {
      if (parts[2] != "rich") throw bad("has an unknown flag '" + parts[2] + "'");
      p.without_observation_sessions = true;
    }
    for (const Policy& q : out) {
      if (q.name == p.name) throw bad("is given twice");
    }
    out.push_back(p);
  }
  if (out.empty()) throw InputError("--policies: no policy given");
  return out;
}

void Run(const LocalizeArgs& args) {
  const std::vector<Policy> policies = args.policies.empty() ? std::vector<Policy>() : ParsePolicies(args.policies);
  if (!policies.empty() && (args.reference || !args.out.empty() || !args.trajectory.empty())) {
    throw InputError("--policies runs several localizations: --reference, --out and --trajectory are for one");
  }
  const map::MapStore store = map::MapStore::Open(args.map, map::OpenMode::kReadOnly);
  const map::Map map = store.Load();
  if (map.landmarks().empty()) throw InputError("map " + args.map + " holds no landmark: nothing to localize against");
  io::Sortie sortie = io::ReadSortie(args.sortie, io::ParseFrameSlice(args.frames));
  features::ExtractorOptions extractor;
  extractor.keypoints_per_rig = args.keypoints;
  features::ExtractSortieFeatures(&sortie, extractor, !args.quiet);

  localization::SortieLocalizerOptions options;
  options.selector.candidate_radius_m = args.radius;
  options.selector.ranker.function = localization::ParseRankingFunction(args.ranking);
  options.selector.ranker.selection.selection_ratio = args.sr;
  if (args.max_landmarks > 0) options.selector.ranker.selection.max_landmarks = args.max_landmarks;
  options.selector.ranker.observation_sessions = !args.without_observation_sessions;
  options.tracker.compute_reference = args.reference;
  options.initial = localization::ParseInitialPose(args.initial);
  options.downlink_budget = args.downlink_budget;

  if (!policies.empty()) {
    // One map load and one decode for all of them; each policy is a run of its own. The first
    // f0:1.0 runs first: it is the others' r_obs reference.
    const auto localize = [&](const Policy& p) {
      localization::SortieLocalizerOptions o = options;
      o.selector.ranker.function = p.ranking;
      o.selector.ranker.selection.selection_ratio = p.sr;
      o.selector.ranker.observation_sessions = !p.without_observation_sessions;
      ProgressPrinter progress(!args.quiet);
      o.progress = progress.Callback();
      localization::SortieLocalization run = localization::LocalizeSortie(map, sortie, o);
      progress.Finish();
      return run;
    };
    const auto reference = std::find_if(policies.begin(), policies.end(), [](const Policy& p) {
      return p.ranking == localization::RankingFunction::kF0 && p.sr == 1.0;
    });
    std::optional<localization::SortieLocalization> f0;
    if (reference != policies.end()) f0 = localize(*reference);
    nlohmann::json out = nlohmann::json::object();
    for (auto p = policies.begin(); p != policies.end(); ++p) {
      const localization::SortieLocalization run = p == reference ? *f0 : localize(*p);
      nlohmann::json j = LocalizationJson(run);
      const auto ratio = f0 ? localization::ObservationRatioAgainst(run, *f0) : std::nullopt;
      j["r_obs_vs_f0"] = ratio ? nlohmann::json(*ratio) : nlohmann::json();
      out[p->name] = j;
    }
    PrintJson({{"frames", sortie.frames.size()}, {"policies", out}});
    return;
  }

  // What the downlink carried: the cache updates as the selector sent them.
  uint64_t downlink_bytes = 0, records = 0, deferred = 0;
  options.on_selection = [&](const localization::SelectionRequest&, const localization::Selection& selection) {
    downlink_bytes += msg::Encode(localization::ToMessage(selection, "vehicle", 0)).size();
    records += selection.update.records.size();
    deferred += selection.update.deferred;
  };
  ProgressPrinter progress(!args.quiet);
  options.progress = progress.Callback();
  const localization::SortieLocalization run = localization::LocalizeSortie(map, sortie, options);
  progress.Finish();

  nlohmann::json result = LocalizationJson(run);
  // The sortie's duration at its frame rate: n frames span n periods.
  const size_t n = sortie.frames.size();
  const double seconds =
      n > 1 ? 1e-9 * static_cast<double>(sortie.frames.back().stamp_ns - sortie.frames.front().stamp_ns) *
                  static_cast<double>(n) / static_cast<double>(n - 1)
            : 0.0;
  result["downlink"] = {{"budget_bytes_per_s", args.downlink_budget},
                        {"payload_bytes", downlink_bytes},
                        {"bytes_per_s", seconds > 0 ? static_cast<double>(downlink_bytes) / seconds : 0.0},
                        {"records", records},
                        {"deferred", deferred}};
  if (!args.trajectory.empty()) eval::WriteTumTrajectory(std::filesystem::path(args.trajectory), run.estimate);
  if (!args.out.empty()) {
    nlohmann::json doc = result;
    doc["records"] = LocalizationRecords(run);
    std::ofstream(args.out) << doc.dump(1) << '\n';
  }
  PrintJson(result);
}

}  // namespace

nlohmann::json LocalizationJson(const localization::SortieLocalization& run) {
  const auto or_null = [](const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(); };
  nlohmann::json doc = {{"iterations", run.iterations.size()},
                        {"localized", run.localized},
                        {"relocalizations", run.relocalizations},
                        {"verified", run.verified},
                        {"false_localized", run.false_localized ? nlohmann::json(*run.false_localized) : nlohmann::json()},
                        {"rms_prior_m", FiniteOrNull(run.rms_prior_m)},
                        {"rms_gt_m", FiniteOrNull(run.rms_gt_m)},
                        {"r_obs", or_null(run.r_obs)},
                        {"r_sel", or_null(run.r_sel)},
                        {"ms_per_iteration", run.ms_per_iteration}};
  if (run.selection_ms_per_iteration) doc["selection_ms_per_iteration"] = *run.selection_ms_per_iteration;
  return doc;
}

nlohmann::json LocalizationRecords(const localization::SortieLocalization& run) {
  nlohmann::json records = nlohmann::json::array();
  for (const localization::SortieIteration& it : run.iterations) {
    const localization::IterationResult& r = it.result;
    records.push_back(
        {{"frame", it.frame_index}, {"stamp_ns", r.stamp_ns}, {"localized", r.localized},
         {"relocalization", r.relocalization}, {"verified", r.verified}, {"status", r.status}, {"candidates", r.candidates},
         {"selected", r.selected}, {"matches", r.matches}, {"inliers", r.inliers},
         {"reference_inliers", r.reference_inliers ? nlohmann::json(*r.reference_inliers) : nlohmann::json()},
         {"prior_error_m", (r.prior_map_from_body.translation - r.map_from_body.translation).norm()},
         {"gt_error_m", it.ground_truth ? nlohmann::json((r.map_from_body.translation - it.ground_truth->translation).norm())
                                        : nlohmann::json()},
         {"seconds", r.seconds}});
  }
  return records;
}

void RegisterLocalizeCommands(CLI::App& app) {
  auto args = std::make_shared<LocalizeArgs>();
  CLI::App* cmd = app.add_subcommand(
      "localize", "Localize a sortie against a map with appearance-based landmark selection; prints metrics as JSON");
  cmd->add_option("--map", args->map, "Map store (SQLite)")->required();
  cmd->add_option("--sortie", args->sortie,
                  "Recording (MCAP) with /rig and /features or camera images; /odometry/wheel and /ground_truth/pose "
                  "when it has them")
      ->required();
  cmd->add_option("--initial-pose", args->initial,
                  "gnss (relocalize around the recording's first /gnss/fix, check every pose against the fixes; the "
                  "whole map without fixes), reference (track the first frame from the recording's /reference/pose, "
                  "GNSS/INS; else its ground truth), ground-truth (track it from its ground-truth pose) or "
                  "relocalize (against the whole map, no GNSS)")
      ->capture_default_str();
  cmd->add_option("--keypoints", args->keypoints, "Keypoints per rig when features are extracted from images, split evenly over its cameras")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--ranking", args->ranking, "f0, frand, forig or frank")->capture_default_str();
  cmd->add_option("--sr", args->sr, "Selection ratio of Omega(f, sr, m)")->capture_default_str();
  cmd->add_option("--max-landmarks", args->max_landmarks, "m of Omega(f, sr, m) (0: no cap)")->capture_default_str();
  cmd->add_option("--downlink-budget", args->downlink_budget,
                  "The vehicle's downlink budget for the selector's answers, bytes/s (0: none)")
      ->capture_default_str();
  cmd->add_option("--radius", args->radius, "Candidate radius around the prior (m)")->capture_default_str();
  cmd->add_option("--frames", args->frames, "START:END[:STEP] slice of the frame indices (Python's meaning)")
      ->capture_default_str();
  cmd->add_flag("--reference", args->reference, "Also solve each iteration with Omega(f0, 1.0) for r_obs");
  cmd->add_flag("--without-observation-sessions", args->without_observation_sessions,
                "Rank on the rich sessions' co-observations only (Z_l without observation sessions)");
  cmd->add_option("--policies", args->policies,
                  "Several runs on one map load, e.g. f0:1.0,frank:0.2,frank:0.2:rich (RANKING:SR[:rich], rich: "
                  "--without-observation-sessions); prints each run's metrics, with r_obs_vs_f0 when f0:1.0 is one of them");
  cmd->add_option("--out", args->out, "Write the result with per-iteration records to this JSON file");
  cmd->add_option("--trajectory", args->trajectory, "Write the estimated trajectory (TUM) to this file");
  cmd->add_flag("--quiet", args->quiet, "No progress on stderr");
  cmd->callback([args] { Run(*args); });
}

}  // namespace perennial::cli
