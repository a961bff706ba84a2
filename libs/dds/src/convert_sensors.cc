// IDL C structs <-> domain structs for idl/perennial/msg/sensors.idl.
#include "convert.h"

namespace perennial::dds {

using convert::Borrow;
using convert::Copy;

void TopicTraits<msg::Image>::ToC(const msg::Image& in, CType* out, BorrowArena*) {
  convert::ToC(in.header, &out->header);
  out->vehicle_id = Borrow(in.vehicle_id);
  out->camera = Borrow(in.camera);
  out->width = in.width;
  out->height = in.height;
  out->encoding = Borrow(in.encoding);
  out->step = in.step;
  Borrow(in.data, &out->data);
}

msg::Image TopicTraits<msg::Image>::FromC(const CType& in) {
  msg::Image out;
  out.header = convert::FromC(in.header);
  out.vehicle_id = Copy(in.vehicle_id);
  out.camera = Copy(in.camera);
  out.width = in.width;
  out.height = in.height;
  out.encoding = Copy(in.encoding);
  out.step = in.step;
  out.data = Copy<std::uint8_t>(in.data);
  msg::Validate(out);
  return out;
}

void TopicTraits<msg::Imu>::ToC(const msg::Imu& in, CType* out, BorrowArena*) {
  convert::ToC(in.header, &out->header);
  out->vehicle_id = Borrow(in.vehicle_id);
  convert::ToC(in.angular_velocity, &out->angular_velocity);
  convert::ToC(in.linear_acceleration, &out->linear_acceleration);
}

msg::Imu TopicTraits<msg::Imu>::FromC(const CType& in) {
  msg::Imu out;
  out.header = convert::FromC(in.header);
  out.vehicle_id = Copy(in.vehicle_id);
  out.angular_velocity = convert::FromC(in.angular_velocity);
  out.linear_acceleration = convert::FromC(in.linear_acceleration);
  msg::Validate(out);
  return out;
}

void TopicTraits<msg::WheelOdometry>::ToC(const msg::WheelOdometry& in, CType* out, BorrowArena*) {
  convert::ToC(in.header, &out->header);
  out->vehicle_id = Borrow(in.vehicle_id);
  out->start_stamp_ns = in.start_stamp_ns;
  convert::ToC(in.previous_from_current, &out->previous_from_current);
  convert::ToC(in.linear_velocity, &out->linear_velocity);
  convert::ToC(in.angular_velocity, &out->angular_velocity);
  convert::ToC(in.covariance, out->covariance);
}

msg::WheelOdometry TopicTraits<msg::WheelOdometry>::FromC(const CType& in) {
  msg::WheelOdometry out;
  out.header = convert::FromC(in.header);
  out.vehicle_id = Copy(in.vehicle_id);
  out.start_stamp_ns = in.start_stamp_ns;
  out.previous_from_current = convert::FromC(in.previous_from_current);
  out.linear_velocity = convert::FromC(in.linear_velocity);
  out.angular_velocity = convert::FromC(in.angular_velocity);
  out.covariance = convert::FromC(in.covariance);
  msg::Validate(out);
  return out;
}

}  // namespace perennial::dds
