// perennial play --sortie FILE --vehicle ID [--rate R | --step]: the vehicle's sensors from a
// recording, through the mesh, and the vehicle's pose estimates collected as `perennial localize`
// reports them, plus the downlink and the latency.
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <thread>

#include "commands.h"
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
  std::string initial = "ground-truth";
  std::string ranking;
  double sr = 0.0;
  std::string dds_profile = "loopback";
  uint32_t domain_id = 0;
  std::string tag;
  double wait_s = 60.0;
  double timeout_s = 30.0;
  std::string out;
  std::string trajectory;
  bool quiet = false;
};

double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return std::nan("");
  std::sort(values.begin(), values.end());
  const double rank = p * static_cast<double>(values.size() - 1);
  const auto lo = static_cast<size_t>(rank);
  const size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (rank - static_cast<double>(lo)) * (values[hi] - values[lo]);
}

// The downlink's topic keeps the newest selection per vehicle (a superseded one is never worth
// sending); the player, which counts every selection, reads it with a deeper history so that one
// taken a little late is not overwritten by the next before it is counted.
dds::Qos CountingQos(const dds::Qos& topic_qos) {
  dds::Qos qos = topic_qos;
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, 256);
  return qos;
}

// The vehicle's side of the mesh for one sortie.
class Player {
 public:
  Player(const dds::Participant& p, const PlayArgs& args)
      : args_(args),
        partition_(dds::VehiclePartition(args.vehicle)),
        rig_topic_(p, dds::topics::kRig),
        fix_topic_(dds::Topic<msg::PoseStamped>(p, dds::topics::kFix)),
        wheel_topic_(dds::Topic<msg::WheelOdometry>(p, dds::topics::kWheelOdometry)),
        features_topic_(p, dds::topics::kFeatures),
        image_topic_(p, dds::topics::kImages),
        pose_topic_(p, dds::topics::kPoseEstimate),
        selection_topic_(p, dds::topics::kLandmarkSelection),
        status_topic_(p, dds::topics::kServiceStatus),
        version_topic_(p, dds::topics::kMapVersion),
        rig_(p, rig_topic_, partition_),
        fix_(p, fix_topic_, partition_),
        wheel_(p, wheel_topic_, partition_),
        features_(p, features_topic_, partition_),
        images_(p, image_topic_, partition_),
        poses_(p, pose_topic_, partition_),
        selections_(p, selection_topic_, partition_, CountingQos(selection_topic_.qos())),
        status_(p, status_topic_),
        versions_(p, version_topic_) {}

