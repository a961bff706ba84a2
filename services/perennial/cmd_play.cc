// perennial play --sortie FILE --vehicle ID [--rate R | --step]: the vehicle's sensors from a
// recording, through the mesh, and the vehicle's pose estimates collected as `perennial localize`
// reports them, plus the downlink and the latency.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <thread>

#include "commands.h"
#include "vehicle_link.h"
#include "perennial/common/error.h"
#include "perennial/dds/topics.h"
#include "perennial/io/sortie.h"
#include "perennial/localization/messages.h"
#include "perennial/localization/sortie_localizer.h"

namespace perennial::cli {
namespace {

using Clock = std::chrono::steady_clock;

struct PlayArgs {
  std::string sortie;
  std::string vehicle;
  double rate = 1.0;
  bool step = false;
  std::string frames = "::";
  std::string initial = "reference";
  std::string ranking;
  double sr = 0.0;
  MeshArgs mesh;
  double wait_s = 60.0;
  double timeout_s = 30.0;
  int64_t downlink_budget = -1;  // not announced
  std::string out;
  std::string trajectory;
  bool quiet = false;
  bool no_downlink_tap = false;
};

VehicleLinkOptions LinkOptions(const PlayArgs& args) {
  return {args.vehicle, args.wait_s, args.timeout_s, args.ranking, args.sr, !args.no_downlink_tap};
}

// The vehicle's sensors for one sortie, through the link to the mesh.
class Player {
 public:
  Player(const dds::Participant& p, const PlayArgs& args)
      : args_(args),
        partition_(dds::VehiclePartition(args.vehicle)),
        rig_topic_(p, dds::topics::kRig),
        fix_topic_(dds::Topic<msg::PoseStamped>(p, dds::topics::kFix)),
        gnss_topic_(dds::Topic<msg::PoseStamped>(p, dds::topics::kGnss)),
        wheel_topic_(dds::Topic<msg::WheelOdometry>(p, dds::topics::kWheelOdometry)),
        features_topic_(p, dds::topics::kFeatures),
        image_topic_(p, dds::topics::kImages),
        vehicle_link_topic_(p, dds::topics::kVehicleLink),
        rig_(p, rig_topic_, partition_),
        fix_(p, fix_topic_, partition_),
        gnss_(p, gnss_topic_, partition_),
        wheel_(p, wheel_topic_, partition_),
        features_(p, features_topic_, partition_),
        images_(p, image_topic_, partition_),
        vehicle_link_(p, vehicle_link_topic_, partition_),
        link_(p, LinkOptions(args)) {}

  // Waits until a pose solver listens and a landmark selector holds the newest map version, and
  // with `odometry` until the odometry service reads the wheel increments: they are best-effort,
  // so the ones written before the reader matched are lost (bench/malformed saw a play's first
  // increments lost that way while discovery was slow, and its first priors bent).
  void WaitForMesh(bool images, bool odometry) {
    if (images) {
      link_.WaitForMesh(images_, "camera front-end");
    } else {
      link_.WaitForMesh(features_, "pose solver");
    }
    if (odometry && !wheel_.WaitForReaders(1, std::chrono::duration_cast<std::chrono::nanoseconds>(
                                                  std::chrono::duration<double>(args_.wait_s)))) {
      throw InputError("no odometry service of vehicle " + args_.vehicle + " reads the sortie's wheel odometry (is it "
                       "launched, with the same --tag?)");
    }
  }

