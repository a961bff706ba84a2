#include "perennial/msg/rig_conversion.h"

#include <string>

#include "perennial/common/error.h"

namespace perennial::msg {

namespace {

geometry::CameraModel ToGeometryModel(CameraModel model) {
  switch (model) {
    case CameraModel::kPinhole:
      return geometry::CameraModel::kPinhole;
    case CameraModel::kPinholeRadtan:
      return geometry::CameraModel::kRadialTangential;
    case CameraModel::kEquidistant:
      return geometry::CameraModel::kEquidistant;
  }
  throw InputError("RigDescription: unknown camera model " +
                   std::to_string(static_cast<unsigned>(model)));
}

}  // namespace

geometry::CameraRig RigFromMessage(const RigDescription& rig) {
  Validate(rig);
  geometry::CameraRig out;
  for (const CameraDescription& c : rig.cameras) {
    geometry::CameraParameters p;
    p.model = ToGeometryModel(c.model);
    p.width = static_cast<int>(c.width);
    p.height = static_cast<int>(c.height);
    p.fx = c.intrinsics.at(0);
    p.fy = c.intrinsics.at(1);
    p.cx = c.intrinsics.at(2);
    p.cy = c.intrinsics.at(3);
    for (size_t i = 0; i < c.distortion.size() && i < p.distortion.size(); ++i) {
      p.distortion[i] = c.distortion[i];
    }
    std::string why;
    if (!p.Check(&why)) throw InputError("RigDescription: camera " + c.name + ": " + why);
    const geometry::Rigid3d body_from_camera(c.body_from_camera.orientation.normalized(),
                                             c.body_from_camera.position);
    out.Add(c.name, geometry::Camera(p), body_from_camera);
  }
  return out;
}

std::string RigLayout(const RigDescription& rig) {
  std::string out;
  for (const CameraDescription& c : rig.cameras) {
    if (!out.empty()) out += ", ";
    out += c.name;
    out += ' ';
    out += std::to_string(c.width);
    out += 'x';
    out += std::to_string(c.height);
    out += ' ';
    out += CameraModelName(c.model);
  }
  return out;
}

}  // namespace perennial::msg
