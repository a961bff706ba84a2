#pragma once
// The camera front-end of one vehicle (vehicle side): the rig's images turned into feature
// frames (features::FeatureExtractor: keypoints and descriptors per camera), all in the
// vehicle's partition.
//
//   in   rig (latched), camera images
//   out  feature frames for the pose solver
//
// The images of one instant (equal stamps) form one frame, as the offline commands group them: a
// frame is sent once every camera of the rig has its image, or, with some missing, when an image
// of a later instant arrives (a lost image should not hold back the frames after it). A vehicle
// whose recordings already hold features (the simulator's) needs no front-end.
#include <map>
#include <optional>
#include <string>

#include "perennial/dds/topics.h"
#include "perennial/features/extractor.h"
#include "perennial/geometry/camera_rig.h"
#include "perennial/service/node.h"

namespace perennial::services {

class CameraFrontendService : public service::Node {
 public:
  CameraFrontendService(const dds::Participant& participant, const std::string& name);
  ~CameraFrontendService() override;

  std::string EffectiveOptions() const override;
  nlohmann::json Detail() const override;

 protected:
  void OnConfigure(YamlFields& fields) override;
  size_t OnSpin() override;

 private:
  struct Io;
  void OnImage(const msg::Image& image);
  void Emit(int64_t stamp_ns);

  std::string vehicle_;
  features::ExtractorOptions extractor_options_;
  std::unique_ptr<Io> io_;
  std::optional<msg::RigDescription> rig_message_;
  std::optional<geometry::CameraRig> rig_;
  std::optional<features::FeatureExtractor> extractor_;
  // Images waiting for the rest of their instant: stamp -> camera index -> features.
  std::map<int64_t, std::map<uint32_t, msg::CameraFeatures>> pending_;
  uint64_t next_frame_index_ = 0;
  uint64_t frames_ = 0;
  uint64_t partial_frames_ = 0;
};

}  // namespace perennial::services
