#pragma once
// Subcommand families of the `perennial` tool. Each Register* adds its subcommands to `app`;
// a subcommand's callback throws perennial::Error on bad input (main prints it and exits 1).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

namespace perennial::cli {

void RegisterMapCommands(CLI::App& app);      // perennial map ...
// perennial map build (after RegisterMapCommands: attaches to the `map` subcommand).
void RegisterMapBuildCommands(CLI::App& app);
void RegisterMcapCommands(CLI::App& app);     // perennial mcap ...
void RegisterDatasetCommands(CLI::App& app);  // perennial dataset ...
void RegisterTrajCommands(CLI::App& app);
void RegisterLocalizeCommands(CLI::App& app);  // perennial localize     // perennial traj ...
void RegisterSimulateCommands(CLI::App& app);  // perennial simulate ...
void RegisterIngestCommands(CLI::App& app);    // perennial ingest
void RegisterSummarizeCommands(CLI::App& app);

// Prints a result document on stdout (pretty, with a final newline).
void PrintJson(const nlohmann::json& doc);

}  // namespace perennial::cli
