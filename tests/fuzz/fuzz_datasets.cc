// fuzz_datasets: the dataset importers' file parsers (datasets::ImportEuroc and ImportKitti:
// sensor.yaml, data.csv, the IMU and ground-truth files; calib.txt, times.txt, poses.txt). The
// importers read folders, so each input is unpacked into a scratch folder first:
//
//   byte 0: bit 0 picks KITTI (1) or EuRoC (0); bit 1: EuRoC ground truth in the ASL layout
//           (else TUM), KITTI with an image_1/ folder
//   then files separated by NUL bytes; a file that the input does not reach is absent:
//     EuRoC: mav0/cam0/sensor.yaml, mav0/cam0/data.csv, mav0/imu0/data.csv, the ground truth,
//            names of empty files to create in mav0/cam0/data/ (one a line: listed images that
//            exist reach the stamp parser, and then fail to decode), mav0/cam1/sensor.yaml (with
//            cam0's data.csv)
//     KITTI: calib.txt, times.txt, poses.txt
// No input holds an image that decodes, so an import ends in InputError after the parsers ran.
#include <cstdint>
#include <string>
#include <string_view>
#include <system_error>

#include "fuzz_util.h"
#include "perennial/common/error.h"
#include "perennial/datasets/dataset.h"

namespace {

namespace fs = std::filesystem;
using perennial::fuzz::WriteFile;

// Names the input may create files under: one path component, no way out of the folder.
bool PlainName(std::string_view name) {
  if (name.empty() || name == "." || name == ".." || name.size() > 64) return false;
  for (const char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
                    c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

void Euroc(const fs::path& dir, const std::vector<std::string_view>& parts, bool asl_ground_truth) {
  const fs::path mav0 = dir / "mav0";
  fs::create_directories(mav0 / "cam0");
  if (parts.size() > 0) WriteFile(mav0 / "cam0" / "sensor.yaml", parts[0]);
  if (parts.size() > 1) WriteFile(mav0 / "cam0" / "data.csv", parts[1]);
  if (parts.size() > 2) WriteFile(mav0 / "imu0" / "data.csv", parts[2]);
  if (parts.size() > 3) {
    WriteFile(asl_ground_truth ? mav0 / "state_groundtruth_estimate0" / "data.csv" : dir / "groundtruth_tum.txt",
              parts[3]);
  }
  if (parts.size() > 4) {
    fs::create_directories(mav0 / "cam0" / "data");
    std::string_view names = parts[4];
    while (!names.empty()) {
      const size_t end = names.find('\n');
      const std::string_view name = names.substr(0, end);
      if (PlainName(name)) WriteFile(mav0 / "cam0" / "data" / name, "");
      if (end == std::string_view::npos) break;
      names.remove_prefix(end + 1);
    }
  }
  if (parts.size() > 5) {
    WriteFile(mav0 / "cam1" / "sensor.yaml", parts[5]);
    WriteFile(mav0 / "cam1" / "data.csv", parts[1]);
  }
  perennial::datasets::DatasetImportOptions options;
  options.show_progress = false;
  (void)perennial::datasets::ImportEuroc(dir, dir.parent_path() / "out.mcap", options);
}

void Kitti(const fs::path& dir, const std::vector<std::string_view>& parts, bool stereo) {
  fs::create_directories(dir / "image_0");
  if (stereo) fs::create_directories(dir / "image_1");
  if (parts.size() > 0) WriteFile(dir / "calib.txt", parts[0]);
  if (parts.size() > 1) WriteFile(dir / "times.txt", parts[1]);
  if (parts.size() > 2) WriteFile(dir / "poses.txt", parts[2]);
  perennial::datasets::DatasetImportOptions options;
  options.show_progress = false;
  (void)perennial::datasets::ImportKitti(dir, dir.parent_path() / "out.mcap", options);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const fs::path dir = perennial::fuzz::ScratchDir("fuzz_datasets") / "dataset";
  std::error_code ignored;
  fs::remove_all(dir, ignored);
  const auto parts = perennial::fuzz::SplitParts(perennial::fuzz::AsText(data + 1, size - 1));
  try {
    if ((data[0] & 1) != 0) {
      Kitti(dir, parts, (data[0] & 2) != 0);
    } else {
      Euroc(dir, parts, (data[0] & 2) != 0);
    }
  } catch (const perennial::InputError&) {
  }
  return 0;
}
