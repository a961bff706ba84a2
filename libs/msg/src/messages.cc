#include "perennial/msg/messages.h"

#include <cmath>
#include <set>
#include <string>

#include "codec.h"
#include "perennial/common/error.h"

namespace perennial::msg {
namespace {

// ---- per-struct CDR, in IDL member order ----
// Nested structs have no header of their own; the readers fill a default-constructed value.

void Put(CdrWriter& w, const CameraDescription& c) {
  w.WriteString(c.name);
  w.Write<std::uint32_t>(static_cast<std::uint32_t>(c.model));
  w.Write<std::uint32_t>(c.width);
  w.Write<std::uint32_t>(c.height);
  w.WriteSequence(c.intrinsics);
  w.WriteSequence(c.distortion);
  Put(w, c.body_from_camera);
  w.Write<double>(c.rate_hz);
}
void Get(CdrReader& r, CameraDescription* c) {
  c->name = r.ReadString("CameraDescription.name");
  const auto model = r.Read<std::uint32_t>("CameraDescription.model");
  if (model > static_cast<std::uint32_t>(CameraModel::kEquidistant)) {
    Reject("CameraDescription", "model " + std::to_string(model) + " is not a CameraModel");
  }
  c->model = static_cast<CameraModel>(model);
  c->width = r.Read<std::uint32_t>("CameraDescription.width");
  c->height = r.Read<std::uint32_t>("CameraDescription.height");
  c->intrinsics = r.ReadSequence<double>("CameraDescription.intrinsics");
  c->distortion = r.ReadSequence<double>("CameraDescription.distortion");
  Get(r, &c->body_from_camera);
  c->rate_hz = r.Read<double>("CameraDescription.rate_hz");
}

void Put(CdrWriter& w, const CameraFeatures& f) {
  w.Write<std::uint32_t>(f.camera_index);
  w.WriteSequence(f.x);
  w.WriteSequence(f.y);
  w.WriteSequence(f.size);
  w.WriteSequence(f.angle);
  w.WriteSequence(f.response);
  w.Write<std::uint32_t>(f.descriptor_bytes);
  w.WriteSequence(f.descriptors);
}
void Get(CdrReader& r, CameraFeatures* f) {
  f->camera_index = r.Read<std::uint32_t>("CameraFeatures.camera_index");
  f->x = r.ReadSequence<float>("CameraFeatures.x");
  f->y = r.ReadSequence<float>("CameraFeatures.y");
  f->size = r.ReadSequence<float>("CameraFeatures.size");
  f->angle = r.ReadSequence<float>("CameraFeatures.angle");
  f->response = r.ReadSequence<float>("CameraFeatures.response");
  f->descriptor_bytes = r.Read<std::uint32_t>("CameraFeatures.descriptor_bytes");
  f->descriptors = r.ReadSequence<std::uint8_t>("CameraFeatures.descriptors");
}

// Top-level messages.

void Put(CdrWriter& w, const PoseStamped& m) {
  Put(w, m.header);
  w.WriteString(m.child_frame_id);
  Put(w, m.pose);
}
void Get(CdrReader& r, PoseStamped* m) {
  Get(r, &m->header);
  m->child_frame_id = r.ReadString("PoseStamped.child_frame_id");
  Get(r, &m->pose);
}

void Put(CdrWriter& w, const Image& m) {
  Put(w, m.header);
  w.WriteString(m.vehicle_id);
  w.WriteString(m.camera);
  w.Write<std::uint32_t>(m.width);
  w.Write<std::uint32_t>(m.height);
  w.WriteString(m.encoding);
  w.Write<std::uint32_t>(m.step);
  w.WriteSequence(m.data);
}
void Get(CdrReader& r, Image* m) {
  Get(r, &m->header);
  m->vehicle_id = r.ReadString("Image.vehicle_id");
  m->camera = r.ReadString("Image.camera");
  m->width = r.Read<std::uint32_t>("Image.width");
  m->height = r.Read<std::uint32_t>("Image.height");
  m->encoding = r.ReadString("Image.encoding");
  m->step = r.Read<std::uint32_t>("Image.step");
  m->data = r.ReadSequence<std::uint8_t>("Image.data");
}

void Put(CdrWriter& w, const Imu& m) {
  Put(w, m.header);
  w.WriteString(m.vehicle_id);
  Put(w, m.angular_velocity);
  Put(w, m.linear_acceleration);
}
void Get(CdrReader& r, Imu* m) {
  Get(r, &m->header);
  m->vehicle_id = r.ReadString("Imu.vehicle_id");
  Get(r, &m->angular_velocity, "Imu.angular_velocity");
  Get(r, &m->linear_acceleration, "Imu.linear_acceleration");
}

void Put(CdrWriter& w, const WheelOdometry& m) {
  Put(w, m.header);
  w.WriteString(m.vehicle_id);
  w.Write<std::int64_t>(m.start_stamp_ns);
  Put(w, m.previous_from_current);
  Put(w, m.linear_velocity);
  Put(w, m.angular_velocity);
  Put(w, m.covariance);
}
void Get(CdrReader& r, WheelOdometry* m) {
  Get(r, &m->header);
  m->vehicle_id = r.ReadString("WheelOdometry.vehicle_id");
  m->start_stamp_ns = r.Read<std::int64_t>("WheelOdometry.start_stamp_ns");
  Get(r, &m->previous_from_current);
  Get(r, &m->linear_velocity, "WheelOdometry.linear_velocity");
  Get(r, &m->angular_velocity, "WheelOdometry.angular_velocity");
  Get(r, &m->covariance, "WheelOdometry.covariance");
}

void Put(CdrWriter& w, const RigDescription& m) {
  Put(w, m.header);
  w.WriteString(m.vehicle_id);
  w.WriteString(m.rig_name);
  w.WriteSequenceLength(m.cameras.size());
  for (const CameraDescription& c : m.cameras) Put(w, c);
}
void Get(CdrReader& r, RigDescription* m) {
  Get(r, &m->header);
  m->vehicle_id = r.ReadString("RigDescription.vehicle_id");
  m->rig_name = r.ReadString("RigDescription.rig_name");
  // Smallest camera: name (5) + 3 uint32 + 2 empty sequences + pose (56) + rate (8) > 80 bytes.
  const std::uint32_t n = r.ReadSequenceLength(80, "RigDescription.cameras");
  m->cameras.resize(n);
  for (CameraDescription& c : m->cameras) Get(r, &c);
}

void Put(CdrWriter& w, const FeatureFrame& m) {
  Put(w, m.header);
  w.WriteString(m.vehicle_id);
  w.Write<std::uint64_t>(m.frame_index);
  w.WriteSequenceLength(m.cameras.size());
  for (const CameraFeatures& c : m.cameras) Put(w, c);
}
void Get(CdrReader& r, FeatureFrame* m) {
  Get(r, &m->header);
  m->vehicle_id = r.ReadString("FeatureFrame.vehicle_id");
  m->frame_index = r.Read<std::uint64_t>("FeatureFrame.frame_index");
  // Smallest camera: index + 6 sequence lengths + descriptor_bytes = 32 bytes.
  const std::uint32_t n = r.ReadSequenceLength(32, "FeatureFrame.cameras");
  m->cameras.resize(n);
  for (CameraFeatures& c : m->cameras) Get(r, &c);
}

void Put(CdrWriter& w, const MapVersion& m) {
  Put(w, m.header);
  w.WriteString(m.map_id);
  w.Write<std::uint64_t>(m.version);
  w.Write<std::uint32_t>(m.session_count);
  w.Write<std::uint64_t>(m.vertex_count);
  w.Write<std::uint64_t>(m.landmark_count);
  w.WriteString(m.change);
}
void Get(CdrReader& r, MapVersion* m) {
  Get(r, &m->header);
  m->map_id = r.ReadString("MapVersion.map_id");
  m->version = r.Read<std::uint64_t>("MapVersion.version");
  m->session_count = r.Read<std::uint32_t>("MapVersion.session_count");
  m->vertex_count = r.Read<std::uint64_t>("MapVersion.vertex_count");
  m->landmark_count = r.Read<std::uint64_t>("MapVersion.landmark_count");
  m->change = r.ReadString("MapVersion.change");
}

// A capacity hint for FeatureFrame's encoding.
std::size_t FeatureFrameBytes(const FeatureFrame& m) {
  std::size_t bytes = 64;
  for (const CameraFeatures& c : m.cameras) bytes += 64 + c.count() * (20 + c.descriptor_bytes);
  return bytes;
}

}  // namespace

// ---- validation ----

void Validate(const Pose& pose, std::string_view where) {
  RequireFinite(pose.position, where, "position");
  if (!pose.orientation.coeffs().allFinite()) {
    Reject(where, "orientation has a component that is not finite");
  }
  const double norm = pose.orientation.norm();
  if (std::abs(norm - 1.0) > kUnitQuaternionTolerance) {
    Reject(where, "orientation is not a unit quaternion (norm " + std::to_string(norm) + ")");
  }
}

void Validate(const PoseStamped& message) { Validate(message.pose, "PoseStamped.pose"); }

std::uint32_t BytesPerPixel(std::string_view encoding) {
  if (encoding == "mono8") return 1;
  if (encoding == "mono16") return 2;
  if (encoding == "rgb8" || encoding == "bgr8") return 3;
  if (encoding == "rgba8" || encoding == "bgra8") return 4;
  return 0;
}

void Validate(const Image& m) {
  constexpr std::string_view kWhere = "Image";
  const std::uint32_t bpp = BytesPerPixel(m.encoding);
  if (bpp == 0) {
    Reject(kWhere,
           "encoding '" + m.encoding + "' is not one of mono8, mono16, rgb8, bgr8, rgba8, bgra8");
  }
  if (m.width == 0 || m.height == 0) {
    Reject(kWhere,
           "size " + std::to_string(m.width) + "x" + std::to_string(m.height) + " is empty");
  }
  const std::uint64_t row = static_cast<std::uint64_t>(m.width) * bpp;
  if (m.step < row) {
    Reject(kWhere, "step " + std::to_string(m.step) + " is shorter than a row of " +
                       std::to_string(m.width) + " " + m.encoding + " pixels (" +
                       std::to_string(row) + " bytes)");
  }
  const std::uint64_t expected = static_cast<std::uint64_t>(m.step) * m.height;
  if (m.data.size() != expected) {
    Reject(kWhere, "data has " + std::to_string(m.data.size()) +
                       " bytes, step * height = " + std::to_string(expected));
  }
}

void Validate(const Imu& m) {
  RequireFinite(m.angular_velocity, "Imu", "angular_velocity");
  RequireFinite(m.linear_acceleration, "Imu", "linear_acceleration");
}

void Validate(const WheelOdometry& m) {
  constexpr std::string_view kWhere = "WheelOdometry";
  if (m.start_stamp_ns > m.header.stamp_ns) {
    Reject(kWhere, "start_stamp_ns " + std::to_string(m.start_stamp_ns) +
                       " is after header.stamp_ns " + std::to_string(m.header.stamp_ns));
  }
  Validate(m.previous_from_current, "WheelOdometry.previous_from_current");
  RequireFinite(m.linear_velocity, kWhere, "linear_velocity");
  RequireFinite(m.angular_velocity, kWhere, "angular_velocity");
  RequireCovariance(m.covariance, kWhere, "covariance");
}

std::string_view CameraModelName(CameraModel model) {
  switch (model) {
    case CameraModel::kPinhole:
      return "pinhole";
    case CameraModel::kPinholeRadtan:
      return "pinhole-radtan";
    case CameraModel::kEquidistant:
      return "equidistant";
  }
  throw InputError("CameraModel " + std::to_string(static_cast<std::uint32_t>(model)) +
                   " is not a known camera model");
}

CameraModel ParseCameraModel(std::string_view name) {
  for (CameraModel m :
       {CameraModel::kPinhole, CameraModel::kPinholeRadtan, CameraModel::kEquidistant}) {
    if (name == CameraModelName(m)) return m;
  }
  throw InputError("camera model '" + std::string(name) +
                   "' is not one of pinhole, pinhole-radtan, equidistant");
}

std::size_t DistortionCount(CameraModel model) { return model == CameraModel::kPinhole ? 0 : 4; }

void Validate(const CameraDescription& m) {
  const std::string where = "CameraDescription '" + m.name + "'";
  RequireNotEmpty(m.name, "CameraDescription", "name");
  const std::string_view model = CameraModelName(m.model);
  if (m.width == 0 || m.height == 0) {
    Reject(where, "size " + std::to_string(m.width) + "x" + std::to_string(m.height) + " is empty");
  }
  if (m.intrinsics.size() != 4) {
    Reject(where, "has " + std::to_string(m.intrinsics.size()) +
                      " intrinsics, expected 4 (fx, fy, cx, cy)");
  }
  for (double v : m.intrinsics) RequireFinite(v, where, "intrinsics");
  if (m.intrinsics[0] <= 0.0 || m.intrinsics[1] <= 0.0) {
    Reject(where, "focal lengths must be positive");
  }
  if (m.distortion.size() != DistortionCount(m.model)) {
    Reject(where, "has " + std::to_string(m.distortion.size()) +
                      " distortion coefficients, model " + std::string(model) + " takes " +
                      std::to_string(DistortionCount(m.model)));
  }
  for (double v : m.distortion) RequireFinite(v, where, "distortion");
  Validate(m.body_from_camera, where + " body_from_camera");
  if (!(m.rate_hz > 0.0) || !std::isfinite(m.rate_hz)) {
    Reject(where, "rate_hz " + std::to_string(m.rate_hz) + " is not a positive rate");
  }
}

void Validate(const RigDescription& m) {
  RequireNotEmpty(m.vehicle_id, "RigDescription", "vehicle_id");
  if (m.cameras.empty()) Reject("RigDescription", "has no camera");
  std::set<std::string> names;
  for (const CameraDescription& c : m.cameras) {
    Validate(c);
    if (!names.insert(c.name).second) {
      Reject("RigDescription", "camera name '" + c.name + "' appears twice");
    }
  }
}

void Validate(const CameraFeatures& m) {
  const std::string where = "CameraFeatures[" + std::to_string(m.camera_index) + "]";
  const std::size_t n = m.x.size();
  const auto check_length = [&](const std::vector<float>& v, std::string_view field,
                                bool optional) {
    if (v.size() == n || (optional && v.empty())) return;
    Reject(where, std::string(field) + " has " + std::to_string(v.size()) + " values for " +
                      std::to_string(n) + " keypoints");
  };
  check_length(m.y, "y", false);
  check_length(m.size, "size", true);
  check_length(m.angle, "angle", true);
  check_length(m.response, "response", true);
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(m.x[i]) || !std::isfinite(m.y[i])) {
      Reject(where, "keypoint " + std::to_string(i) + " is not finite");
    }
  }
  const std::uint64_t expected = static_cast<std::uint64_t>(n) * m.descriptor_bytes;
  if (m.descriptors.size() != expected) {
    Reject(where, "descriptors has " + std::to_string(m.descriptors.size()) + " bytes, " +
                      std::to_string(n) + " keypoints * " + std::to_string(m.descriptor_bytes) +
                      " descriptor_bytes = " + std::to_string(expected));
  }
}

