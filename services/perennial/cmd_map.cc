// perennial map ...: inspect map stores.
#include <string>

#include "commands.h"
#include "perennial/map/map_store.h"

namespace perennial::cli {
namespace {

nlohmann::json MapInfo(const std::string& path) {
  const map::MapStore store = map::MapStore::Open(path, map::OpenMode::kReadOnly);
  const map::Map m = store.Load();
  std::vector<size_t> created(m.sessions().size(), 0);
  for (const map::Landmark& l : m.landmarks()) {
    const uint32_t i = m.SessionIndex(l.created_by);
    if (i != map::Map::kNoIndex) ++created[i];
  }
  nlohmann::json sessions = nlohmann::json::array();
  for (size_t i = 0; i < m.sessions().size(); ++i) {
    const map::Session& s = m.sessions()[i];
    sessions.push_back({{"id", s.id.value()},
                        {"name", s.name},
                        {"kind", std::string(map::SessionKindName(s.kind))},
                        {"landmarks", m.LandmarksObservedIn(s.id)},
                        {"created", created[i]}});
  }
  return {{"version", m.version()},
          {"landmarks", m.landmarks().size()},
          {"vertices", m.vertices().size()},
          {"observations", m.observations().size()},
          {"sessions", sessions}};
}

}  // namespace

void RegisterMapCommands(CLI::App& app) {
  CLI::App* map_cmd = app.add_subcommand("map", "Inspect multi-session map stores");
  map_cmd->require_subcommand(1);

  CLI::App* info = map_cmd->add_subcommand(
      "info",
      "Print a map's version, sizes and sessions as JSON (a session's `landmarks` is the "
      "number of landmarks whose Z_l holds it, its `created` the number it triangulated)");
  auto path = std::make_shared<std::string>();
  info->add_option("MAP", *path, "map store file (SQLite)")->required();
  info->callback([path] { PrintJson(MapInfo(*path)); });
}

}  // namespace perennial::cli
