// perennial-pose-solver: the vehicle's pose solver as a process (services/common/runner.h).
#include "perennial/service/runner.h"
#include "pose_solver_service.h"

int main(int argc, char** argv) {
  return perennial::service::ServiceMain(
      argc, argv, "pose-solver", [](const perennial::dds::Participant& participant, const std::string& name) {
        return std::make_unique<perennial::services::PoseSolverService>(participant, name);
      });
}