  void Play(const io::Sortie& sortie) {
    if (args_.downlink_budget >= 0) {
      // The vehicle's link first, so the first request already carries the budget.
      msg::VehicleLink announced;
      announced.header.stamp_ns = sortie.frames.front().stamp_ns;
      announced.vehicle_id = args_.vehicle;
      announced.downlink_budget = static_cast<uint32_t>(args_.downlink_budget);
      vehicle_link_.Write(announced);
      link_.WaitForBudget(announced.downlink_budget);
    }
    msg::RigDescription rig = sortie.rig_message;
    rig.vehicle_id = args_.vehicle;
    rig_.Write(rig);
    if (args_.initial == "reference" || args_.initial == "ground-truth") {
      const int64_t first = sortie.frames.front().stamp_ns;
      if (const auto start = args_.initial == "reference" ? sortie.ReferenceAt(first) : sortie.GroundTruthAt(first)) {
        msg::PoseStamped fix;
        fix.header.stamp_ns = sortie.frames.front().stamp_ns;
        fix.header.frame_id = "map";
        fix.child_frame_id = "body";
        fix.pose.position = start->translation;
        fix.pose.orientation = start->rotation;
        const std::uint64_t fixes_before = link_.FixesTaken();
        fix_.Write(fix);
        link_.WaitForFix(fix.header.stamp_ns, fixes_before);
      }
    }
    const Clock::time_point t0 = Clock::now();
    const int64_t stamp0 = sortie.frames.front().stamp_ns;
    size_t next_odometry = 0;
    size_t next_fix = 0;
    // The GNSS receiver's fixes, as perennial localize feeds them (none for a vehicle without one).
    const size_t fixes = args_.initial == "relocalize" ? 0 : sortie.gnss.size();
    for (size_t k = 0; k < sortie.frames.size(); ++k) {
      const io::SortieFrame& frame = sortie.frames[k];
      if (!args_.step) {
        link_.CollectUntil(t0 + std::chrono::nanoseconds(static_cast<int64_t>(
                                    static_cast<double>(frame.stamp_ns - stamp0) / args_.rate)));
      }
      for (; next_fix < fixes && sortie.gnss[next_fix].stamp_ns <= frame.stamp_ns; ++next_fix) {
        msg::PoseStamped fix;
        fix.header.stamp_ns = sortie.gnss[next_fix].stamp_ns;
        fix.header.frame_id = "map";
        fix.child_frame_id = std::string(msg::kGnssFrame);
        fix.pose.position = sortie.gnss[next_fix].position;
        gnss_.Write(fix);
      }
      while (next_odometry < sortie.odometry.size() && sortie.odometry[next_odometry].start_stamp_ns <= frame.stamp_ns) {
        msg::WheelOdometry m = sortie.odometry[next_odometry++];
        m.vehicle_id = args_.vehicle;
        wheel_.Write(m);
      }
      link_.FramePublished(frame.stamp_ns);
      if (sortie.has_features) {
        msg::FeatureFrame f = frame.features;
        f.vehicle_id = args_.vehicle;
        f.frame_index = frame.index;
        features_.Write(f);
      } else {
        for (msg::Image image : frame.images) {
          image.vehicle_id = args_.vehicle;
          images_.Write(image);
        }
      }
      if (args_.step) link_.WaitForEstimate(frame.stamp_ns, "frame " + std::to_string(frame.index));
      if (progress_) progress_->Advance();
    }
    link_.CollectRemaining(sortie.frames.size(), std::chrono::seconds(2));
    link_.SettleDownlink(link_.estimates().size());
    duration_s_ = 1e-9 * static_cast<double>(sortie.frames.back().stamp_ns - stamp0) +
                  1.0 / std::max(1e-3, sortie.rig_message.cameras.front().rate_hz);
  }

  nlohmann::json Report(const io::Sortie& sortie) {
    std::vector<localization::SortieIteration> iterations;
    std::vector<double> latencies_ms;
    for (const io::SortieFrame& frame : sortie.frames) {
      const auto it = link_.estimates().find(frame.stamp_ns);
      if (it == link_.estimates().end()) continue;
      localization::SortieIteration iteration;
      iteration.frame_index = frame.index;
      iteration.result = localization::FromMessage(it->second.estimate);
      iteration.result.frame_index = frame.index;
      iteration.ground_truth = sortie.GroundTruthAt(frame.stamp_ns);
      iterations.push_back(std::move(iteration));
      latencies_ms.push_back(it->second.latency_ms);
    }
    run_ = localization::SummarizeIterations(std::move(iterations));
    nlohmann::json doc = LocalizationJson(run_);
    const auto selections = link_.selections_received();
    const auto bytes = link_.downlink_bytes();
    doc["frames"] = sortie.frames.size();
    doc["iterations"] = sortie.frames.size();  // a frame without an estimate is an iteration lost
    doc["estimates"] = run_.iterations.size();
    doc["downlink_selections"] = selections;
    doc["downlink_counted_by"] = link_.downlink_counted_by();
    if (args_.downlink_budget >= 0) doc["downlink_budget"] = args_.downlink_budget;
    doc["downlink_bytes"] = bytes;
    doc["downlink_wire_bytes"] = link_.downlink_wire_bytes();
    doc["downlink_bytes_per_s"] = static_cast<double>(bytes) / duration_s_;
    doc["downlink_bytes_per_iteration"] =
        selections == 0 ? 0.0 : static_cast<double>(bytes) / static_cast<double>(sortie.frames.size());
    doc["latency_ms"] = PercentilesJson(std::move(latencies_ms));
    doc["mode"] = args_.step ? "step" : "rate " + std::to_string(args_.rate);
    doc["foreign_estimates"] = link_.foreign_estimates();
    doc["pose_solver"] = link_.PoseSolverDetail();
    return doc;
  }

  const localization::SortieLocalization& run() const { return run_; }
  void set_progress(Progress* progress) { progress_ = progress; }

