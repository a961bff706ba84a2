// perennial traj ape|rpe: trajectory errors against a reference, as the evo tool computes them.
#include <cmath>
#include <memory>
#include <optional>
#include <string>

#include "commands.h"
#include "perennial/common/error.h"
#include "perennial/eval/trajectory.h"
#include "perennial/eval/trajectory_metrics.h"

namespace perennial::cli {
namespace {

// Arguments shared by ape and rpe.
struct TrajArgs {
  std::string reference;
  std::string estimate;
  std::string alignment = "none";
  std::string reference_format;  // empty: detect
  std::string estimate_format;
  std::string reference_times;
  std::string estimate_times;
  double max_difference_s = 0.01;
  double offset_s = 0.0;
};

void AddCommonOptions(CLI::App* cmd, TrajArgs* args) {
  cmd->add_option("REF", args->reference, "reference trajectory (TUM or KITTI)")->required();
  cmd->add_option("EST", args->estimate, "estimated trajectory (TUM or KITTI)")->required();
  cmd->add_option("--align", args->alignment,
                  "align the estimate to the reference first (Umeyama on the positions)")
      ->check(CLI::IsMember({"none", "se3", "sim3"}))
      ->capture_default_str();
  cmd->add_option("--ref-format", args->reference_format,
                  "format of REF; detected from the field count when omitted")
      ->check(CLI::IsMember({"tum", "kitti"}));
  cmd->add_option("--est-format", args->estimate_format,
                  "format of EST; detected from the field count when omitted")
      ->check(CLI::IsMember({"tum", "kitti"}));
  cmd->add_option("--ref-times", args->reference_times,
                  "times file (s, one per line) for a KITTI REF; without, KITTI is matched by index");
  cmd->add_option("--est-times", args->estimate_times, "times file for a KITTI EST");
  cmd->add_option("--max-diff", args->max_difference_s,
                  "largest time difference (s) of an associated pair")
      ->capture_default_str();
  cmd->add_option("--offset", args->offset_s, "time offset (s) added to EST's stamps")
      ->capture_default_str();
}

eval::Trajectory Load(const std::string& path, const std::string& format, const std::string& times) {
  std::optional<eval::TrajectoryFormat> parsed;
  if (!format.empty()) parsed = eval::TrajectoryFormatFromName(format);
  std::optional<std::filesystem::path> times_path;
  if (!times.empty()) times_path = times;
  return eval::ReadTrajectory(path, parsed, times_path);
}

int64_t SecondsToNs(double seconds, const char* what) {
  if (!std::isfinite(seconds) || std::abs(seconds) > 9.2e9) {
    throw InputError(std::string(what) + " must be a finite number of seconds");
  }
  return std::llround(seconds * 1e9);
}

eval::AssociationOptions Association(const TrajArgs& args) {
  eval::AssociationOptions options;
  options.max_difference_ns = SecondsToNs(args.max_difference_s, "--max-diff");
  options.estimate_offset_ns = SecondsToNs(args.offset_s, "--offset");
  return options;
}

nlohmann::json StatisticsJson(const eval::ErrorStatistics& s) {
  return {{"rmse", s.rmse}, {"mean", s.mean}, {"median", s.median}, {"std", s.std},
          {"min", s.min},   {"max", s.max},   {"sse", s.sse},       {"n", s.n}};
}

}  // namespace

void RegisterTrajCommands(CLI::App& app) {
  CLI::App* traj = app.add_subcommand("traj", "Trajectory formats and errors (TUM, KITTI)");
  traj->require_subcommand(1);

  auto ape_args = std::make_shared<TrajArgs>();
  CLI::App* ape = traj->add_subcommand(
      "ape", "absolute pose error of the translation part (m), as evo_ape; prints JSON");
  AddCommonOptions(ape, ape_args.get());
  ape->callback([ape_args] {
    const TrajArgs& args = *ape_args;
    const eval::Trajectory reference = Load(args.reference, args.reference_format, args.reference_times);
    const eval::Trajectory estimate = Load(args.estimate, args.estimate_format, args.estimate_times);
    eval::ApeOptions options;
    options.alignment = *eval::AlignmentFromName(args.alignment);
    options.association = Association(args);
    const eval::ApeResult result = eval::ComputeApe(reference, estimate, options);
    PrintJson(StatisticsJson(result.statistics));
  });

  auto rpe_args = std::make_shared<TrajArgs>();
  auto delta = std::make_shared<int>(1);
  auto all_pairs = std::make_shared<bool>(false);
  CLI::App* rpe = traj->add_subcommand(
      "rpe", "relative pose error of the translation part (m) over DELTA frames, as evo_rpe");
  AddCommonOptions(rpe, rpe_args.get());
  rpe->add_option("--delta", *delta, "frames between the two poses of a pair")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  rpe->add_flag("--all-pairs", *all_pairs,
                "every pair (i, i + delta) instead of consecutive non-overlapping ones");
  rpe->callback([rpe_args, delta, all_pairs] {
    const TrajArgs& args = *rpe_args;
    const eval::Trajectory reference = Load(args.reference, args.reference_format, args.reference_times);
    const eval::Trajectory estimate = Load(args.estimate, args.estimate_format, args.estimate_times);
    eval::RpeOptions options;
    options.alignment = *eval::AlignmentFromName(args.alignment);
    options.association = Association(args);
    options.delta = *delta;
    options.all_pairs = *all_pairs;
    PrintJson(StatisticsJson(eval::ComputeRpe(reference, estimate, options).statistics));
  });
}

}  // namespace perennial::cli
