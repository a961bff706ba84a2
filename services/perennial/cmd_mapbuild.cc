// perennial map build ...: a new map with one rich session built from a sortie with known poses.
#include <filesystem>
#include <memory>
#include <string>

#include "commands.h"
#include "perennial/common/error.h"
#include "perennial/features/sortie_features.h"
#include "perennial/io/sortie.h"
#include "perennial/map/map_store.h"
#include "perennial/mapping/session_builder.h"
#include "perennial/msg/rig_conversion.h"

namespace perennial::cli {
namespace {

struct MapBuildArgs {
  std::string sortie;
  std::string poses = "ground-truth";
  std::string out;
  std::string frames;
  int keypoints = features::ExtractorOptions{}.keypoints_per_rig;
  bool quiet = false;
};

nlohmann::json MapBuild(const MapBuildArgs& args) {
  if (args.poses != "ground-truth") {
    throw InputError("--poses " + args.poses + ": only 'ground-truth' is supported");
  }
  const io::FrameSlice slice = io::ParseFrameSlice(args.frames);
  if (std::filesystem::exists(args.out)) {
    throw InputError("--out " + args.out + " exists; map build writes a new map");
  }
  io::Sortie sortie = io::ReadSortie(args.sortie, slice);
  features::ExtractorOptions extractor;
  extractor.keypoints_per_rig = args.keypoints;
  features::ExtractSortieFeatures(&sortie, extractor, !args.quiet);
  const std::vector<mapping::Keyframe> keyframes = mapping::GroundTruthKeyframes(sortie);
  mapping::SessionBuild build =
      mapping::BuildSession(sortie.rig, keyframes, std::filesystem::path(args.sortie).stem().string());
  if (build.input.landmarks.empty()) {
    throw InputError(args.sortie + ": no landmark could be triangulated from " + std::to_string(keyframes.size()) +
                     " keyframes");
  }
  build.input.session.conditions[std::string(msg::kRigCondition)] = msg::RigLayout(sortie.rig_message);
  map::MapStore store = map::MapStore::Open(args.out, map::OpenMode::kCreate);
  const map::RichSessionIds ids = store.AddRichSession(build.input);
  return {{"session_id", ids.session.value()},
          {"vertices", build.input.vertices.size()},
          {"landmarks", build.input.landmarks.size()},
          {"observations", build.input.observations.size()},
          {"tracks", build.stats.tracks},
          {"rejected",
           {{"parallax", build.stats.rejected_parallax},
            {"depth", build.stats.rejected_depth},
            {"reprojection", build.stats.rejected_reprojection}}}};
}

}  // namespace

void RegisterMapBuildCommands(CLI::App& app) {
  CLI::App* map_cmd = app.get_subcommand("map");
  CLI::App* build = map_cmd->add_subcommand(
      "build",
      "Build a new map with one rich session from a sortie with known poses: feature tracks, "
      "triangulation, Ceres refinement. Prints the session's counts as JSON.");
  auto args = std::make_shared<MapBuildArgs>();
  build->add_option("--sortie", args->sortie, "recording (MCAP) with /rig and /features or camera images")
      ->required();
  build->add_option("--poses", args->poses, "source of map_from_body: ground-truth")
      ->capture_default_str();
  build->add_option("--out", args->out, "new map store file (must not exist)")->required();
  build->add_option("--frames", args->frames,
                    "slice START:END[:STEP] of the frame indices (Python semantics)");
  build->add_option("--keypoints", args->keypoints, "keypoints per rig when features are extracted from images, split evenly over its cameras")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  build->add_flag("--quiet", args->quiet, "no progress on stderr");
  build->callback([args] { PrintJson(MapBuild(*args)); });
}

}  // namespace perennial::cli
