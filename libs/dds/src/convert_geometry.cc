// IDL C structs <-> domain structs for idl/perennial/msg/geometry.idl.
#include <cstring>

#include "convert.h"

namespace perennial::dds {
namespace convert {

void ToC(const msg::Header& in, perennial_msg_Header* out) {
  out->stamp_ns = in.stamp_ns;
  out->frame_id = Borrow(in.frame_id);
}

msg::Header FromC(const perennial_msg_Header& in) { return {in.stamp_ns, Copy(in.frame_id)}; }

void ToC(const Eigen::Vector3d& in, perennial_msg_Vector3* out) {
  out->x = in.x();
  out->y = in.y();
  out->z = in.z();
}

Eigen::Vector3d FromC(const perennial_msg_Vector3& in) { return {in.x, in.y, in.z}; }

void ToC(const msg::Pose& in, perennial_msg_Pose* out) {
  ToC(in.position, &out->position);
  out->orientation.x = in.orientation.x();
  out->orientation.y = in.orientation.y();
  out->orientation.z = in.orientation.z();
  out->orientation.w = in.orientation.w();
}

msg::Pose FromC(const perennial_msg_Pose& in) {
  msg::Pose out;
  out.position = FromC(in.position);
  // Eigen's constructor takes (w, x, y, z).
  out.orientation =
      Eigen::Quaterniond(in.orientation.w, in.orientation.x, in.orientation.y, in.orientation.z);
  return out;
}

void ToC(const msg::PoseCovariance& in, double (&out)[36]) {
  std::memcpy(out, in.data(), sizeof(out));
}

msg::PoseCovariance FromC(const double (&in)[36]) {
  msg::PoseCovariance out;
  std::memcpy(out.data(), in, sizeof(in));
  return out;
}

}  // namespace convert

void TopicTraits<msg::PoseStamped>::ToC(const msg::PoseStamped& in, CType* out, BorrowArena*) {
  convert::ToC(in.header, &out->header);
  out->child_frame_id = convert::Borrow(in.child_frame_id);
  convert::ToC(in.pose, &out->pose);
}

msg::PoseStamped TopicTraits<msg::PoseStamped>::FromC(const CType& in) {
  msg::PoseStamped out;
  out.header = convert::FromC(in.header);
  out.child_frame_id = convert::Copy(in.child_frame_id);
  out.pose = convert::FromC(in.pose);
  msg::Validate(out);
  return out;
}

}  // namespace perennial::dds
