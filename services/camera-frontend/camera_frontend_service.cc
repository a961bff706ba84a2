#include "camera_frontend_service.h"

#include <sstream>

#include "perennial/common/error.h"
#include "perennial/msg/rig_conversion.h"

namespace perennial::services {

struct CameraFrontendService::Io {
  Io(const dds::Participant& p, const dds::Partitions& partition)
      : rig_topic(p, dds::topics::kRig),
        image_topic(p, dds::topics::kImages),
        features_topic(p, dds::topics::kFeatures),
        rig(p, rig_topic, partition),
        images(p, image_topic, partition),
        features(p, features_topic, partition) {}
  dds::Topic<msg::RigDescription> rig_topic;
  dds::Topic<msg::Image> image_topic;
  dds::Topic<msg::FeatureFrame> features_topic;
  dds::Reader<msg::RigDescription> rig;
  dds::Reader<msg::Image> images;
  dds::Writer<msg::FeatureFrame> features;
};

CameraFrontendService::CameraFrontendService(const dds::Participant& participant, const std::string& name)
    : Node("camera-frontend", name, participant) {}

CameraFrontendService::~CameraFrontendService() = default;

void CameraFrontendService::OnConfigure(YamlFields& f) {
  f.GetString("vehicle", &vehicle_);
  if (vehicle_.empty()) f.Fail("vehicle", "must name the vehicle");
  // Per rig, split over its cameras when the rig arrives (features::ForRig).
  f.GetInt("keypoints", 10, 100000, &extractor_options_.keypoints_per_rig);
  std::string why;
  if (!extractor_options_.Check(&why)) f.Fail("options", why);
  io_ = std::make_unique<Io>(participant(), dds::VehiclePartition(vehicle_));
  Watch(io_->rig);
  Watch(io_->images);
}

std::string CameraFrontendService::EffectiveOptions() const {
  std::ostringstream s;
  s << "vehicle: " << vehicle_ << "\nkeypoints: " << extractor_options_.keypoints_per_rig << "\ndetector: "
    << features::DetectorName(extractor_options_.detector)
    << "\ndescriptor: " << features::DescriptorName(extractor_options_.descriptor);
  return s.str();
}

nlohmann::json CameraFrontendService::Detail() const {
  return {{"vehicle", vehicle_}, {"frames", frames_}, {"partial_frames", partial_frames_}, {"has_rig", rig_.has_value()}};
}

void CameraFrontendService::Emit(int64_t stamp_ns) {
  auto it = pending_.find(stamp_ns);
  if (it == pending_.end()) return;
  msg::FeatureFrame frame;
  frame.header.stamp_ns = stamp_ns;
  frame.header.frame_id = "body";
  frame.vehicle_id = vehicle_;
  frame.frame_index = next_frame_index_++;
  for (auto& [camera, features] : it->second) frame.cameras.push_back(std::move(features));
  if (frame.cameras.size() < rig_->size()) ++partial_frames_;
  pending_.erase(it);
  io_->features.Write(frame);
  ++frames_;
  CountOut();
}

void CameraFrontendService::OnImage(const msg::Image& image) {
  if (image.vehicle_id != vehicle_) throw InputError("an image of vehicle '" + image.vehicle_id + "'");
  if (!rig_) throw InputError("an image before the rig description (no calibration yet)");
  uint32_t camera = 0;
  while (camera < rig_->size() && rig_->at(camera).name != image.camera) ++camera;
  if (camera == rig_->size()) throw InputError("an image of camera '" + image.camera + "', which the rig does not hold");
  const geometry::Camera& model = rig_->at(camera).camera;
  if (static_cast<int>(image.width) != model.width() || static_cast<int>(image.height) != model.height()) {
    throw InputError("an image of camera " + image.camera + " is " + std::to_string(image.width) + "x" +
                     std::to_string(image.height) + " but its calibration is " + std::to_string(model.width()) + "x" +
                     std::to_string(model.height()));
  }
  const int64_t stamp = image.header.stamp_ns;
  // Earlier instants still waiting lost an image: send them as they are.
  while (!pending_.empty() && pending_.begin()->first < stamp) Emit(pending_.begin()->first);
  pending_[stamp][camera] = extractor_->Extract(image, camera);
  if (pending_[stamp].size() == rig_->size()) Emit(stamp);
}

size_t CameraFrontendService::OnSpin() {
  size_t n = TakeEach(io_->rig, "rig", [&](const msg::RigDescription& rig) {
    if (rig.vehicle_id != vehicle_) throw InputError("a rig of vehicle '" + rig.vehicle_id + "'");
    if (rig_message_ && *rig_message_ == rig) return;
    rig_.emplace(msg::RigFromMessage(rig));
    rig_message_ = rig;
    extractor_.emplace(features::ForRig(extractor_options_, rig_->size()));
  });
  n += TakeEach(io_->images, "image", [&](const msg::Image& image) { OnImage(image); });
  return n;
}

}  // namespace perennial::services
