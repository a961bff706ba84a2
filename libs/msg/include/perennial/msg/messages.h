#pragma once
// Domain message types: plain C++ mirrors of the DDS topic types in idl/perennial/msg/*.idl, and
// their CDR encoding. Encode(x) produces exactly the bytes Cyclone DDS puts on the wire for the
// same sample (XCDR1, little-endian, with the 4-byte encapsulation header and end padding), so a
// recording of Encode() output and a capture of DDS traffic are interchangeable.
//
// Every message has a Validate() that throws perennial::InputError naming the type and the field
// at fault. Encode() validates before encoding (nothing malformed goes out); Decode<T>() rejects
// truncated or malformed bytes and messages that decode but do not validate (NaN poses, image
// sizes that do not add up, ...). Neither ever reads or writes out of bounds.
//
// This header holds the recorded types (sensors, rig, features, the map version); the mesh's
// traffic is in messages_localization.h, messages_map.h, messages_upload.h, messages_service.h
// and messages_vehicle.h (the vehicle's link), the simulator's ground truth in messages_sim.h.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "perennial/msg/message_traits.h"

namespace perennial::msg {

// ---- geometry.idl -------------------------------------------------------------------------

// When and in which frame a message holds; stamp_ns is sensor time, never a middleware stamp.
struct Header {
  std::int64_t stamp_ns = 0;
  std::string frame_id;
  friend bool operator==(const Header&, const Header&) = default;
};

// The rigid transform target_from_source; the field or topic name states both frames.
// orientation must be a unit quaternion (|q| within kUnitQuaternionTolerance of 1).
struct Pose {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  friend bool operator==(const Pose& a, const Pose& b) {
    return a.position == b.position && a.orientation.coeffs() == b.orientation.coeffs();
  }
};

// A normalized double quaternion has |q| - 1 of order 1e-16; 1e-6 still rejects anything that
// was never normalized while letting float-normalized inputs (error ~1e-7) through.
inline constexpr double kUnitQuaternionTolerance = 1e-6;

// header.frame_id is the target frame, child_frame_id the source frame of `pose`
// (pose = header.frame_id _from_ child_frame_id).
struct PoseStamped {
  Header header;
  std::string child_frame_id;
  Pose pose;
  friend bool operator==(const PoseStamped&, const PoseStamped&) = default;
};

// The child_frame_id of a PoseStamped that is a GNSS position fix: a position, no orientation.
inline constexpr std::string_view kGnssFrame = "gnss";

// ---- sensors.idl --------------------------------------------------------------------------

// Known pixel encodings and their bytes per pixel; 0 for an unknown encoding.
std::uint32_t BytesPerPixel(std::string_view encoding);

// height rows of step bytes; step >= width * BytesPerPixel(encoding), data.size() == step * height.
struct Image {
  Header header;
  std::string vehicle_id;
  std::string camera;
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::string encoding;
  std::uint32_t step = 0;
  std::vector<std::uint8_t> data;
  friend bool operator==(const Image&, const Image&) = default;
};

// In the IMU frame (header.frame_id): rad/s and m/s^2.
struct Imu {
  Header header;
  std::string vehicle_id;
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();
  Eigen::Vector3d linear_acceleration = Eigen::Vector3d::Zero();
  friend bool operator==(const Imu&, const Imu&) = default;
};

// The covariance of a pose or a pose increment: 6x6, row-major as on the wire, ordered
// (x, y, z, rotation x, y, z) with rotations as a tangent-space vector (m^2, rad^2); valid when
// finite and symmetric with a non-negative diagonal.
using PoseCovariance = Eigen::Matrix<double, 6, 6, Eigen::RowMajor>;

// Motion between start_stamp_ns and header.stamp_ns (start <= end). covariance is that of the
// increment.
struct WheelOdometry {
  using Covariance = PoseCovariance;
  Header header;
  std::string vehicle_id;
  std::int64_t start_stamp_ns = 0;
  Pose previous_from_current;
  Eigen::Vector3d linear_velocity = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();
  Covariance covariance = Covariance::Zero();
  friend bool operator==(const WheelOdometry&, const WheelOdometry&) = default;
};

// ---- rig.idl ------------------------------------------------------------------------------

// Values match the IDL enum (they are on the wire).
enum class CameraModel : std::uint32_t { kPinhole = 0, kPinholeRadtan = 1, kEquidistant = 2 };

// "pinhole", "pinhole-radtan", "equidistant".
std::string_view CameraModelName(CameraModel model);
// Inverse of CameraModelName; throws InputError naming the accepted names.
CameraModel ParseCameraModel(std::string_view name);
// Distortion coefficients the model takes: 0 for pinhole, 4 for the others.
std::size_t DistortionCount(CameraModel model);

// intrinsics = (fx, fy, cx, cy) in pixels, fx and fy > 0; distortion has DistortionCount(model)
// coefficients; rate_hz > 0.
struct CameraDescription {
  std::string name;
  CameraModel model = CameraModel::kPinhole;
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::vector<double> intrinsics;
  std::vector<double> distortion;
  Pose body_from_camera;
  double rate_hz = 0.0;
  friend bool operator==(const CameraDescription&, const CameraDescription&) = default;
};

// At least one camera; camera names are unique.
struct RigDescription {
  Header header;
  std::string vehicle_id;
  std::string rig_name;
  std::vector<CameraDescription> cameras;
  friend bool operator==(const RigDescription&, const RigDescription&) = default;
};

// ---- features.idl -------------------------------------------------------------------------

// Keypoint i is (x[i], y[i]) in pixels. size, angle (degrees) and response are optional: each is
// empty or as long as x. descriptors holds x.size() * descriptor_bytes bytes, row after row.
struct CameraFeatures {
  std::uint32_t camera_index = 0;
  std::vector<float> x;
  std::vector<float> y;
  std::vector<float> size;
  std::vector<float> angle;
  std::vector<float> response;
  std::uint32_t descriptor_bytes = 0;
  std::vector<std::uint8_t> descriptors;
  std::size_t count() const { return x.size(); }
  friend bool operator==(const CameraFeatures&, const CameraFeatures&) = default;
};

// All cameras of one rig instant; camera_index values are unique.
struct FeatureFrame {
  Header header;
  std::string vehicle_id;
  std::uint64_t frame_index = 0;
  std::vector<CameraFeatures> cameras;
  friend bool operator==(const FeatureFrame&, const FeatureFrame&) = default;
};

// ---- map.idl ------------------------------------------------------------------------------

// Latched state of the map store; map_id is not empty.
struct MapVersion {
  Header header;
  std::string map_id;
  std::uint64_t version = 0;
  std::uint32_t session_count = 0;
  std::uint64_t vertex_count = 0;
  std::uint64_t landmark_count = 0;
  std::string change;
  friend bool operator==(const MapVersion&, const MapVersion&) = default;
};

// ---- names, validation and CDR ------------------------------------------------------------

PERENNIAL_MSG_MESSAGE(PoseStamped, "perennial/msg/geometry.idl");
PERENNIAL_MSG_MESSAGE(Image, "perennial/msg/sensors.idl");
PERENNIAL_MSG_MESSAGE(Imu, "perennial/msg/sensors.idl");
PERENNIAL_MSG_MESSAGE(WheelOdometry, "perennial/msg/sensors.idl");
PERENNIAL_MSG_MESSAGE(CameraDescription, "perennial/msg/rig.idl");
PERENNIAL_MSG_MESSAGE(RigDescription, "perennial/msg/rig.idl");
PERENNIAL_MSG_MESSAGE(CameraFeatures, "perennial/msg/features.idl");
PERENNIAL_MSG_MESSAGE(FeatureFrame, "perennial/msg/features.idl");
PERENNIAL_MSG_MESSAGE(MapVersion, "perennial/msg/map.idl");

// Throw InputError("<Type>: <field> ...") when the message breaks its contract above.
void Validate(const Pose& pose, std::string_view where = "Pose");
void Validate(const PoseStamped& message);
void Validate(const Image& message);
void Validate(const Imu& message);
void Validate(const WheelOdometry& message);
void Validate(const CameraDescription& message);
void Validate(const RigDescription& message);
void Validate(const CameraFeatures& message);
void Validate(const FeatureFrame& message);
void Validate(const MapVersion& message);

std::vector<std::uint8_t> Encode(const PoseStamped& message);
std::vector<std::uint8_t> Encode(const Image& message);
std::vector<std::uint8_t> Encode(const Imu& message);
std::vector<std::uint8_t> Encode(const WheelOdometry& message);
std::vector<std::uint8_t> Encode(const CameraDescription& message);
std::vector<std::uint8_t> Encode(const RigDescription& message);
std::vector<std::uint8_t> Encode(const CameraFeatures& message);
std::vector<std::uint8_t> Encode(const FeatureFrame& message);
std::vector<std::uint8_t> Encode(const MapVersion& message);

}  // namespace perennial::msg
