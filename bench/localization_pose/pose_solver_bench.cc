// The pose solver at the size of one localization iteration: the simulator's rig of four
// 640 x 400 fish-eyes, 500 keypoints per camera of which about 800 match a selected landmark,
// 30 % of the matches wrong, 0.5 px keypoint noise. Also 400 and 1800 matches, and 50 % wrong.
// Each solve gets its own synthetic scene (a random pose, landmarks 3-40 m around the vehicle).
//
// Prints, per configuration, the RANSAC, refinement and total time per solve (mean, median,
// 95th percentile; wall and thread CPU time, since the machine may be shared), the share of the
// 10 ms budget of a 100 Hz localization iteration, the success rate and the pose error. Writes
// the figures as JSON (default: bench_localization_pose.json next to this binary).
#include <time.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "perennial/localization/pose_solver.h"
#include "perennial/sim/simulator.h"

namespace fs = std::filesystem;
using perennial::geometry::Camera;
using perennial::geometry::CameraRig;
using perennial::geometry::Rigid3d;
using perennial::localization::PoseCorrespondence;
using perennial::localization::PoseSolver;
using perennial::localization::PoseSolverOptions;
using perennial::localization::PoseSolverSummary;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kBudgetMs = 10.0;  // one localization iteration at 100 Hz

double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// The simulator's rig (libs/sim, default camera options).
CameraRig SimulatorRig() { return perennial::sim::MakeRig(perennial::sim::CameraOptions{}); }

struct Scene {
  Rigid3d map_from_body;
  std::vector<PoseCorrespondence> correspondences;
};

Scene MakeScene(const CameraRig& rig, int count, double noise_px, double outlier_fraction,
                uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, noise_px);
  Scene scene;
  scene.map_from_body =
      Rigid3d(Eigen::Quaterniond(
                  Eigen::AngleAxisd(std::numbers::pi * uniform(rng), Eigen::Vector3d::UnitZ()) *
                  Eigen::AngleAxisd(3.0 * kDeg * uniform(rng), Eigen::Vector3d::UnitY())),
              Eigen::Vector3d(300.0 * uniform(rng), 300.0 * uniform(rng), 2.0 * uniform(rng)));
  auto random_point_in_body = [&]() {
    const double range = 3.0 + 37.0 * 0.5 * (1.0 + uniform(rng));
    const double azimuth = std::numbers::pi * uniform(rng);
    return Eigen::Vector3d(range * std::cos(azimuth), range * std::sin(azimuth),
                           4.0 + 5.0 * uniform(rng));
  };
  const int num_outliers = static_cast<int>(std::lround(outlier_fraction * count));
  std::vector<bool> outlier(count, false);
  std::fill(outlier.begin(), outlier.begin() + num_outliers, true);
  std::shuffle(outlier.begin(), outlier.end(), rng);
  while (static_cast<int>(scene.correspondences.size()) < count) {
    const Eigen::Vector3d point_in_body = random_point_in_body();
    for (uint32_t c = 0; c < rig.size(); ++c) {
      const auto projection =
          rig.at(c).camera.Project(rig.at(c).body_from_camera.Inverse() * point_in_body);
      if (!projection.valid()) continue;
      PoseCorrespondence correspondence;
      correspondence.camera_index = c;
      correspondence.pixel = projection.pixel + Eigen::Vector2d(noise(rng), noise(rng));
      correspondence.point_in_map =
          scene.map_from_body *
          (outlier[scene.correspondences.size()] ? random_point_in_body() : point_in_body);
      scene.correspondences.push_back(correspondence);
      break;
    }
  }
  return scene;
}

struct Stats {
  double mean = 0.0, median = 0.0, p95 = 0.0;
};

Stats Describe(std::vector<double> v) {
  Stats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  for (double x : v) s.mean += x;
  s.mean /= static_cast<double>(v.size());
  s.median = v[v.size() / 2];
  s.p95 = v[std::min(v.size() - 1, static_cast<size_t>(std::ceil(0.95 * v.size())) - 1)];
  return s;
}

nlohmann::json ToJson(const Stats& s) {
  return {{"mean", s.mean}, {"median", s.median}, {"p95", s.p95}};
}

