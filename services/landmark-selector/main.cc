// perennial-landmark-selector: the landmark selector as a process (services/common/runner.h).
#include "landmark_selector_service.h"
#include "perennial/service/runner.h"

int main(int argc, char** argv) {
  return perennial::service::ServiceMain(
      argc, argv, "landmark-selector", [](const perennial::dds::Participant& participant, const std::string& name) {
        return std::make_unique<perennial::services::LandmarkSelectorService>(participant, name);
      });
}
