#pragma once
// Odometry (vehicle side): the wheel encoders' increments, checked and republished as the
// vehicle's odometry stream.
//
//   in   wheel odometry (vehicle/<id>: perennial/vehicle/wheel_odometry), as the sensors or
//        `perennial play` publish it
//   out  odometry increments (vehicle/<id>: perennial/vehicle/odometry) for the pose solver
//
// An increment that does not validate (NaN, a non-unit rotation, start after end), that overlaps
// the previous one or belongs to another vehicle is rejected and counted; one that starts before
// the previous one began starts a new stream (a replayed sortie); consecutive increments
// are merged (composed) up to `merge_ns`, so that a 50 Hz encoder stream can be sent at a lower
// rate when the link is the bottleneck (0: forward each one).
#include <optional>
#include <string>

#include "perennial/dds/topics.h"
#include "perennial/service/node.h"

namespace perennial::services {

class OdometryService : public service::Node {
 public:
  OdometryService(const dds::Participant& participant, const std::string& name);
  ~OdometryService() override;

  std::string EffectiveOptions() const override;
  nlohmann::json Detail() const override;

 protected:
  void OnConfigure(YamlFields& fields) override;
  void OnShutdown() override;
  size_t OnSpin() override;

 private:
  struct Io;
  void OnIncrement(const msg::WheelOdometry& m);
  void Flush();

  std::string vehicle_;
  int64_t merge_ns_ = 0;
  std::unique_ptr<Io> io_;
  std::optional<int64_t> last_end_ns_;
  std::optional<int64_t> last_start_ns_;
  uint64_t restarts_ = 0;
  uint64_t gaps_ = 0;  // increments that began after the previous one ended
  std::optional<msg::WheelOdometry> merged_;
  uint64_t forwarded_ = 0;
};

}  // namespace perennial::services
