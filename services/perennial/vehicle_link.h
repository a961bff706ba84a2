#pragma once
// The vehicle's side of the mesh that `perennial play` (a sortie's sensors) and `perennial replay`
// (a recording's bytes) share: waiting until the mesh is ready, until the pose solver took the
// fix, until a frame's pose estimate came back (--step), and collecting the estimates and the
// downlink's selections as they arrive. The caller publishes the sensors with its own writers.
#include <chrono>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "perennial/dds/topics.h"

namespace perennial::cli {

struct VehicleLinkOptions {
  std::string vehicle;
  double wait_s = 60.0;     // for the mesh to be ready and for the fix to be taken
  double timeout_s = 30.0;  // for one pose estimate (WaitForEstimate)
  std::string ranking;      // refuse a selector that ranks otherwise (empty: any)
  double sr = 0.0;          // refuse a selector that selects another ratio (0: any)
  // Subscribe to the vehicle's selections to count the downlink. Off, the counts are the pose
  // solver's own (its status at the fix and after the sortie's last iteration): on a link with
  // unicast discovery every reader gets its own copy, and a second reader on the vehicle would
  // double what the downlink carries.
  bool tap_downlink = true;
};

class VehicleLink {
 public:
  using Clock = std::chrono::steady_clock;
  struct Estimate {
    msg::PoseEstimate estimate;
    double latency_ms = 0.0;  // from FramePublished to its arrival
  };

  // Readers in the vehicle's partition (estimates, selections) and of the mesh's statuses.
  VehicleLink(const dds::Participant& participant, VehicleLinkOptions options);

  // Waits until `input` (the writer of the vehicle's frames) has a reader, a pose solver of the
  // vehicle publishes, and a landmark selector holds the newest map version (with the ranking
  // and ratio of the options). Throws InputError after wait_s naming what is missing; `listener`
  // names who should read `input` ("pose solver", "camera front-end").
  void WaitForMesh(const dds::WriterBase& input, std::string_view listener);
  // The fix starts (or restarts) the vehicle's tracker and travels on another topic than the
  // frames: the first frame goes out once the pose solver has it. A sortie played again sends a
  // fix of the same stamp, which the pose solver's status already shows, so the wait is for its
  // count of fixes to pass `fixes_before` (FixesTaken before the fix was written: it waits for
  // the pose solver's status). Both throw after wait_s.
  std::uint64_t FixesTaken();
  void WaitForFix(std::int64_t stamp_ns, std::uint64_t fixes_before);
  // Waits until the pose solver reports this downlink budget (the vehicle link it announced).
  void WaitForBudget(std::uint32_t budget);
  // The frame of `stamp_ns` went out now (its latency counts from here).
  void FramePublished(std::int64_t stamp_ns);
  // Collects until the estimate of `stamp_ns` came; throws InputError naming `frame` after
  // timeout_s.
  void WaitForEstimate(std::int64_t stamp_ns, std::string_view frame);
  // Without the tap: waits (timeout_s at most) for the pose solver's status to count
  // `iterations` more than at the fix, and takes the downlink counts from the difference.
  // Throws InputError when no such status came.
  void SettleDownlink(std::uint64_t iterations);
  // Collects what arrives until `due` (a player clock, not a poll).
  void CollectUntil(Clock::time_point due);
  // In real time the last estimates are still on their way: collects until `count` came or
  // `bound` passed.
  void CollectRemaining(std::size_t count, Clock::duration bound);

  // By the frame's stamp: the pose solver names its frames by stamp.
  const std::map<std::int64_t, Estimate>& estimates() const { return estimates_; }
  std::uint64_t selections_received() const { return selections_received_; }
  // "tap" (this process's own reader) or "pose solver" (its status; tap_downlink off).
  const char* downlink_counted_by() const { return options_.tap_downlink ? "tap" : "pose solver"; }
  // Estimates of the vehicle for stamps this player had not published: ignored.
  std::uint64_t foreign_estimates() const { return foreign_estimates_; }
  std::uint64_t downlink_bytes() const { return downlink_bytes_; }
  std::uint64_t downlink_wire_bytes() const { return downlink_wire_bytes_; }
  // The newest status of the vehicle's pose solver (an empty object before one came).
  nlohmann::json PoseSolverDetail();

 private:
  void CheckRanking(const nlohmann::json& detail) const;
  // Takes what arrived, waiting at most `timeout` for it.
  void Collect(Clock::duration timeout);

  VehicleLinkOptions options_;
  dds::Partitions partition_;
  dds::Topic<msg::PoseEstimate> pose_topic_;
  dds::Topic<msg::LandmarkSelection> selection_topic_;
  dds::Topic<msg::ServiceStatus> status_topic_;
  dds::Topic<msg::MapVersion> version_topic_;
  dds::Reader<msg::PoseEstimate> poses_;
  std::optional<dds::Reader<msg::LandmarkSelection>> selections_;  // the tap
  dds::Reader<msg::ServiceStatus> status_;
  dds::Reader<msg::MapVersion> versions_;
  std::map<std::int64_t, Clock::time_point> published_;
  std::map<std::int64_t, Estimate> estimates_;
  std::uint64_t selections_received_ = 0;
  std::uint64_t foreign_estimates_ = 0;
  std::uint64_t downlink_bytes_ = 0;
  std::uint64_t downlink_wire_bytes_ = 0;
  nlohmann::json pose_solver_status_ = nlohmann::json::object();
  nlohmann::json at_fix_ = nlohmann::json::object();  // the pose solver's status once it took the fix
};

// {"p50","p90","p99","max"} of `values` (null when empty).
nlohmann::json PercentilesJson(std::vector<double> values);

}  // namespace perennial::cli
