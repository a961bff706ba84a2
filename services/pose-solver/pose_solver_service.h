#pragma once
// The pose solver of one vehicle (vehicle side): localization::PoseTracker bound to the vehicle's
// topics, all in its partition vehicle/<id>.
//
//   in   rig (latched), the vehicle's link (latched: its downlink budget, which overrides the
//        downlink_budget option), fix (the pose before the first frame), GNSS fixes (positions),
//        odometry increments, feature frames, landmark selections (the downlink)
//   out  localization requests (the uplink, with the feedback O_{k-1}), pose estimates
//
// A frame is begun once the odometry covers its stamp (the prior needs the motion up to it), or
// once it waited input_wait_ms for it in Tick (the odometry stopped or lags, or the vehicle has
// none: then the next frames do not wait until odometry reports again). A sortie's first frame
// needs the fix instead, or a fresh GNSS fix (then it is relocalized around it). Frames are taken
// in order; when more than max_queued_frames wait, the oldest are dropped (counted), since a late
// pose is worth less than a current one. An open request that got no selection within selection_timeout_ms (Tick) is
// solved against the landmarks the cache holds for its last selection (a selector that died or
// a link that dropped does not leave the vehicle lost while it holds landmarks of where it is);
// with an empty cache it is abandoned: the iteration counts as lost and the vehicle dead-reckons.
// After such a fallback the pose solver waits only degraded_timeout_ms for the next answers, until
// one comes in time; an answer that comes after its frame was solved on the cache still updates
// the cache when it was made for the cache as it is.
//
// The downlink: selections arrive as updates of the vehicle's landmark cache
// (localization/downlink.h); each request names the update the cache applied last and the
// vehicle's downlink budget. Every selection received is counted in payload bytes (its CDR
// encoding) and in estimated bytes on the wire (dds::WireBytesEstimate).
#include <deque>
#include <optional>
#include <string>

#include "perennial/dds/topics.h"
#include "perennial/localization/downlink.h"
#include "perennial/localization/pose_tracker.h"
#include "perennial/service/node.h"

namespace perennial::services {

struct PoseSolverOptions {
  std::string vehicle;
  double selection_timeout_ms = 1000.0;
  // Once a request was solved on the cache, the wait for the next answers (one frame at
  // 12.5 Hz is 80 ms), until an answer comes in time again.
  double degraded_timeout_ms = 50.0;
  double input_wait_ms = 1000.0;
  int max_queued_frames = 8;
  // The vehicle's downlink budget in bytes per second, sent with every request (0: none).
  uint32_t downlink_budget = 0;
  localization::PoseTrackerOptions tracker;

  bool Check(std::string* why) const;
};

class PoseSolverService : public service::Node {
 public:
  PoseSolverService(const dds::Participant& participant, const std::string& name);
  ~PoseSolverService() override;

  std::string EffectiveOptions() const override;
  nlohmann::json Detail() const override;
  void Tick(int64_t now_ns) override;

 protected:
  void OnConfigure(YamlFields& fields) override;
  size_t OnSpin() override;

 private:
  struct Io;
  void OnRig(const msg::RigDescription& rig);
  void OnSelection(const msg::LandmarkSelection& selection);
  void TryBegin();
  // A new sortie when `stamp_ns` is not after the last frame begun.
  void RestartIfEarlier(int64_t stamp_ns);
  void Restart();
  void Send(localization::SelectionRequest request);
  void Publish(const localization::IterationResult& result);

  PoseSolverOptions options_;
  std::unique_ptr<Io> io_;
  std::optional<localization::PoseTracker> tracker_;
  localization::DownlinkReceiver downlink_;
  bool link_announced_ = false;  // the budget came from the vehicle's link announcement
  std::optional<msg::RigDescription> rig_;
  std::optional<geometry::Rigid3d> fix_;
  std::deque<msg::WheelOdometry> pending_odometry_;  // before the rig came
  std::optional<msg::PoseStamped> pending_gnss_;     // the latest GNSS fix before the rig came
  std::optional<int64_t> odometry_end_ns_;
  std::deque<msg::FeatureFrame> frames_;
  bool began_any_ = false;
  uint64_t last_map_version_ = 0;
  // Time-driven state (Tick): when the head frame started waiting for odometry, when the open
  // request was sent; and the decisions Tick took for the next spin.
  std::optional<int64_t> waiting_since_ns_;
  std::optional<int64_t> request_sent_ns_;
  bool head_wait_over_ = false;
  bool odometry_silent_ = false;
  std::optional<int64_t> fix_stamp_ns_;
  uint64_t fixes_ = 0;  // fixes taken
  uint64_t sorties_ = 0;
  uint64_t begun_without_odometry_ = 0;
  uint64_t begun_without_fix_ = 0;
  uint64_t gnss_fixes_ = 0;  // GNSS fixes taken
  // Odometry increments that began after the previous one ended: motion the prior lacks (an
  // increment lost on the way; the integrator bridges the gap as standing still).
  uint64_t odometry_gaps_ = 0;
  // Counters of the status.
  uint64_t frames_dropped_ = 0;
  uint64_t iterations_ = 0;
  uint64_t localized_ = 0;
  uint64_t abandoned_ = 0;
  uint64_t answered_from_cache_ = 0;  // requests that timed out, solved on the cache's landmarks
  uint64_t late_updates_applied_ = 0;
  uint64_t last_request_sent_ = 0;  // the newest request id this process sent  // answers that came after their frame, applied to the cache
  bool degraded_ = false;              // the last request timed out and was solved on the cache
  uint64_t selections_ = 0;
  uint64_t downlink_payload_bytes_ = 0;
  uint64_t downlink_wire_bytes_ = 0;
  uint64_t uplink_payload_bytes_ = 0;
};

}  // namespace perennial::services