void Validate(const FeatureFrame& m) {
  RequireNotEmpty(m.vehicle_id, "FeatureFrame", "vehicle_id");
  std::set<std::uint32_t> indices;
  for (const CameraFeatures& c : m.cameras) {
    Validate(c);
    if (!indices.insert(c.camera_index).second) {
      Reject("FeatureFrame", "camera_index " + std::to_string(c.camera_index) + " appears twice");
    }
  }
}

void Validate(const MapVersion& m) { RequireNotEmpty(m.map_id, "MapVersion", "map_id"); }

// ---- CDR ----

PERENNIAL_MSG_DEFINE_CODEC(PoseStamped, 128)
PERENNIAL_MSG_DEFINE_CODEC(Image, 96 + m.data.size() + m.camera.size() + m.header.frame_id.size())
PERENNIAL_MSG_DEFINE_CODEC(Imu, 128)
PERENNIAL_MSG_DEFINE_CODEC(WheelOdometry, 448)
PERENNIAL_MSG_DEFINE_CODEC(CameraDescription, 192)
PERENNIAL_MSG_DEFINE_CODEC(RigDescription, 64 + 192 * m.cameras.size())
PERENNIAL_MSG_DEFINE_CODEC(CameraFeatures, 64 + m.count() * (20 + m.descriptor_bytes))
PERENNIAL_MSG_DEFINE_CODEC(FeatureFrame, FeatureFrameBytes(m))
PERENNIAL_MSG_DEFINE_CODEC(MapVersion, 128)

}  // namespace perennial::msg