struct Config {
  int correspondences;
  double outlier_fraction;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Pose solver benchmark: OpenGV GP3P RANSAC + Levenberg-Marquardt refinement on a 4-fisheye rig"};
  int solves = 200;
  double noise_px = 0.5;
  std::string json_path =
      (fs::read_symlink("/proc/self/exe").parent_path() / "bench_localization_pose.json").string();
  app.add_option("--solves", solves, "solves per configuration (one scene each)")
      ->capture_default_str();
  app.add_option("--noise-px", noise_px, "keypoint noise (px, 1 sigma)")->capture_default_str();
  app.add_option("--json", json_path, "results file")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  const CameraRig rig = SimulatorRig();
  PoseSolverOptions options;
  options.keypoint_sigma_px = noise_px;
  const PoseSolver solver(rig, options);
  const std::vector<Config> configs = {{800, 0.3}, {400, 0.3}, {1800, 0.3}, {800, 0.5}};

  std::printf("%-6s %-5s | %-20s | %-20s | %-20s | %-8s | %-7s %-6s %-6s | %-9s %-9s\n", "corr",
              "outl", "RANSAC ms mean/p95", "refine ms mean/p95", "total ms mean/p95", "cpu ms",
              "budget", "succ", "iters", "pos mm", "rot mdeg");
  nlohmann::json results = nlohmann::json::array();
  for (const Config& config : configs) {
    std::vector<Scene> scenes;
    for (int i = 0; i < solves; ++i) {
      scenes.push_back(MakeScene(rig, config.correspondences, noise_px, config.outlier_fraction,
                                 static_cast<uint32_t>(1000 + i)));
    }
    std::vector<double> ransac_ms, refine_ms, total_ms, cpu_ms, position_mm, rotation_mdeg;
    int successes = 0;
    double ransac_iterations = 0.0, refinement_iterations = 0.0, refinement_rounds = 0.0;
    for (const Scene& scene : scenes) {
      const double cpu_start = ThreadCpuSeconds();
      const auto start = std::chrono::steady_clock::now();
      const PoseSolverSummary summary = solver.Solve(scene.correspondences);
      total_ms.push_back(
          1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
      cpu_ms.push_back(1e3 * (ThreadCpuSeconds() - cpu_start));
      ransac_ms.push_back(1e3 * summary.ransac_seconds);
      refine_ms.push_back(1e3 * summary.refinement_seconds);
      ransac_iterations += summary.ransac_iterations;
      refinement_iterations += summary.refinement_iterations;
      refinement_rounds += summary.refinement_rounds;
      if (!summary.success()) continue;
      ++successes;
      position_mm.push_back(
          1e3 * (summary.map_from_body.translation - scene.map_from_body.translation).norm());
      rotation_mdeg.push_back(1e3 / kDeg *
                              perennial::geometry::RotationAngleBetween(
                                  summary.map_from_body.rotation, scene.map_from_body.rotation));
    }
    const Stats ransac = Describe(ransac_ms), refine = Describe(refine_ms),
                total = Describe(total_ms), cpu = Describe(cpu_ms),
                position = Describe(position_mm), rotation = Describe(rotation_mdeg);
    const double n = static_cast<double>(solves);
    std::printf(
        "%-6d %-5.2f | %8.3f / %-9.3f | %8.3f / %-9.3f | %8.3f / %-9.3f | %-8.3f | %5.1f %% "
        "%5.1f%% %-6.1f | %-9.3f %-9.3f\n",
        config.correspondences, config.outlier_fraction, ransac.mean, ransac.p95, refine.mean,
        refine.p95, total.mean, total.p95, cpu.mean, 100.0 * cpu.mean / kBudgetMs,
        100.0 * successes / n, ransac_iterations / n, position.mean, rotation.mean);
    results.push_back({{"correspondences", config.correspondences},
                       {"outlier_fraction", config.outlier_fraction},
                       {"noise_px", noise_px},
                       {"solves", solves},
                       {"ransac_ms", ToJson(ransac)},
                       {"refinement_ms", ToJson(refine)},
                       {"total_ms", ToJson(total)},
                       {"total_cpu_ms", ToJson(cpu)},
                       {"budget_fraction_cpu_mean", cpu.mean / kBudgetMs},
                       {"success_rate", successes / n},
                       {"ransac_iterations_mean", ransac_iterations / n},
                       {"refinement_iterations_mean", refinement_iterations / n},
                       {"refinement_rounds_mean", refinement_rounds / n},
                       {"position_error_mm", ToJson(position)},
                       {"rotation_error_mdeg", ToJson(rotation)}});
  }
  std::ofstream(json_path) << results.dump(2) << "\n";
  std::printf("budget: CPU time of one solve as a share of the %.0f ms of a 100 Hz iteration\n",
              kBudgetMs);
  std::printf("wrote %s\n", json_path.c_str());
  return 0;
}
