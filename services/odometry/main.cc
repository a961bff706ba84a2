// perennial-odometry: the vehicle's odometry as a process (services/common/runner.h).
#include "odometry_service.h"
#include "perennial/service/runner.h"

int main(int argc, char** argv) {
  return perennial::service::ServiceMain(
      argc, argv, "odometry", [](const perennial::dds::Participant& participant, const std::string& name) {
        return std::make_unique<perennial::services::OdometryService>(participant, name);
      });
}