 private:
  const PlayArgs& args_;
  dds::Partitions partition_;
  dds::Topic<msg::RigDescription> rig_topic_;
  dds::Topic<msg::PoseStamped> fix_topic_;
  dds::Topic<msg::PoseStamped> gnss_topic_;
  dds::Topic<msg::WheelOdometry> wheel_topic_;
  dds::Topic<msg::FeatureFrame> features_topic_;
  dds::Topic<msg::Image> image_topic_;
  dds::Topic<msg::VehicleLink> vehicle_link_topic_;
  dds::Writer<msg::RigDescription> rig_;
  dds::Writer<msg::PoseStamped> fix_;
  dds::Writer<msg::PoseStamped> gnss_;
  dds::Writer<msg::WheelOdometry> wheel_;
  dds::Writer<msg::FeatureFrame> features_;
  dds::Writer<msg::Image> images_;
  dds::Writer<msg::VehicleLink> vehicle_link_;
  VehicleLink link_;
  double duration_s_ = 1.0;
  localization::SortieLocalization run_;
  Progress* progress_ = nullptr;
};

void Run(const PlayArgs& args) {
  if (args.vehicle.empty()) throw InputError("--vehicle must name the vehicle");
  if (!(args.rate > 0.0)) throw InputError("--rate must be > 0");
  if (args.downlink_budget > int64_t{UINT32_MAX}) throw InputError("--downlink-budget must fit 32 bits");
  if (args.initial != "reference" && args.initial != "gnss" && args.initial != "ground-truth" &&
      args.initial != "relocalize") {
    throw InputError("--initial-pose must be reference, gnss, ground-truth or relocalize");
  }
  const io::Sortie sortie = io::ReadSortie(args.sortie, io::ParseFrameSlice(args.frames));
  const dds::Domain domain(MeshDomainOptions(args.mesh));
  const dds::Participant participant(domain);
  Player player(participant, args);
  const auto wait_begin = std::chrono::steady_clock::now();
  player.WaitForMesh(!sortie.has_features, !sortie.odometry.empty());
  const double mesh_wait_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wait_begin).count();
  if (!args.quiet) std::fprintf(stderr, "play: the mesh is ready after %.1f s\n", mesh_wait_s);
  Progress progress("play " + sortie.path.filename().string(), sortie.frames.size(), !args.quiet);
  player.set_progress(&progress);
  player.Play(sortie);
  progress.Finish();
  nlohmann::json result = player.Report(sortie);
  result["mesh_wait_s"] = mesh_wait_s;  // until the player, the pose solver and a selector found each other
  if (!args.trajectory.empty()) eval::WriteTumTrajectory(std::filesystem::path(args.trajectory), player.run().estimate);
  if (!args.out.empty()) {
    nlohmann::json doc = result;
    doc["records"] = LocalizationRecords(player.run());
    std::ofstream(args.out) << doc.dump(1) << '\n';
  }
  PrintJson(result);
}

}  // namespace

void RegisterPlayCommands(CLI::App& app) {
  auto args = std::make_shared<PlayArgs>();
  CLI::App* cmd = app.add_subcommand(
      "play", "Act as a vehicle's sensors from a recording through the mesh; prints the localization metrics as JSON");
  cmd->add_option("--sortie", args->sortie, "Recording (MCAP) with /rig and /features or camera images")->required();
  cmd->add_option("--vehicle", args->vehicle, "The vehicle id (its partition vehicle/<id>)")->required();
  cmd->add_option("--rate", args->rate, "Real-time factor of the recording's clock")->capture_default_str();
  cmd->add_flag("--step", args->step, "One frame at a time, each after the previous pose came back (deterministic)");
  cmd->add_option("--frames", args->frames, "START:END[:STEP] slice of the frame indices")->capture_default_str();
  cmd->add_option("--initial-pose", args->initial, "The vehicle's fix, sent before the first frame: reference (the recording's /reference/pose at "
                  "the first frame, GNSS/INS; its ground truth without one), ground-truth, gnss (none: the GNSS "
                  "fixes alone, which every mode but relocalize sends as they come) or relocalize (no fix, no GNSS)")
      ->capture_default_str();
  cmd->add_option("--ranking", args->ranking, "Refuse to play unless the selector ranks with this function");
  cmd->add_option("--sr", args->sr, "Refuse to play unless the selector selects this ratio");
  AddMeshOptions(cmd, &args->mesh);
  cmd->add_option("--wait", args->wait_s, "Seconds to wait for the mesh to be ready")->capture_default_str();
  cmd->add_option("--timeout", args->timeout_s, "Seconds to wait for one pose in --step")->capture_default_str();
  cmd->add_option("--downlink-budget", args->downlink_budget,
                  "Announce the vehicle's downlink budget for the selector's answers, bytes/s (0: none); the "
                  "pose solver keeps it until announced again")
      ->check(CLI::Range(int64_t{0}, int64_t{UINT32_MAX}));
  cmd->add_option("--out", args->out, "Write the result with per-iteration records to this JSON file");
  cmd->add_option("--trajectory", args->trajectory, "Write the estimated trajectory (TUM) to this file");
  cmd->add_flag("--no-downlink-tap", args->no_downlink_tap,
                "Count the downlink with the pose solver's status, not a reader of this process (on a link with "
                "unicast discovery a second reader on the vehicle doubles what the downlink carries)");
  cmd->add_flag("--quiet", args->quiet, "No progress on stderr");
  cmd->callback([args] { Run(*args); });
}

}  // namespace perennial::cli