  // Waits until a pose solver listens and a landmark selector holds the newest map version.
  void WaitForMesh(bool images) {
    const auto deadline =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(args_.wait_s));
    const auto left = [&] { return std::chrono::duration_cast<std::chrono::nanoseconds>(deadline - Clock::now()); };
    const dds::WriterBase& input = images ? static_cast<const dds::WriterBase&>(images_) : features_;
    if (!input.WaitForReaders(1, left())) {
      throw InputError("no " + std::string(images ? "camera front-end" : "pose solver") + " of vehicle " +
                       args_.vehicle + " listens (is the mesh launched, with the same --tag?)");
    }
    if (!poses_.WaitForWriters(1, left())) throw InputError("no pose solver of vehicle " + args_.vehicle + " publishes");
    uint64_t version = 0;
    for (;;) {
      for (const msg::MapVersion& v : versions_.Read()) version = std::max(version, v.version);
      for (const msg::ServiceStatus& s : status_.Read()) {
        if (s.service != "landmark-selector" || s.state != msg::LifecycleState::kActive) continue;
        const auto detail = nlohmann::json::parse(s.detail_json, nullptr, false);
        if (detail.is_discarded()) continue;
        if (version > 0 && detail.value("map_version", uint64_t{0}) == version) {
          CheckRanking(detail);
          return;
        }
      }
      if (left().count() <= 0) {
        throw InputError("no landmark selector holds the map's version " + std::to_string(version) + " within " +
                         std::to_string(args_.wait_s) + " s");
      }
      status_.WaitForData(std::min<std::chrono::nanoseconds>(left(), std::chrono::milliseconds(200)));
    }
  }

  void Play(const io::Sortie& sortie) {
    msg::RigDescription rig = sortie.rig_message;
    rig.vehicle_id = args_.vehicle;
    rig_.Write(rig);
    if (args_.initial == "ground-truth" && !sortie.ground_truth.poses.empty()) {
      if (const auto gt = sortie.GroundTruthAt(sortie.frames.front().stamp_ns)) {
        msg::PoseStamped fix;
        fix.header.stamp_ns = sortie.frames.front().stamp_ns;
        fix.header.frame_id = "map";
        fix.child_frame_id = "body";
        fix.pose.position = gt->translation;
        fix.pose.orientation = gt->rotation;
        fix_.Write(fix);
        WaitForFix(fix.header.stamp_ns);
      }
    }
    const Clock::time_point t0 = Clock::now();
    const int64_t stamp0 = sortie.frames.front().stamp_ns;
    size_t next_odometry = 0;
    for (size_t k = 0; k < sortie.frames.size(); ++k) {
      const io::SortieFrame& frame = sortie.frames[k];
      if (!args_.step) {
        const auto due = t0 + std::chrono::nanoseconds(
                                  static_cast<int64_t>(static_cast<double>(frame.stamp_ns - stamp0) / args_.rate));
        while (Clock::now() < due) Collect(due - Clock::now());  // the player clock, not a poll
      }
      while (next_odometry < sortie.odometry.size() && sortie.odometry[next_odometry].start_stamp_ns <= frame.stamp_ns) {
        msg::WheelOdometry m = sortie.odometry[next_odometry++];
        m.vehicle_id = args_.vehicle;
        wheel_.Write(m);
      }
      published_ns_[frame.stamp_ns] = Clock::now();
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
      if (args_.step) {
        const auto deadline =
            Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(args_.timeout_s));
        while (!estimates_.contains(frame.stamp_ns)) {
          if (Clock::now() >= deadline) {
            throw InputError("no pose estimate for frame " + std::to_string(frame.index) + " within " +
                             std::to_string(args_.timeout_s) + " s");
          }
          Collect(deadline - Clock::now());
        }
      }
      if (progress_) progress_->Advance();
    }
    // In real time the last poses are still on their way.
    const auto deadline = Clock::now() + std::chrono::seconds(2);
    while (estimates_.size() < sortie.frames.size() && Clock::now() < deadline) Collect(deadline - Clock::now());
    duration_s_ = 1e-9 * static_cast<double>(sortie.frames.back().stamp_ns - stamp0) +
                  1.0 / std::max(1e-3, sortie.rig_message.cameras.front().rate_hz);
  }

  nlohmann::json Report(const io::Sortie& sortie) {
    std::vector<localization::SortieIteration> iterations;
    std::vector<double> latencies_ms;
    for (const io::SortieFrame& frame : sortie.frames) {
      const auto it = estimates_.find(frame.stamp_ns);
      if (it == estimates_.end()) continue;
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
    doc["frames"] = sortie.frames.size();
    doc["iterations"] = sortie.frames.size();  // a frame without an estimate is an iteration lost
    doc["estimates"] = run_.iterations.size();
    doc["downlink_selections"] = selections_received_;
    doc["downlink_bytes"] = downlink_bytes_;
    doc["downlink_wire_bytes"] = downlink_wire_bytes_;
    doc["downlink_bytes_per_s"] = static_cast<double>(downlink_bytes_) / duration_s_;
    doc["downlink_bytes_per_iteration"] =
        selections_received_ == 0 ? 0.0 : static_cast<double>(downlink_bytes_) / static_cast<double>(sortie.frames.size());
    doc["latency_ms"] = {{"p50", FiniteOrNull(Percentile(latencies_ms, 0.5))},
                         {"p90", FiniteOrNull(Percentile(latencies_ms, 0.9))},
                         {"p99", FiniteOrNull(Percentile(latencies_ms, 0.99))},
                         {"max", FiniteOrNull(Percentile(latencies_ms, 1.0))}};
    doc["mode"] = args_.step ? "step" : "rate " + std::to_string(args_.rate);
    doc["pose_solver"] = PoseSolverDetail();
    return doc;
  }

  const localization::SortieLocalization& run() const { return run_; }
  // The pose solver's counters as its last status gave them.
  const nlohmann::json& pose_solver_status() const { return pose_solver_status_; }
  void set_progress(Progress* progress) { progress_ = progress; }

 private:
  // The fix starts (or restarts) the vehicle's tracker, and it travels on another topic than the
  // frames: the first frame goes out once the pose solver has it, so that it is tracked from it.
  void WaitForFix(int64_t stamp_ns) {
    const auto deadline =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(args_.wait_s));
    for (;;) {
      if (PoseSolverDetail().value("fix_stamp_ns", int64_t{0}) == stamp_ns) return;
      if (Clock::now() >= deadline) throw InputError("the pose solver of " + args_.vehicle + " did not take the fix");
      status_.WaitForData(std::chrono::milliseconds(100));
    }
  }
  // The newest status of this vehicle's pose solver (empty before one came).
  nlohmann::json PoseSolverDetail() {
    for (const msg::ServiceStatus& s : status_.Read()) {
      if (s.service != "pose-solver") continue;
      auto detail = nlohmann::json::parse(s.detail_json, nullptr, false);
      if (!detail.is_discarded() && detail.value("vehicle", std::string()) == args_.vehicle) {
        pose_solver_status_ = detail;
      }
    }
    return pose_solver_status_;
  }

  // The selector runs with its own options; a play that asks for others is refused rather than
  // reported under the wrong name.
  void CheckRanking(const nlohmann::json& detail) const {
    if (!args_.ranking.empty() && detail.value("ranking", std::string()) != args_.ranking) {
      throw InputError("the landmark selector ranks with " + detail.value("ranking", std::string("?")) +
                       ", not " + args_.ranking + " (set it in the selector's options)");
    }
    if (args_.sr > 0.0 && std::abs(detail.value("sr", 0.0) - args_.sr) > 1e-12) {
      throw InputError("the landmark selector selects sr = " + std::to_string(detail.value("sr", 0.0)) + ", not " +
                       std::to_string(args_.sr) + " (set it in the selector's options)");
    }
  }

  // Takes what arrived, waiting at most `timeout` for it.
  void Collect(Clock::duration timeout) {
    poses_.WaitForData(std::chrono::duration_cast<std::chrono::nanoseconds>(
        std::min<Clock::duration>(timeout, std::chrono::milliseconds(50))));
    const Clock::time_point now = Clock::now();
    for (msg::PoseEstimate& e : poses_.Take()) {
      if (e.vehicle_id != args_.vehicle) continue;
      const auto sent = published_ns_.find(e.header.stamp_ns);
      const double latency =
          sent == published_ns_.end() ? std::nan("") : std::chrono::duration<double, std::milli>(now - sent->second).count();
      estimates_[e.header.stamp_ns] = {std::move(e), latency};
    }
    for (const msg::LandmarkSelection& s : selections_.Take()) {
      if (s.vehicle_id != args_.vehicle) continue;
      const size_t payload = msg::Encode(s).size();
      ++selections_received_;
      downlink_bytes_ += payload;
      downlink_wire_bytes_ += dds::WireBytesEstimate(payload);
    }
  }

  struct Received {
    msg::PoseEstimate estimate;
    double latency_ms = 0.0;
  };
  const PlayArgs& args_;
  dds::Partitions partition_;
  dds::Topic<msg::RigDescription> rig_topic_;
  dds::Topic<msg::PoseStamped> fix_topic_;
  dds::Topic<msg::WheelOdometry> wheel_topic_;
  dds::Topic<msg::FeatureFrame> features_topic_;
  dds::Topic<msg::Image> image_topic_;
  dds::Topic<msg::PoseEstimate> pose_topic_;
  dds::Topic<msg::LandmarkSelection> selection_topic_;
  dds::Topic<msg::ServiceStatus> status_topic_;
  dds::Topic<msg::MapVersion> version_topic_;
  dds::Writer<msg::RigDescription> rig_;
  dds::Writer<msg::PoseStamped> fix_;
  dds::Writer<msg::WheelOdometry> wheel_;
  dds::Writer<msg::FeatureFrame> features_;
  dds::Writer<msg::Image> images_;
  dds::Reader<msg::PoseEstimate> poses_;
  dds::Reader<msg::LandmarkSelection> selections_;
  dds::Reader<msg::ServiceStatus> status_;
  dds::Reader<msg::MapVersion> versions_;
  // By the frame's stamp: the pose solver names its frames by stamp (a camera front-end numbers
  // the frames it makes itself).
  std::map<int64_t, Clock::time_point> published_ns_;
  std::map<int64_t, Received> estimates_;
  uint64_t selections_received_ = 0;
  uint64_t downlink_bytes_ = 0;
  uint64_t downlink_wire_bytes_ = 0;
  double duration_s_ = 1.0;
  localization::SortieLocalization run_;
  Progress* progress_ = nullptr;
  nlohmann::json pose_solver_status_ = nlohmann::json::object();
};

