// perennial: the command-line tool. Argument parsing lives here and in the cmd_*.cc files only.
#include <cmath>
#include <cstdio>
#include <iostream>

#include "commands.h"
#include "perennial/common/error.h"

namespace perennial::cli {

void PrintJson(const nlohmann::json& doc) { std::cout << doc.dump(2) << std::endl; }
nlohmann::json FiniteOrNull(double value) { return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(); }

}  // namespace perennial::cli

int main(int argc, char** argv) {
  CLI::App app{"perennial: lifelong visual localization with a multi-session map that keeps\n"
               "learning every season and never outgrows its landmark budget."};
  app.require_subcommand(1);
  perennial::cli::RegisterMapCommands(app);
  perennial::cli::RegisterMapBuildCommands(app);
  perennial::cli::RegisterMcapCommands(app);
  perennial::cli::RegisterDatasetCommands(app);
  perennial::cli::RegisterTrajCommands(app);
  perennial::cli::RegisterLocalizeCommands(app);
  perennial::cli::RegisterSimulateCommands(app);
  perennial::cli::RegisterIngestCommands(app);
  perennial::cli::RegisterSummarizeCommands(app);
  perennial::cli::RegisterLaunchCommands(app);
  perennial::cli::RegisterPlayCommands(app);
  perennial::cli::RegisterStatusCommands(app);
  perennial::cli::RegisterUploadCommands(app);
  perennial::cli::RegisterRecordCommands(app);
  perennial::cli::RegisterReplayCommands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const perennial::Error& e) {
    std::fprintf(stderr, "perennial: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "perennial: unexpected error: %s\n", e.what());
    return 2;
  }
  return 0;
}
