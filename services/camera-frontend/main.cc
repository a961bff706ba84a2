// perennial-camera-frontend: the vehicle's camera front-end as a process (services/common/runner.h).
#include "camera_frontend_service.h"
#include "perennial/service/runner.h"

int main(int argc, char** argv) {
  return perennial::service::ServiceMain(
      argc, argv, "camera-frontend", [](const perennial::dds::Participant& participant, const std::string& name) {
        return std::make_unique<perennial::services::CameraFrontendService>(participant, name);
      });
}
