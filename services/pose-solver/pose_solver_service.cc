#include "pose_solver_service.h"

#include <algorithm>
#include <sstream>

#include "perennial/common/error.h"
#include "perennial/localization/messages.h"
#include "perennial/msg/rig_conversion.h"

namespace perennial::services {

bool PoseSolverOptions::Check(std::string* why) const {
  if (vehicle.empty()) {
    *why = "vehicle must name the vehicle (its partition is vehicle/<vehicle>)";
    return false;
  }
  if (!(selection_timeout_ms > 0.0) || !(input_wait_ms >= 0.0)) {
    *why = "selection_timeout_ms must be > 0 and input_wait_ms >= 0";
    return false;
  }
  if (max_queued_frames < 1) {
    *why = "max_queued_frames must be at least 1";
    return false;
  }
  std::string inner;
  if (!tracker.Check(&inner)) {
    *why = "tracker: " + inner;
    return false;
  }
  return true;
}

struct PoseSolverService::Io {
  Io(const dds::Participant& p, const std::string& vehicle)
      : partition(dds::VehiclePartition(vehicle)),
        rig_topic(p, dds::topics::kRig),
        fix_topic(dds::Topic<msg::PoseStamped>(p, dds::topics::kFix)),
        gnss_topic(dds::Topic<msg::PoseStamped>(p, dds::topics::kGnss)),
        odometry_topic(dds::Topic<msg::WheelOdometry>(p, dds::topics::kOdometry)),
        features_topic(p, dds::topics::kFeatures),
        selection_topic(p, dds::topics::kLandmarkSelection),
        request_topic(p, dds::topics::kLocalizationRequest),
        pose_topic(p, dds::topics::kPoseEstimate),
        link_topic(p, dds::topics::kVehicleLink),
        rig(p, rig_topic, partition, dds::KeepLast(rig_topic.qos(), dds::kAnswerReaderDepth)),
        fix(p, fix_topic, partition, dds::KeepLast(fix_topic.qos(), dds::kAnswerReaderDepth)),
        gnss(p, gnss_topic, partition),
        odometry(p, odometry_topic, partition),
        features(p, features_topic, partition),
        selection(p, selection_topic, partition, dds::KeepLast(selection_topic.qos(), dds::kAnswerReaderDepth)),
        request(p, request_topic, partition),
        pose(p, pose_topic, partition),
        link(p, link_topic, partition) {}
  dds::Partitions partition;
  dds::Topic<msg::RigDescription> rig_topic;
  dds::Topic<msg::PoseStamped> fix_topic;
  dds::Topic<msg::PoseStamped> gnss_topic;
  dds::Topic<msg::WheelOdometry> odometry_topic;
  dds::Topic<msg::FeatureFrame> features_topic;
  dds::Topic<msg::LandmarkSelection> selection_topic;
  dds::Topic<msg::LocalizationRequest> request_topic;
  dds::Topic<msg::PoseEstimate> pose_topic;
  dds::Topic<msg::VehicleLink> link_topic;
  dds::Reader<msg::RigDescription> rig;
  dds::Reader<msg::PoseStamped> fix;
  dds::Reader<msg::PoseStamped> gnss;
  dds::Reader<msg::WheelOdometry> odometry;
  dds::Reader<msg::FeatureFrame> features;
  dds::Reader<msg::LandmarkSelection> selection;
  dds::Writer<msg::LocalizationRequest> request;
  dds::Writer<msg::PoseEstimate> pose;
  dds::Reader<msg::VehicleLink> link;
};

PoseSolverService::PoseSolverService(const dds::Participant& participant, const std::string& name)
    : Node("pose-solver", name, participant) {}

PoseSolverService::~PoseSolverService() = default;

void PoseSolverService::OnConfigure(YamlFields& f) {
  PoseSolverOptions o;
  f.GetString("vehicle", &o.vehicle);
  f.GetNumber("selection_timeout_ms", 1.0, 600000.0, &o.selection_timeout_ms);
  f.GetNumber("degraded_timeout_ms", 1.0, 600000.0, &o.degraded_timeout_ms);
  f.GetNumber("input_wait_ms", 0.0, 60000.0, &o.input_wait_ms);
  f.GetInt("max_queued_frames", 1, 1000, &o.max_queued_frames);
  uint64_t budget = o.downlink_budget;
  f.GetUint64("downlink_budget", 0, UINT32_MAX, &budget);
  o.downlink_budget = static_cast<uint32_t>(budget);
  int after_lost = static_cast<int>(o.tracker.relocalize_after_lost);
  f.GetInt("relocalize_after_lost", 0, 1000000, &after_lost);  // 0: never skip the tracking attempt
  o.tracker.relocalize_after_lost = static_cast<uint32_t>(after_lost);
  f.GetBool("relocalize_on_failure", &o.tracker.relocalize_on_failure);
  f.GetBool("compute_reference", &o.tracker.compute_reference);
  std::string why;
  if (!o.Check(&why)) f.Fail("options", why);
  options_ = o;
  downlink_.set_budget_bytes_per_s(options_.downlink_budget);
  io_ = std::make_unique<Io>(participant(), options_.vehicle);
  Watch(io_->rig);
  Watch(io_->fix);
  Watch(io_->gnss);
  Watch(io_->odometry);
  Watch(io_->features);
  Watch(io_->selection);
  Watch(io_->link);
}

std::string PoseSolverService::EffectiveOptions() const {
  std::ostringstream s;
  s << "vehicle: " << options_.vehicle << "\n"
    << "selection_timeout_ms: " << options_.selection_timeout_ms << "\n"
    << "degraded_timeout_ms: " << options_.degraded_timeout_ms << "\n"
    << "input_wait_ms: " << options_.input_wait_ms << "\n"
    << "max_queued_frames: " << options_.max_queued_frames << "\n"
    << "downlink_budget: " << options_.downlink_budget << (options_.downlink_budget ? "" : "  # none") << "\n"
    << "relocalize_after_lost: " << options_.tracker.relocalize_after_lost << "\n"
    << "relocalize_on_failure: " << (options_.tracker.relocalize_on_failure ? "true" : "false") << "\n"
    << "compute_reference: " << (options_.tracker.compute_reference ? "true" : "false");
  return s.str();
}

nlohmann::json PoseSolverService::Detail() const {
  return {{"vehicle", options_.vehicle},
          {"iterations", iterations_},
          {"localized", localized_},
          {"abandoned", abandoned_},
          {"answered_from_cache", answered_from_cache_},
          {"late_updates_applied", late_updates_applied_},
          {"degraded", degraded_},
          {"frames_dropped", frames_dropped_},
          {"selections", selections_},
          {"downlink_payload_bytes", downlink_payload_bytes_},
          {"downlink_wire_bytes", downlink_wire_bytes_},
          {"uplink_payload_bytes", uplink_payload_bytes_},
          {"downlink_budget", downlink_.budget_bytes_per_s()},
          {"downlink_budget_announced", link_announced_},
          {"cache_records", downlink_.cache().size()},
          {"cache_updates_applied", downlink_.updates_applied()},
          {"cache_updates_rejected", downlink_.updates_rejected()},
          {"map_version", last_map_version_},
          {"sorties", sorties_},
          {"fix_stamp_ns", fix_stamp_ns_.value_or(0)},
          {"fixes", fixes_},
          {"begun_without_odometry", begun_without_odometry_},
          {"begun_without_fix", begun_without_fix_},
          {"gnss_fixes", gnss_fixes_},
          {"odometry_gaps", odometry_gaps_},
          {"has_rig", rig_.has_value()},
          // What discovery matched: a request written before a selector's reader matched waits
          // for discovery to reach it (the topic latches it), and its frame's wait for an answer
          // runs meanwhile, so a player waits for requests_matched. A selector makes its
          // selection writer for a vehicle at the vehicle's first request.
          {"requests_matched", io_ ? io_->request.MatchedReaders() : 0},
          {"selections_matched", io_ ? io_->selection.MatchedWriters() : 0}};
}

void PoseSolverService::OnRig(const msg::RigDescription& rig) {
  if (rig.vehicle_id != options_.vehicle) throw InputError("a rig of vehicle '" + rig.vehicle_id + "'");
  if (rig_) {
    if (*rig_ == rig) return;  // the latched sample again
    throw InputError("a second, different rig while tracking (restart the pose solver for a new rig)");
  }
  tracker_.emplace(msg::RigFromMessage(rig), options_.tracker);
  rig_ = rig;
  for (const msg::WheelOdometry& m : pending_odometry_) tracker_->AddOdometry(m);
  pending_odometry_.clear();
  if (pending_gnss_) tracker_->AddPositionFix(pending_gnss_->header.stamp_ns, pending_gnss_->pose.position);
  pending_gnss_.reset();
}

void PoseSolverService::Send(localization::SelectionRequest request) {
  downlink_.Prepare(&request);
  last_request_sent_ = std::max(last_request_sent_, request.request_id);
  const msg::LocalizationRequest m = localization::ToMessage(request, options_.vehicle);
  io_->request.Write(m);
  uplink_payload_bytes_ += msg::Encode(m).size();
  request_sent_ns_.reset();
  CountOut();
}

void PoseSolverService::Publish(const localization::IterationResult& result) {
  io_->pose.Write(localization::ToMessage(result, options_.vehicle));
  ++iterations_;
  if (result.localized) ++localized_;
  request_sent_ns_.reset();
  CountOut();
}

void PoseSolverService::OnSelection(const msg::LandmarkSelection& m) {
  if (m.vehicle_id != options_.vehicle) throw InputError("a selection for vehicle '" + m.vehicle_id + "'");
  ++selections_;
  const size_t payload = msg::Encode(m).size();
  downlink_payload_bytes_ += payload;
  downlink_wire_bytes_ += dds::WireBytesEstimate(payload);
  if (m.map_version < last_map_version_) {
    throw InputError("selection for map version " + std::to_string(m.map_version) + ", older than version " +
                     std::to_string(last_map_version_) + " already used");
  }
  if (!tracker_ || m.request_id != tracker_->open_request_id()) {
    // Late: its frame was solved on the cache meanwhile. Its update still applies when it was
    // made for the cache as it is (nothing was applied since), which refreshes the landmarks the
    // next fallback uses; anything else is refused.
    // Only answers to requests of this process (a restarted pose solver gets the newest sample
    // of its predecessor, latched on the topic).
    if (tracker_ && m.request_id <= last_request_sent_ && downlink_.Absorb(localization::FromMessage(m))) {
      ++late_updates_applied_;
      last_map_version_ = m.map_version;
      degraded_ = false;
      return;
    }
    throw InputError("selection for request " + std::to_string(m.request_id) + ", " +
                     (tracker_ && tracker_->iteration_open()
                          ? "the open one is " + std::to_string(tracker_->open_request_id())
                          : std::string("while no request is open")));
  }
  degraded_ = false;
  // Only the answer to the open request is used for its frame.
  const localization::Selection selection = downlink_.Receive(localization::FromMessage(m));
  const localization::TrackerStep step = tracker_->Continue(selection);
  last_map_version_ = m.map_version;
  if (step.request) {
    Send(*step.request);
  } else {
    Publish(*step.result);
    TryBegin();
  }
}

void PoseSolverService::RestartIfEarlier(int64_t stamp_ns) {
  if (tracker_ && tracker_->last_stamp_ns() && stamp_ns <= *tracker_->last_stamp_ns()) Restart();
}

void PoseSolverService::Restart() {
  if (!tracker_ || !began_any_) return;
  if (tracker_->iteration_open()) {
    ++abandoned_;
    Publish(tracker_->Abandon("a new sortie began"));
  }
  tracker_->Reset();
  began_any_ = false;
  odometry_end_ns_.reset();  // odometry_silent_ stays: a vehicle without odometry has none next sortie either
  frames_.clear();
}

void PoseSolverService::TryBegin() {
  if (!tracker_ || tracker_->iteration_open()) return;
  while (static_cast<int>(frames_.size()) > options_.max_queued_frames) {
    frames_.pop_front();
    ++frames_dropped_;
  }
  while (!frames_.empty()) {
    const msg::FeatureFrame& frame = frames_.front();
    // The fix of a sortie is the pose at (or just before) its first frame.
    const bool fix_fits = fix_ && fix_stamp_ns_ && std::llabs(*fix_stamp_ns_ - frame.header.stamp_ns) <= 1'000'000'000;
    // Every frame after a sortie's first needs the odometry up to its stamp, including right
    // after a restart, before this sortie's first increment came (it travels through the odometry
    // service, the frame does not: begun without it, the prior was the last pose). A vehicle
    // without odometry waits input_wait_ms once (Tick), and then no more while it stays silent.
    const bool odometry_fits = odometry_silent_ || (odometry_end_ns_ && *odometry_end_ns_ >= frame.header.stamp_ns);
    // Without a fix, a fresh GNSS fix starts the sortie too (a relocalization around it).
    const bool ready = began_any_ ? odometry_fits : fix_fits || tracker_->HasFreshFix(frame.header.stamp_ns);
    if (!ready && !head_wait_over_) return;  // wait for the odometry or the fix (Tick decides)
    if (!ready) {
      if (began_any_) {
        ++begun_without_odometry_;
        odometry_silent_ = true;
      } else {
        ++begun_without_fix_;
      }
    }
    if (!began_any_) {
      if (fix_fits) tracker_->SetInitialPose(*fix_);
      ++sorties_;
    }
    msg::FeatureFrame next = std::move(frames_.front());
    frames_.pop_front();
    waiting_since_ns_.reset();
    head_wait_over_ = false;
    try {
      const localization::SelectionRequest request = tracker_->Begin(next);
      began_any_ = true;
      Send(request);
      return;
    } catch (const InputError& e) {
      Reject("feature frame", e.what());  // outside the rig, out of order: the next one is tried
    }
  }
}

size_t PoseSolverService::OnSpin() {
  size_t n = TakeEach(io_->link, "vehicle link", [&](const msg::VehicleLink& link) {
    if (link.vehicle_id != options_.vehicle) throw InputError("a link of vehicle '" + link.vehicle_id + "'");
    downlink_.set_budget_bytes_per_s(link.downlink_budget);  // the vehicle's word over the option
    link_announced_ = true;
  });
  n += TakeEach(io_->rig, "rig", [&](const msg::RigDescription& rig) { OnRig(rig); });
  n += TakeEach(io_->fix, "fix", [&](const msg::PoseStamped& fix) {
    msg::Validate(fix);
    Restart();  // a fix starts the vehicle, again if it was running
    fix_ = geometry::Rigid3d(fix.pose.orientation, fix.pose.position);
    fix_stamp_ns_ = fix.header.stamp_ns;
    // A player waits for this count to grow before its first frame (a replayed sortie's fix has
    // the stamp of the previous play's), so it is published at once.
    ++fixes_;
    RequestStatus();
  });
  n += TakeEach(io_->gnss, "gnss fix", [&](const msg::PoseStamped& fix) {
    msg::Validate(fix);
    if (fix.child_frame_id != msg::kGnssFrame) {
      throw InputError("a GNSS fix with child frame '" + fix.child_frame_id + "' (expected '" +
                       std::string(msg::kGnssFrame) + "': a position, no orientation)");
    }
    ++gnss_fixes_;
    // Well before the last frame: a fix of another sortie (a replay without a fix), as odometry.
    RestartIfEarlier(fix.header.stamp_ns + 1'000'000'000);
    if (tracker_) {
      tracker_->AddPositionFix(fix.header.stamp_ns, fix.pose.position);
    } else {
      pending_gnss_ = fix;  // before the rig came: the latest is what counts
    }
  });
  n += TakeEach(io_->odometry, "odometry", [&](const msg::WheelOdometry& m) {
    if (m.vehicle_id != options_.vehicle) throw InputError("odometry of vehicle '" + m.vehicle_id + "'");
    // Well before the last frame: the odometry of another sortie (a replay without a fix). One
    // second leaves room for an increment that arrives after its frame was begun.
    RestartIfEarlier(m.start_stamp_ns + 1'000'000'000);
    odometry_silent_ = false;
    if (odometry_end_ns_ && m.start_stamp_ns > *odometry_end_ns_) ++odometry_gaps_;
    if (tracker_) {
      tracker_->AddOdometry(m);
    } else {
      pending_odometry_.push_back(m);
    }
    odometry_end_ns_ = std::max(odometry_end_ns_.value_or(m.header.stamp_ns), m.header.stamp_ns);
  });
  n += TakeEach(io_->selection, "selection", [&](const msg::LandmarkSelection& m) { OnSelection(m); });
  n += TakeEach(io_->features, "feature frame", [&](const msg::FeatureFrame& frame) {
    if (frame.vehicle_id != options_.vehicle) throw InputError("a frame of vehicle '" + frame.vehicle_id + "'");
    RestartIfEarlier(frame.header.stamp_ns);
    frames_.push_back(frame);
  });
  TryBegin();
  return n;
}

void PoseSolverService::Tick(int64_t now_ns) {
  if (state() != service::LifecycleState::kActive || !tracker_) return;
  if (tracker_->iteration_open()) {
    if (!request_sent_ns_) request_sent_ns_ = now_ns;
    // After one fallback the vehicle waits only degraded_timeout_ms for an answer, until one
    // comes in time again: a selector that is away must not make every frame wait the full
    // timeout while frames queue up behind it.
    const double timeout_ms =
        degraded_ ? std::min(options_.degraded_timeout_ms, options_.selection_timeout_ms) : options_.selection_timeout_ms;
    if (static_cast<double>(now_ns - *request_sent_ns_) > timeout_ms * 1e6) {
      if (!downlink_.cache().selection().empty()) {
        degraded_ = true;
        // No answer (the selector is away or the link is down): the vehicle goes on with the
        // landmarks it holds, its cache's last selection, from near where it is now. The
        // feedback on it is dropped by the selector (it names a request it did not answer).
        localization::Selection held;
        held.request_id = tracker_->open_request_id();
        held.map_version = static_cast<map::MapVersion>(last_map_version_);
        held.landmarks = downlink_.cache().SelectionSet();
        held.candidates = held.landmarks.size();
        ++answered_from_cache_;
        request_sent_ns_.reset();
        const localization::TrackerStep step = tracker_->Continue(held);
        if (step.request) {
          Send(*step.request);
        } else {
          Publish(*step.result);
          TryBegin();
        }
        return;
      }
      ++abandoned_;
      Publish(tracker_->Abandon("no selection within " + std::to_string(options_.selection_timeout_ms) + " ms"));
      TryBegin();
    }
    return;
  }
  if (frames_.empty()) return;
  if (!waiting_since_ns_) waiting_since_ns_ = now_ns;
  if (static_cast<double>(now_ns - *waiting_since_ns_) >= options_.input_wait_ms * 1e6) {
    head_wait_over_ = true;
    TryBegin();
  }
}

}  // namespace perennial::services
