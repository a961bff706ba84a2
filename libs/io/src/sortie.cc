#include "perennial/io/sortie.h"

#include <algorithm>
#include <map>
#include <string>

#include "perennial/common/error.h"
#include "perennial/io/recording.h"
#include "perennial/msg/rig_conversion.h"

namespace perennial::io {

namespace {

std::optional<geometry::Rigid3d> PoseAt(const eval::Trajectory& trajectory, int64_t stamp_ns) {
  const auto& poses = trajectory.poses;
  const auto after = std::lower_bound(
      poses.begin(), poses.end(), stamp_ns,
      [](const eval::StampedPose& p, int64_t s) { return p.stamp_ns < s; });
  if (after != poses.end() && after->stamp_ns == stamp_ns) return after->world_from_body;
  if (after == poses.begin() || after == poses.end()) return std::nullopt;
  const eval::StampedPose& before = *(after - 1);
  const double t = static_cast<double>(stamp_ns - before.stamp_ns) /
                   static_cast<double>(after->stamp_ns - before.stamp_ns);
  return geometry::Interpolate(before.world_from_body, after->world_from_body, t);
}

// The poses on `topic`, sorted, one per stamp.
eval::Trajectory ReadTrajectory(McapReader& reader, std::string_view topic) {
  std::vector<msg::PoseStamped> poses = ReadTopic<msg::PoseStamped>(reader, topic);
  std::sort(poses.begin(), poses.end(), [](const msg::PoseStamped& a, const msg::PoseStamped& b) {
    return a.header.stamp_ns < b.header.stamp_ns;
  });
  eval::Trajectory out;
  for (const msg::PoseStamped& p : poses) {
    if (!out.poses.empty() && out.poses.back().stamp_ns == p.header.stamp_ns) continue;
    out.poses.push_back({p.header.stamp_ns, geometry::Rigid3d(p.pose.orientation.normalized(), p.pose.position)});
  }
  return out;
}

}  // namespace

std::optional<geometry::Rigid3d> Sortie::GroundTruthAt(int64_t stamp_ns) const {
  return PoseAt(ground_truth, stamp_ns);
}

std::optional<geometry::Rigid3d> Sortie::ReferenceAt(int64_t stamp_ns) const {
  return PoseAt(reference.empty() ? ground_truth : reference, stamp_ns);
}

namespace {

// The selected indices of `count` frames in time order whatever the step's sign.
std::vector<size_t> Selected(const FrameSlice& slice, size_t count, const std::string& where) {
  std::vector<size_t> selected = slice.Indices(count);
  std::sort(selected.begin(), selected.end());
  if (selected.empty()) {
    throw InputError(where + "the frame slice selects none of the " + std::to_string(count) + " frames");
  }
  return selected;
}

}  // namespace

Sortie ReadSortie(const std::filesystem::path& path, const FrameSlice& slice, const SortieReadOptions& options) {
  McapReader reader = McapReader::Open(path);
  const std::string where = path.string() + ": ";
  // The reader recovers what precedes damage (for `perennial mcap --recover`), but a sortie read
  // in part would be taken as a shorter, complete one: mapped, ingested and evaluated as such.
  const McapReadStatus& status = reader.status();
  if (status.damaged) {
    throw InputError(where + "damaged or truncated recording (first damage at byte offset " +
                     std::to_string(status.damage_offset) + "): " + status.message +
                     "; a sortie is read only whole");
  }
  Sortie out;
  out.path = path;
  const auto rigs = ReadTopic<msg::RigDescription>(reader, topics::kRig);
  if (rigs.empty()) throw InputError(where + "no rig description on " + std::string(topics::kRig));
  out.rig_message = rigs.front();
  out.rig = msg::RigFromMessage(out.rig_message);

  out.ground_truth = ReadTrajectory(reader, topics::kGroundTruthPose);
  out.reference = ReadTrajectory(reader, topics::kReferencePose);
  for (const msg::PoseStamped& p : ReadTopic<msg::PoseStamped>(reader, topics::kGnssFix)) {
    out.gnss.push_back({p.header.stamp_ns, p.pose.position});
  }
  std::stable_sort(out.gnss.begin(), out.gnss.end(),
                   [](const GnssFix& a, const GnssFix& b) { return a.stamp_ns < b.stamp_ns; });
  out.odometry = ReadTopic<msg::WheelOdometry>(reader, topics::kWheelOdometry);

  std::vector<msg::FeatureFrame> features = ReadTopic<msg::FeatureFrame>(reader, topics::kFeatures);
  if (!features.empty()) {
    out.has_features = true;
    out.frame_count = features.size();
    for (size_t index : Selected(slice, features.size(), where)) {
      SortieFrame frame;
      frame.index = index;
      frame.stamp_ns = features[index].header.stamp_ns;
      frame.features = std::move(features[index]);
      out.frames.push_back(std::move(frame));
    }
    return out;
  }
  if (!options.read_images) return out;

  // Images of the rig's cameras, grouped by stamp into frames.
  std::map<int64_t, SortieFrame> by_stamp;
  for (size_t c = 0; c < out.rig.size(); ++c) {
    const std::string topic = topics::CameraImage(out.rig.at(c).name);
    for (msg::Image& image : ReadTopic<msg::Image>(reader, topic)) {
      SortieFrame& frame = by_stamp[image.header.stamp_ns];
      frame.stamp_ns = image.header.stamp_ns;
      if (std::find(frame.image_cameras.begin(), frame.image_cameras.end(), c) != frame.image_cameras.end()) {
        throw InputError(where + topic + " has two images at stamp " + std::to_string(image.header.stamp_ns));
      }
      frame.image_cameras.push_back(static_cast<uint32_t>(c));
      frame.images.push_back(std::move(image));
    }
  }
  if (by_stamp.empty()) {
    throw InputError(where + "neither feature frames on " + std::string(topics::kFeatures) +
                     " nor images of the rig's cameras (" + topics::CameraImage(out.rig.at(0).name) + ", ...)");
  }
  std::vector<SortieFrame> all;
  all.reserve(by_stamp.size());
  for (auto& [stamp, frame] : by_stamp) all.push_back(std::move(frame));
  out.frame_count = all.size();
  for (size_t index : Selected(slice, all.size(), where)) {
    all[index].index = index;
    out.frames.push_back(std::move(all[index]));
  }
  return out;
}

}  // namespace perennial::io
