// perennial-summarizer: the summarizer as a process (services/common/runner.h).
#include "perennial/service/runner.h"
#include "summarizer_service.h"

int main(int argc, char** argv) {
  return perennial::service::ServiceMain(
      argc, argv, "summarizer", [](const perennial::dds::Participant& participant, const std::string& name) {
        return std::make_unique<perennial::services::SummarizerService>(participant, name);
      });
}
