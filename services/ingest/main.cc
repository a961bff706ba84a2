// perennial-ingest: the ingest as a process (services/common/runner.h).
#include "ingest_service.h"
#include "perennial/service/runner.h"

int main(int argc, char** argv) {
  return perennial::service::ServiceMain(
      argc, argv, "ingest", [](const perennial::dds::Participant& participant, const std::string& name) {
        return std::make_unique<perennial::services::IngestService>(participant, name);
      });
}
