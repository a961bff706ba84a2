// perennial dataset import euroc|kitti DIR --out FILE.mcap
#include <cstdio>
#include <filesystem>

#include "commands.h"
#include "perennial/common/error.h"
#include "perennial/datasets/dataset.h"

namespace perennial::cli {
namespace {

struct ImportArgs {
  std::string dir;
  std::string out;
  std::string compression = "zstd";
  std::string vehicle = "dataset";
  bool quiet = false;
};

void AddImport(CLI::App& import, const std::string& name, const std::string& help,
               datasets::DatasetImportSummary (*importer)(const std::filesystem::path&,
                                                    const std::filesystem::path&,
                                                    const datasets::DatasetImportOptions&)) {
  auto args = std::make_shared<ImportArgs>();
  CLI::App* cmd = import.add_subcommand(name, help);
  cmd->add_option("DIR", args->dir, "Dataset folder")->required();
  cmd->add_option("--out", args->out, "Output recording (.mcap)")->required();
  cmd->add_option("--compression", args->compression, "Chunk compression: zstd, lz4 or none")
      ->capture_default_str();
  cmd->add_option("--vehicle", args->vehicle, "Vehicle id written into the messages")
      ->capture_default_str();
  cmd->add_flag("--quiet", args->quiet, "No progress on stderr");
  cmd->callback([args, importer, name] {
    datasets::DatasetImportOptions options;
    const auto compression = io::ParseMcapCompression(args->compression);
    if (!compression) {
      throw InputError("--compression '" + args->compression + "' is not zstd, lz4 or none");
    }
    options.compression = *compression;
    options.vehicle_id = args->vehicle;
    options.show_progress = !args->quiet;
    const datasets::DatasetImportSummary summary = importer(args->dir, args->out, options);
    PrintJson({{"dataset", summary.dataset},
               {"out", args->out},
               {"cameras", summary.cameras},
               {"images", summary.images},
               {"missing_images", summary.missing_images},
               {"imu", summary.imu},
               {"ground_truth", summary.ground_truth},
               {"start_ns", summary.start_ns},
               {"end_ns", summary.end_ns},
               {"warnings", summary.warnings}});
    for (const std::string& warning : summary.warnings) {
      std::fprintf(stderr, "perennial: warning: %s\n", warning.c_str());
    }
  });
}

}  // namespace

void RegisterDatasetCommands(CLI::App& app) {
  CLI::App* dataset = app.add_subcommand("dataset", "Public datasets");
  dataset->require_subcommand(1);
  CLI::App* import = dataset->add_subcommand("import", "Import a dataset into a recording (MCAP)");
  import->require_subcommand(1);
  AddImport(*import, "euroc",
            "EuRoC / ASL layout: every camera with its calibration, IMU, ground truth when present",
            &datasets::ImportEuroc);
  AddImport(*import, "kitti",
            "KITTI odometry layout: image_0 (and image_1), calib.txt, times.txt, poses.txt when present",
            &datasets::ImportKitti);
}

}  // namespace perennial::cli
