// perennial-map-store: the map store as a process (services/common/runner.h).
#include "map_store_service.h"
#include "perennial/service/runner.h"

int main(int argc, char** argv) {
  return perennial::service::ServiceMain(
      argc, argv, "map-store", [](const perennial::dds::Participant& participant, const std::string& name) {
        return std::make_unique<perennial::services::MapStoreService>(participant, name);
      });
}
