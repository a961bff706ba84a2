#include "odometry_service.h"

#include <sstream>

#include "perennial/common/error.h"

namespace perennial::services {

struct OdometryService::Io {
  Io(const dds::Participant& p, const dds::Partitions& partition)
      : wheel_topic(dds::Topic<msg::WheelOdometry>(p, dds::topics::kWheelOdometry)),
        odometry_topic(dds::Topic<msg::WheelOdometry>(p, dds::topics::kOdometry)),
        wheel(p, wheel_topic, partition),
        odometry(p, odometry_topic, partition) {}
  dds::Topic<msg::WheelOdometry> wheel_topic;
  dds::Topic<msg::WheelOdometry> odometry_topic;
  dds::Reader<msg::WheelOdometry> wheel;
  dds::Writer<msg::WheelOdometry> odometry;
};

OdometryService::OdometryService(const dds::Participant& participant, const std::string& name)
    : Node("odometry", name, participant) {}

OdometryService::~OdometryService() = default;

void OdometryService::OnConfigure(YamlFields& f) {
  f.GetString("vehicle", &vehicle_);
  if (vehicle_.empty()) f.Fail("vehicle", "must name the vehicle");
  double merge_ms = 0.0;
  f.GetNumber("merge_ms", 0.0, 10000.0, &merge_ms);
  merge_ns_ = static_cast<int64_t>(merge_ms * 1e6);
  io_ = std::make_unique<Io>(participant(), dds::VehiclePartition(vehicle_));
  Watch(io_->wheel);
}

std::string OdometryService::EffectiveOptions() const {
  std::ostringstream s;
  s << "vehicle: " << vehicle_ << "\nmerge_ms: " << static_cast<double>(merge_ns_) / 1e6;
  return s.str();
}

nlohmann::json OdometryService::Detail() const {
  return {{"vehicle", vehicle_}, {"forwarded", forwarded_}, {"restarts", restarts_}, {"gaps", gaps_}};
}

void OdometryService::Flush() {
  if (!merged_) return;
  io_->odometry.Write(*merged_);
  merged_.reset();
  ++forwarded_;
  CountOut();
}

void OdometryService::OnIncrement(const msg::WheelOdometry& m) {
  if (m.vehicle_id != vehicle_) throw InputError("an increment of vehicle '" + m.vehicle_id + "'");
  if (last_start_ns_ && m.start_stamp_ns < *last_start_ns_) {
    // Before the previous increment began: a new stream (a replayed sortie, a restarted encoder).
    Flush();
    last_end_ns_.reset();
    ++restarts_;
  }
  if (last_end_ns_ && m.start_stamp_ns < *last_end_ns_) {
    throw InputError("an increment starting at " + std::to_string(m.start_stamp_ns) +
                     " ns overlaps the previous one, which ended at " + std::to_string(*last_end_ns_) + " ns");
  }
  // An increment that starts after the previous one ended: the motion between them is missing
  // (an increment lost on the way, or the sensor's own gap), and the integration bridges it as
  // standing still.
  if (last_end_ns_ && m.start_stamp_ns > *last_end_ns_) ++gaps_;
  last_end_ns_ = m.header.stamp_ns;
  last_start_ns_ = m.start_stamp_ns;
  if (merged_ && (m.start_stamp_ns != merged_->header.stamp_ns ||
                  m.header.stamp_ns - merged_->start_stamp_ns > merge_ns_)) {
    Flush();
  }
  if (!merged_) {
    merged_ = m;
  } else {
    // Compose: previous_from_current of the merged span.
    const Eigen::Quaterniond q = (merged_->previous_from_current.orientation * m.previous_from_current.orientation).normalized();
    merged_->previous_from_current.position += merged_->previous_from_current.orientation * m.previous_from_current.position;
    merged_->previous_from_current.orientation = q;
    merged_->header.stamp_ns = m.header.stamp_ns;
    merged_->covariance += m.covariance;  // independent increments, rotated frames neglected
  }
  if (merge_ns_ == 0) Flush();
}

void OdometryService::OnShutdown() { Flush(); }

size_t OdometryService::OnSpin() {
  return TakeEach(io_->wheel, "wheel odometry", [&](const msg::WheelOdometry& m) { OnIncrement(m); });
}

}  // namespace perennial::services