void Run(const PlayArgs& args) {
  if (args.vehicle.empty()) throw InputError("--vehicle must name the vehicle");
  if (!(args.rate > 0.0)) throw InputError("--rate must be > 0");
  if (args.initial != "ground-truth" && args.initial != "relocalize") {
    throw InputError("--initial-pose must be ground-truth or relocalize");
  }
  const io::Sortie sortie = io::ReadSortie(args.sortie, io::ParseFrameSlice(args.frames));
  dds::DomainOptions domain_options;
  domain_options.domain_id = args.domain_id;
  const char* env_tag = std::getenv("PERENNIAL_DDS_TAG");
  domain_options.tag = !args.tag.empty() ? args.tag : (env_tag != nullptr ? env_tag : "");
  domain_options.config = args.dds_profile;
  const dds::Domain domain(domain_options);
  const dds::Participant participant(domain);
  Player player(participant, args);
  player.WaitForMesh(!sortie.has_features);
  Progress progress("play " + sortie.path.filename().string(), sortie.frames.size(), !args.quiet);
  player.set_progress(&progress);
  player.Play(sortie);
  progress.Finish();
  const nlohmann::json result = player.Report(sortie);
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
  cmd->add_option("--initial-pose", args->initial, "ground-truth (sent as the vehicle's fix) or relocalize")
      ->capture_default_str();
  cmd->add_option("--ranking", args->ranking, "Refuse to play unless the selector ranks with this function");
  cmd->add_option("--sr", args->sr, "Refuse to play unless the selector selects this ratio");
  cmd->add_option("--dds", args->dds_profile, "Cyclone DDS profile (loopback, vehicle, cloud) or XML")
      ->capture_default_str();
  cmd->add_option("--domain-id", args->domain_id, "DDS domain id")->capture_default_str();
  cmd->add_option("--tag", args->tag, "Discovery/Tag of the mesh (default $PERENNIAL_DDS_TAG)");
  cmd->add_option("--wait", args->wait_s, "Seconds to wait for the mesh to be ready")->capture_default_str();
  cmd->add_option("--timeout", args->timeout_s, "Seconds to wait for one pose in --step")->capture_default_str();
  cmd->add_option("--out", args->out, "Write the result with per-iteration records to this JSON file");
  cmd->add_option("--trajectory", args->trajectory, "Write the estimated trajectory (TUM) to this file");
  cmd->add_flag("--quiet", args->quiet, "No progress on stderr");
  cmd->callback([args] { Run(*args); });
}

}  // namespace perennial::cli
