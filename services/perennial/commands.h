#pragma once
// Subcommand families of the `perennial` tool. Each Register* adds its subcommands to `app`;
// a subcommand's callback throws perennial::Error on bad input (main prints it and exits 1).
#include <CLI/CLI.hpp>
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "perennial/dds/domain.h"

namespace perennial::localization {
struct SortieLocalization;
}  // namespace perennial::localization

namespace perennial::cli {

void RegisterMapCommands(CLI::App& app);      // perennial map ...
// perennial map build (after RegisterMapCommands: attaches to the `map` subcommand).
void RegisterMapBuildCommands(CLI::App& app);
void RegisterMcapCommands(CLI::App& app);     // perennial mcap ...
void RegisterDatasetCommands(CLI::App& app);  // perennial dataset ...
void RegisterTrajCommands(CLI::App& app);      // perennial traj ...
void RegisterLocalizeCommands(CLI::App& app);  // perennial localize
void RegisterSimulateCommands(CLI::App& app);  // perennial simulate ...
void RegisterIngestCommands(CLI::App& app);    // perennial ingest
void RegisterSummarizeCommands(CLI::App& app);  // perennial summarize
void RegisterLaunchCommands(CLI::App& app);     // perennial launch
void RegisterPlayCommands(CLI::App& app);       // perennial play
void RegisterStatusCommands(CLI::App& app);     // perennial status
void RegisterUploadCommands(CLI::App& app);     // perennial upload
void RegisterRecordCommands(CLI::App& app);     // perennial record
void RegisterReplayCommands(CLI::App& app);     // perennial replay

// The DDS connection of the commands that talk to the mesh (mesh_options.cc): --dds PROFILE (a
// built-in Cyclone DDS profile), --domain-id N, --tag TAG (default $PERENNIAL_DDS_TAG).
struct MeshArgs {
  std::string dds_profile = "loopback";
  uint32_t domain_id = 0;
  std::string tag;
};
void AddMeshOptions(CLI::App* cmd, MeshArgs* args);
dds::DomainOptions MeshDomainOptions(const MeshArgs& args);

// Prints a result document on stdout (pretty, with a final newline).
void PrintJson(const nlohmann::json& doc);
// A finite number as itself, NaN or infinity as null (JSON has no NaN).
nlohmann::json FiniteOrNull(double value);

// The metrics of a localized sortie as `perennial localize` and `perennial play` print them
// (iterations, localized, relocalizations, rms_prior_m, rms_gt_m, r_obs, r_sel, ms_per_iteration),
// and its per-iteration records (cmd_localize.cc).
nlohmann::json LocalizationJson(const localization::SortieLocalization& run);
nlohmann::json LocalizationRecords(const localization::SortieLocalization& run);

}  // namespace perennial::cli
