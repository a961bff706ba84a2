// One whole localization iteration (LandmarkSelector::Select, then PoseTracker's matching and solve), at the size of the paper's loop: the
// simulator's rig of four 640 x 400 fish-eyes with 500 keypoints each, ~20k candidate landmarks
// within the candidate radius, S_k capped at 1800 landmarks (IROS 2016's m), f_rank with
// sr = 0.2. Bar (issue 4): 100 Hz or more on one core; the paper ran at more than 5 Hz.
//
// The scene. A road along x with a gentle weave; three rich sessions drove it (a vertex a
// metre, in three lanes) and two observation sessions marked landmarks. Landmarks stand 4-30 m
// beside the road, a quarter of them in facade rows of six that share a prototype descriptor
// (windows: repeated texture is what makes guided matching pick wrong landmarks), each tracked by
// its creating session over 8 vertices and re-observed by the others now and then. The current
// light favours the dusk session (session 2) and what observation session 4 marked, so f_rank has
// something to learn. The vehicle drives the road in a lane of its own; each frame holds, per
// camera, the strongest of the landmarks visible now (projections with 0.6 px noise, descriptors
// with 3 % of the bits flipped, as the simulator's defaults) and at least 18 % clutter keypoints
// with random descriptors, 500 keypoints in all. The prior is the previous estimate composed with
// the true motion and an odometry error (sigma 3 cm per axis in the plane, 0.5 degrees in yaw).
//
// Two passes over the same path:
//   step   the selector and the tracker as the loop and the services call them; the figures of the bar.
//          The selector's answers are also timed apart: the rest is the vehicle's share (in the mesh
//          the selector runs in the cloud; the pose solver's cache update, which this pass skips,
//          is measured by bench_fleet as vehicle_receive_ms).
//   split  the same iteration from the public pieces in pose_tracker.cc's order (candidates,
//          Ranker::Select, prediction, GuidedMatcher, PoseSolver::Solve, then the same again
//          around the refined pose with rematch_radius_px, Ranker::Feedback), each timed; it must
//          reproduce the poses of the step pass (checked and printed), or it no longer mirrors
//          pose_tracker.cc.
// Both time thread CPU (the bar is "one core"; wall time on a shared machine also counts
// preemption), process CPU (equal unless a library started threads) and wall time.
//
// Also checks that the iterations work: localized fraction and pose error against the truth.
// A table goes to stderr, the JSON summary to stdout (and to --json when given). Exit status 2
// when the iterations do not work (then the timing means nothing), 3 when the split pass no
// longer reproduces Step (then its split is not Step's).
#include <time.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/features/guided_matching.h"
#include "perennial/localization/sortie_localizer.h"
#include "perennial/localization/pose_solver.h"
#include "perennial/localization/ranking.h"
#include "perennial/localization/selection.h"
#include "perennial/map/map.h"
#include "perennial/sim/simulator.h"

namespace loc = perennial::localization;
namespace pm = perennial::map;
namespace msg = perennial::msg;
using perennial::geometry::CameraRig;
using perennial::geometry::Rigid3d;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kBarHz = 100.0;
constexpr double kPaperHz = 5.0;
constexpr uint32_t kDescriptorBytes = 64;
constexpr double kRangeM = 40.0;  // sim::CameraOptions::max_range_m

// ---- clocks ------------------------------------------------------------------------------------

double ClockSeconds(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct Clocks {
  double wall = 0.0, thread = 0.0, process = 0.0;

  static Clocks Now() {
    return {std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(),
            ClockSeconds(CLOCK_THREAD_CPUTIME_ID), ClockSeconds(CLOCK_PROCESS_CPUTIME_ID)};
  }
  Clocks operator-(const Clocks& o) const { return {wall - o.wall, thread - o.thread, process - o.process}; }
  Clocks operator+(const Clocks& o) const { return {wall + o.wall, thread + o.thread, process + o.process}; }
  Clocks& operator+=(const Clocks& o) {
    wall += o.wall;
    thread += o.thread;
    process += o.process;
    return *this;
  }
};

struct Stats {
  double mean = 0.0, median = 0.0, p95 = 0.0, max = 0.0;
};

Stats Describe(std::vector<double> v) {
  Stats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  for (const double x : v) s.mean += x;
  s.mean /= static_cast<double>(v.size());
  s.median = v[v.size() / 2];
  s.p95 = v[std::min(v.size() - 1, static_cast<size_t>(std::ceil(0.95 * static_cast<double>(v.size()))) - 1)];
  s.max = v.back();
  return s;
}

nlohmann::json ToJson(const Stats& s) {
  return {{"mean", s.mean}, {"median", s.median}, {"p95", s.p95}, {"max", s.max}};
}

// Per-iteration samples of one timed part, in milliseconds.
struct Samples {
  std::vector<double> wall, thread, process;
  void Add(const Clocks& c) {
    wall.push_back(1e3 * c.wall);
    thread.push_back(1e3 * c.thread);
    process.push_back(1e3 * c.process);
  }
  nlohmann::json ToJsonMs() const {
    return {{"thread_cpu", ToJson(Describe(thread))},
            {"process_cpu", ToJson(Describe(process))},
            {"wall", ToJson(Describe(wall))}};
  }
};

// ---- the scene ---------------------------------------------------------------------------------

struct SceneOptions {
  int iterations = 500;
  uint32_t keypoints_per_camera = 500;
  uint32_t target_candidates = 20000;
  double candidate_radius_m = 30.0;
  double step_m = 0.4;  // per iteration: 5 m/s at the simulator's 12.5 Hz
  // Share of the landmarks in facade rows (repeated texture: the source of wrong guided matches).
  double facade_fraction = 0.25;
  uint64_t seed = 7;
};

// The road's centre line y(x) and the pose of a vehicle in a lane `lateral` metres to its left.
struct Road {
  static constexpr double kAmplitudeM = 1.0;
  static constexpr double kWavelengthM = 80.0;

  static double CentreY(double x) { return kAmplitudeM * std::sin(2.0 * std::numbers::pi * x / kWavelengthM); }
  static double Yaw(double x) {
    return std::atan(kAmplitudeM * 2.0 * std::numbers::pi / kWavelengthM *
                     std::cos(2.0 * std::numbers::pi * x / kWavelengthM));
  }
  static Rigid3d MapFromBody(double x, double lateral) {
    const double yaw = Yaw(x);
    return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())),
                   Eigen::Vector3d(x - lateral * std::sin(yaw), CentreY(x) + lateral * std::cos(yaw), 0.0));
  }
};

constexpr double kRichLanes[3] = {-0.7, 0.0, 0.7};
constexpr double kQueryLane = 0.35;
constexpr int kTrackVertices = 8;
constexpr double kTrackHalfM = 4.5;  // the track lies within this of the landmark's x

uint32_t Bits(std::mt19937_64& rng) { return static_cast<uint32_t>(rng()); }

void RandomDescriptor(std::mt19937_64& rng, uint8_t* out) {
  for (uint32_t i = 0; i < kDescriptorBytes; ++i) out[i] = static_cast<uint8_t>(Bits(rng));
}

void FlipBits(std::mt19937_64& rng, double probability, uint8_t* descriptor) {
  std::binomial_distribution<int> count(8 * kDescriptorBytes, probability);
  std::uniform_int_distribution<uint32_t> bit(0, 8 * kDescriptorBytes - 1);
  for (int n = count(rng); n > 0; --n) {
    const uint32_t b = bit(rng);
    descriptor[b / 8] ^= static_cast<uint8_t>(1u << (b % 8));
  }
}

// The camera of the rig that sees `point_in_map` closest to its optical axis, or -1.
int BestCamera(const CameraRig& rig, const Rigid3d& body_from_map, const Eigen::Vector3d& point_in_map,
               Eigen::Vector2d* pixel) {
  int best = -1;
  double best_cos = -2.0;
  const Eigen::Vector3d point_in_body = body_from_map * point_in_map;
  for (uint32_t c = 0; c < rig.size(); ++c) {
    const Eigen::Vector3d p = rig.at(c).body_from_camera.Inverse() * point_in_body;
    if (p.norm() > kRangeM) return -1;
    const auto projection = rig.at(c).camera.Project(p);
    if (!projection.valid()) continue;
    const double cos_axis = p.z() / p.norm();
    if (cos_axis > best_cos) {
      best_cos = cos_axis;
      best = static_cast<int>(c);
      *pixel = projection.pixel;
    }
  }
  return best;
}

struct Scene {
  CameraRig rig;
  pm::Map map;
  std::vector<char> visible_now;  // per landmark index: detectable in the current light
  std::vector<float> response;    // per landmark index: detector strength, stable over frames
  std::vector<std::pair<double, uint32_t>> by_x;  // (x, landmark index), sorted
  std::vector<Rigid3d> truth;     // map_from_body per iteration
  double route_length_m = 0.0;
  size_t facade_landmarks = 0;
};

Scene MakeScene(const SceneOptions& o) {
  Scene scene;
  scene.rig = perennial::sim::MakeRig(perennial::sim::CameraOptions{});
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);

  const double margin = o.candidate_radius_m + kTrackHalfM + kRangeM;
  const double x0 = margin;
  scene.route_length_m = 2.0 * margin + o.step_m * (o.iterations - 1);
  for (int k = 0; k < o.iterations; ++k) scene.truth.push_back(Road::MapFromBody(x0 + o.step_m * k, kQueryLane));

  pm::MapData data;
  const char* names[5] = {"day", "dusk", "night", "dusk-observation", "noon-observation"};
  for (int s = 0; s < 5; ++s) {
    data.sessions.push_back({pm::SessionId(s + 1), names[s], s < 3 ? pm::SessionKind::kRich : pm::SessionKind::kObservation,
                             0, 0, {}, ""});
  }
  const int vertices_per_session = static_cast<int>(std::floor(scene.route_length_m)) + 1;
  for (int s = 0; s < 3; ++s) {
    for (int i = 0; i < vertices_per_session; ++i) {
      data.vertices.push_back({pm::VertexId((s + 1) * 1000000 + i), pm::SessionId(s + 1), 0,
                               Road::MapFromBody(static_cast<double>(i), kRichLanes[s])});
    }
  }

  // C_k holds the landmarks tracked from a vertex within the radius: those within about
  // radius + the track's half length of the prior along the road.
  const double density = o.target_candidates / (2.0 * (o.candidate_radius_m + 0.75 * kTrackHalfM));
  const auto total = static_cast<size_t>(density * scene.route_length_m);
  std::vector<uint8_t> prototype(kDescriptorBytes);
  uint32_t keypoint_counter = 0;
  // Facade rows are laid out as a unit; `row_left` members of the current row remain.
  int row_left = 0;
  double row_x = 0.0, row_y = 0.0, row_z = 0.0;
  while (data.landmarks.size() < total) {
    pm::Landmark l;
    l.id = pm::LandmarkId(static_cast<int64_t>(data.landmarks.size()) + 1);
    l.descriptor_count = 1;
    l.descriptors.resize(kDescriptorBytes);
    bool facade = false;
    // A row starts with probability p and yields 6 landmarks, so the share is 6p / (6p + 1 - p).
    if (row_left == 0 && u(rng) < o.facade_fraction / (6.0 - 5.0 * o.facade_fraction)) {
      row_left = 6;
      row_x = u(rng) * (scene.route_length_m - 9.0);
      row_y = (u(rng) < 0.5 ? -1.0 : 1.0) * (6.0 + 10.0 * u(rng));
      row_z = 2.0 + 5.0 * u(rng);
      RandomDescriptor(rng, prototype.data());
    }
    double x, y, z;
    if (row_left > 0) {
      facade = true;
      x = row_x + 1.5 * (6 - row_left);
      y = row_y;
      z = row_z;
      std::copy(prototype.begin(), prototype.end(), l.descriptors.begin());
      FlipBits(rng, 0.08, l.descriptors.data());
      --row_left;
    } else {
      x = u(rng) * scene.route_length_m;
      y = (u(rng) < 0.5 ? -1.0 : 1.0) * (4.0 + 26.0 * u(rng));
      z = 0.3 + 7.7 * u(rng);
      RandomDescriptor(rng, l.descriptors.data());
    }
    l.position_in_map = Eigen::Vector3d(x, Road::CentreY(x) + y, z);
    const auto creator = static_cast<int>(3.0 * u(rng));
    l.created_by = pm::SessionId(creator + 1);

    std::vector<pm::Observation> observations;
    bool seen_by[3] = {false, false, false};
    const auto track = [&](int s, int count) {
      const int first = static_cast<int>(std::lround(x - kTrackHalfM + (2.0 * kTrackHalfM - (count - 1)) * u(rng)));
      for (int i = std::max(first, 0); i < std::min(first + count, vertices_per_session); ++i) {
        const pm::Vertex& v = data.vertices[static_cast<size_t>(s * vertices_per_session + i)];
        Eigen::Vector2d pixel;
        const int c = BestCamera(scene.rig, v.map_from_body.Inverse(), l.position_in_map, &pixel);
        if (c < 0) continue;
        observations.push_back({v.id, l.id, pm::CameraIndex(c), keypoint_counter++, static_cast<float>(pixel.x()),
                                static_cast<float>(pixel.y())});
        seen_by[s] = true;
      }
    };
    track(creator, kTrackVertices);
    if (!seen_by[creator]) continue;  // placed where its creator could not have seen it
    for (int s = 0; s < 3; ++s) {
      if (s != creator && u(rng) < 0.25) track(s, kTrackVertices / 2);
    }
    l.observation_count = static_cast<uint32_t>(observations.size());
    const uint32_t index = static_cast<uint32_t>(data.landmarks.size());
    // The light now is dusk: session 2's landmarks are detectable four times as often.
    const bool visible = u(rng) < (seen_by[1] ? 0.4 : 0.1);
    scene.visible_now.push_back(visible ? 1 : 0);
    scene.response.push_back(static_cast<float>(u(rng)));
    scene.by_x.emplace_back(x, index);
    if (u(rng) < (visible ? 0.8 : 0.1)) data.marks.push_back({l.id, pm::SessionId(4), 1 + Bits(rng) % 3});
    if (u(rng) < 0.2) data.marks.push_back({l.id, pm::SessionId(5), 1 + Bits(rng) % 3});
    scene.facade_landmarks += facade ? 1 : 0;
    data.observations.insert(data.observations.end(), observations.begin(), observations.end());
    data.landmarks.push_back(std::move(l));
  }
  std::sort(scene.by_x.begin(), scene.by_x.end());
  scene.map = pm::Map(std::move(data));
  return scene;
}

// Odometry-like error of one increment.
Rigid3d OdometryError(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Quaterniond q = Eigen::AngleAxisd(0.5 * kDeg * n(rng), Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(0.1 * kDeg * n(rng), Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(0.1 * kDeg * n(rng), Eigen::Vector3d::UnitX());
  return Rigid3d(q.normalized(), Eigen::Vector3d(0.03 * n(rng), 0.03 * n(rng), 0.01 * n(rng)));
}

struct Frame {
  msg::FeatureFrame frame;
  // Per camera, per keypoint: the landmark index it images, or -1 for clutter.
  std::vector<std::vector<int64_t>> landmark_of;
  size_t landmark_keypoints = 0;
};

Frame MakeFrame(const Scene& scene, const SceneOptions& o, int k) {
  std::mt19937_64 rng(o.seed * 1000003u + static_cast<uint64_t>(k));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, perennial::sim::CameraOptions{}.pixel_noise_px);
  const Rigid3d& map_from_body = scene.truth[static_cast<size_t>(k)];
  const Rigid3d body_from_map = map_from_body.Inverse();
  struct Detection {
    float response;
    uint32_t landmark;
    Eigen::Vector2d pixel;
  };
  std::vector<std::vector<Detection>> detections(scene.rig.size());
  const double x = map_from_body.translation.x();
  auto it = std::lower_bound(scene.by_x.begin(), scene.by_x.end(), std::make_pair(x - kRangeM, uint32_t{0}));
  for (; it != scene.by_x.end() && it->first <= x + kRangeM; ++it) {
    const uint32_t l = it->second;
    // 10 % of the detectable landmarks are missed in any one frame.
    if (!scene.visible_now[l] || u(rng) < 0.1) continue;
    Eigen::Vector2d pixel;
    const int c = BestCamera(scene.rig, body_from_map, scene.map.landmarks()[l].position_in_map, &pixel);
    if (c >= 0) detections[static_cast<size_t>(c)].push_back({scene.response[l], l, pixel});
  }
  // The simulator's 90 clutter keypoints of 500 per image.
  const auto min_clutter = static_cast<size_t>(std::ceil(0.18 * o.keypoints_per_camera));
  const size_t max_landmarks = o.keypoints_per_camera - min_clutter;

  Frame f;
  f.frame.header.stamp_ns = static_cast<int64_t>(k) * 80000000;
  f.frame.vehicle_id = "bench";
  f.frame.frame_index = static_cast<uint64_t>(k);
  for (uint32_t c = 0; c < scene.rig.size(); ++c) {
    const auto& camera = scene.rig.at(c).camera;
    const double width = camera.parameters().width, height = camera.parameters().height;
    std::vector<Detection>& d = detections[c];
    std::sort(d.begin(), d.end(), [](const Detection& a, const Detection& b) { return a.response > b.response; });
    if (d.size() > max_landmarks) d.resize(max_landmarks);
    std::vector<uint32_t> order(o.keypoints_per_camera);
    for (uint32_t i = 0; i < order.size(); ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), rng);

    msg::CameraFeatures features;
    features.camera_index = c;
    features.descriptor_bytes = kDescriptorBytes;
    features.x.resize(o.keypoints_per_camera);
    features.y.resize(o.keypoints_per_camera);
    features.response.resize(o.keypoints_per_camera);
    features.descriptors.resize(size_t{o.keypoints_per_camera} * kDescriptorBytes);
    std::vector<int64_t> landmark_of(o.keypoints_per_camera, -1);
    for (uint32_t i = 0; i < o.keypoints_per_camera; ++i) {
      const uint32_t slot = order[i];
      uint8_t* descriptor = features.descriptors.data() + size_t{slot} * kDescriptorBytes;
      if (i < d.size()) {
        const Eigen::Vector2d p = d[i].pixel + Eigen::Vector2d(noise(rng), noise(rng));
        features.x[slot] = static_cast<float>(std::clamp(p.x(), 0.0, width - 1.0));
        features.y[slot] = static_cast<float>(std::clamp(p.y(), 0.0, height - 1.0));
        features.response[slot] = d[i].response;
        const auto& source = scene.map.landmarks()[d[i].landmark].descriptors;
        std::copy(source.begin(), source.end(), descriptor);
        FlipBits(rng, perennial::sim::CameraOptions{}.descriptor_noise, descriptor);
        landmark_of[slot] = d[i].landmark;
        ++f.landmark_keypoints;
      } else {
        features.x[slot] = static_cast<float>(u(rng) * (width - 1.0));
        features.y[slot] = static_cast<float>(u(rng) * (height - 1.0));
        features.response[slot] = static_cast<float>(u(rng));
        RandomDescriptor(rng, descriptor);
      }
    }
    f.frame.cameras.push_back(std::move(features));
    f.landmark_of.push_back(std::move(landmark_of));
  }
  return f;
}

// ---- the two passes ----------------------------------------------------------------------------

struct PoseError {
  double position_m = 0.0, rotation_deg = 0.0;
};

PoseError ErrorOf(const Rigid3d& estimate, const Rigid3d& truth) {
  return {(estimate.translation - truth.translation).norm(),
          perennial::geometry::RotationAngleBetween(estimate.rotation, truth.rotation) / kDeg};
}

// The prior of iteration k: the previous estimate (the previous prior when not localized) moved
// by the true increment with an odometry error.
class PriorChain {
 public:
  PriorChain(const Scene& scene, uint64_t seed) : scene_(scene), seed_(seed) {}
  Rigid3d Next(int k) {
    std::mt19937_64 rng(seed_ * 7919u + static_cast<uint64_t>(k));
    const auto i = static_cast<size_t>(k);
    if (k == 0) return scene_.truth[0] * OdometryError(rng);
    return (base_ * (scene_.truth[i - 1].Inverse() * scene_.truth[i]) * OdometryError(rng)).Normalized();
  }
  void Close(const Rigid3d& pose) { base_ = pose; }

 private:
  const Scene& scene_;
  uint64_t seed_;
  Rigid3d base_;
};

struct IterationRecord {
  bool localized = false;
  Rigid3d pose;
  PoseError prior_error, error;
  size_t candidates = 0, selected = 0, matches = 0, inliers = 0;
  size_t landmark_keypoints = 0;
};

struct StepPass {
  std::vector<IterationRecord> records;
  Samples total;
  // The iteration without the selector's answer (its callback timed apart): the vehicle's share,
  // what the pose solver does when the selector runs in the cloud.
  Samples vehicle;
  std::vector<double> reported_ms;  // IterationResult::seconds
};

// The loop's objects as the services run them: the selector answers the tracker's request, the
// tracker matches and solves. The prior chain reaches the tracker as wheel odometry (the true
// motion with its error), so its prior is PriorChain's; relocalization is off, as the bar is about
// the tracking iteration.
StepPass RunStep(const Scene& scene, const SceneOptions& o, const loc::SortieLocalizerOptions& options) {
  StepPass pass;
  loc::LandmarkSelector selector(std::shared_ptr<const pm::Map>(&scene.map, [](const pm::Map*) {}), options.selector);
  loc::PoseTrackerOptions tracker_options = options.tracker;
  tracker_options.relocalize_on_failure = false;
  tracker_options.relocalize_after_lost = std::numeric_limits<uint32_t>::max();
  loc::PoseTracker tracker(scene.rig, tracker_options);
  PriorChain priors(scene, o.seed);
  Rigid3d last;
  for (int k = 0; k < o.iterations; ++k) {
    const Frame f = MakeFrame(scene, o, k);
    const Rigid3d prior = priors.Next(k);
    if (k == 0) {
      tracker.SetInitialPose(prior);
    } else {
      msg::WheelOdometry odometry;
      odometry.start_stamp_ns = static_cast<int64_t>(k - 1) * 80000000;
      odometry.header.stamp_ns = f.frame.header.stamp_ns;
      const Rigid3d motion = last.Inverse() * prior;
      odometry.previous_from_current.position = motion.translation;
      odometry.previous_from_current.orientation = motion.rotation;
      tracker.AddOdometry(odometry);
    }
    Clocks selecting;
    const Clocks start = Clocks::Now();
    const loc::IterationResult r = tracker.Run(f.frame, [&](const loc::SelectionRequest& request) {
      const Clocks asked = Clocks::Now();
      loc::Selection answer = selector.Select("bench", request);
      selecting += Clocks::Now() - asked;
      return answer;
    });
    const Clocks whole = Clocks::Now() - start;
    pass.total.Add(whole);
    pass.vehicle.Add(whole - selecting);
    pass.reported_ms.push_back(1e3 * r.seconds);
    priors.Close(r.map_from_body);
    last = r.map_from_body;
    IterationRecord rec;
    rec.localized = r.localized;
    rec.pose = r.map_from_body;
    rec.prior_error = ErrorOf(r.prior_map_from_body, scene.truth[static_cast<size_t>(k)]);
    rec.error = ErrorOf(r.map_from_body, scene.truth[static_cast<size_t>(k)]);
    rec.candidates = r.candidates;
    rec.selected = r.selected;
    rec.matches = r.matches;
    rec.inliers = r.inliers;
    rec.landmark_keypoints = f.landmark_keypoints;
    pass.records.push_back(rec);
  }
  return pass;
}

struct SplitPass {
  std::vector<IterationRecord> records;
  Samples candidates, select, feedback, total;
  // Per MatchAndSolve call of pose_tracker.cc: [0] around the prior, [1] the re-match around the
  // refined pose (only iterations whose first solve succeeded and rematch_radius_px > 0).
  Samples predict[2], match[2], solve[2];
  std::vector<double> ransac_ms[2], refine_ms[2], matches[2];
  std::vector<double> ransac_iterations[2], refinement_rounds[2], refinement_iterations[2];
  std::vector<double> wrong_match_fraction, wrong_inlier_fraction;
};

// pose_tracker.cc's MatchAndSolve, from the same public pieces, timed piece by piece.
struct Solved {
  loc::PoseSolverSummary summary;
  std::vector<uint32_t> correspondence_landmark;
  std::vector<char> correspondence_wrong;  // the keypoint is not the landmark's (ground truth)
  std::vector<uint32_t> observed;
  size_t matches = 0;
};

Solved MatchAndSolve(const Scene& scene, const Frame& f, const loc::SortieLocalizerOptions& options,
                     const loc::PoseSolver& solver, const Rigid3d& prior, const std::vector<uint32_t>& landmarks,
                     double radius_px, Clocks* predict, Clocks* match, Clocks* solve) {
  const pm::Map& map = scene.map;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Solved out;
  const Clocks start = Clocks::Now();
  std::vector<uint8_t> descriptors(landmarks.size() * kDescriptorBytes);
  for (size_t i = 0; i < landmarks.size(); ++i) {
    std::copy_n(map.landmarks()[landmarks[i]].descriptors.begin(), kDescriptorBytes,
                descriptors.begin() + static_cast<std::ptrdiff_t>(i * kDescriptorBytes));
  }
  std::vector<loc::PoseCorrespondence> correspondences;
  std::vector<Eigen::Vector2d> predicted(landmarks.size());
  perennial::features::GuidedMatchOptions matching = options.tracker.matching;
  matching.radius_px = radius_px;
  Clocks mark = Clocks::Now();
  *predict += mark - start;
  for (const msg::CameraFeatures& features : f.frame.cameras) {
    if (features.count() == 0) continue;
    const auto& camera = scene.rig.at(features.camera_index);
    const Rigid3d camera_from_map = (prior * camera.body_from_camera).Inverse();
    for (size_t i = 0; i < landmarks.size(); ++i) {
      const auto projection = camera.camera.Project(camera_from_map * map.landmarks()[landmarks[i]].position_in_map);
      predicted[i] = projection.valid() ? projection.pixel : Eigen::Vector2d(nan, nan);
    }
    const Clocks predicted_at = Clocks::Now();
    *predict += predicted_at - mark;
    const perennial::features::GuidedMatcher matcher(features, radius_px);
    for (const auto& m : matcher.FindMatches(predicted, descriptors, kDescriptorBytes, matching)) {
      loc::PoseCorrespondence c;
      c.camera_index = features.camera_index;
      c.pixel = Eigen::Vector2d(features.x[m.query], features.y[m.query]);
      c.point_in_map = map.landmarks()[landmarks[m.train]].position_in_map;
      c.landmark = map.landmarks()[landmarks[m.train]].id;
      correspondences.push_back(c);
      out.correspondence_landmark.push_back(landmarks[m.train]);
      out.correspondence_wrong.push_back(f.landmark_of[features.camera_index][m.query] != landmarks[m.train]);
    }
    mark = Clocks::Now();
    *match += mark - predicted_at;
  }
  out.matches = correspondences.size();
  out.summary = solver.Solve(correspondences, prior);
  if (out.summary.success()) {
    for (const uint32_t i : out.summary.inliers) out.observed.push_back(out.correspondence_landmark[i]);
    std::sort(out.observed.begin(), out.observed.end());
    out.observed.erase(std::unique(out.observed.begin(), out.observed.end()), out.observed.end());
  }
  *solve += Clocks::Now() - mark;
  return out;
}

// pose_tracker.cc's Step and Track.
SplitPass RunSplit(const Scene& scene, const SceneOptions& o, const loc::SortieLocalizerOptions& options) {
  SplitPass pass;
  const pm::Map& map = scene.map;
  loc::Ranker ranker(map, options.selector.ranker);
  const loc::PoseSolver solver(scene.rig, options.tracker.solver);
  PriorChain priors(scene, o.seed);
  for (int k = 0; k < o.iterations; ++k) {
    const Frame f = MakeFrame(scene, o, k);
    const Rigid3d prior = priors.Next(k);
    IterationRecord rec;
    rec.pose = prior;
    Clocks predict[2] = {}, match[2] = {}, solve[2] = {};
    const Clocks t0 = Clocks::Now();
    const std::vector<uint32_t> candidates = map.CandidateLandmarkIndices(prior.translation, options.selector.candidate_radius_m);
    const Clocks t1 = Clocks::Now();
    const loc::RankedSelection selection = ranker.Select(candidates);
    const Clocks t2 = Clocks::Now();
    Solved first = MatchAndSolve(scene, f, options, solver, prior, selection.selected, options.tracker.matching.radius_px,
                                 &predict[0], &match[0], &solve[0]);
    const auto record = [&](int p, const Solved& call) {
      pass.ransac_ms[p].push_back(1e3 * call.summary.ransac_seconds);
      pass.refine_ms[p].push_back(1e3 * call.summary.refinement_seconds);
      pass.matches[p].push_back(static_cast<double>(call.matches));
      pass.ransac_iterations[p].push_back(call.summary.ransac_iterations);
      pass.refinement_rounds[p].push_back(call.summary.refinement_rounds);
      pass.refinement_iterations[p].push_back(call.summary.refinement_iterations);
    };
    record(0, first);
    bool rematched = false;
    Solved solved;
    // PoseTracker::Track: re-match only when the first solve rejected enough of its matches (its
    // further passes, while the pose moves by more than 1 cm, are not mirrored: the split check
    // below would flag a scene that needs them).
    if (first.summary.success() && options.tracker.rematch_radius_px > 0.0 &&
        static_cast<double>(first.summary.inliers.size()) <
            options.tracker.rematch_below_inlier_share * static_cast<double>(first.matches)) {
      rematched = true;
      Solved second = MatchAndSolve(scene, f, options, solver, first.summary.map_from_body, selection.selected,
                                    options.tracker.rematch_radius_px, &predict[1], &match[1], &solve[1]);
      record(1, second);
      solved = second.summary.success() ? std::move(second) : std::move(first);
    } else {
      solved = std::move(first);
    }
    const Clocks t3 = Clocks::Now();
    ranker.Feedback(selection.selected, solved.observed);
    const Clocks t4 = Clocks::Now();

    pass.candidates.Add(t1 - t0);
    pass.select.Add(t2 - t1);
    pass.feedback.Add(t4 - t3);
    pass.total.Add(t4 - t0);
    for (int p = 0; p < (rematched ? 2 : 1); ++p) {
      pass.predict[p].Add(predict[p]);
      pass.match[p].Add(match[p]);
      pass.solve[p].Add(solve[p]);
    }
    size_t wrong = 0, wrong_inliers = 0;
    for (const char w : solved.correspondence_wrong) wrong += w ? 1 : 0;
    for (const uint32_t i : solved.summary.inliers) wrong_inliers += solved.correspondence_wrong[i] ? 1 : 0;
    if (solved.matches > 0) {
      pass.wrong_match_fraction.push_back(static_cast<double>(wrong) / static_cast<double>(solved.matches));
    }
    if (solved.summary.success()) {
      pass.wrong_inlier_fraction.push_back(static_cast<double>(wrong_inliers) /
                                           static_cast<double>(solved.summary.inliers.size()));
    }

    rec.localized = solved.summary.success();
    if (rec.localized) rec.pose = solved.summary.map_from_body;
    priors.Close(rec.pose);
    rec.prior_error = ErrorOf(prior, scene.truth[static_cast<size_t>(k)]);
    rec.error = ErrorOf(rec.pose, scene.truth[static_cast<size_t>(k)]);
    rec.candidates = candidates.size();
    rec.selected = selection.selected.size();
    rec.matches = solved.matches;
    rec.inliers = solved.observed.size();
    rec.landmark_keypoints = f.landmark_keypoints;
    pass.records.push_back(rec);
  }
  return pass;
}

// Drops the warm-up iterations (the ranker has no feedback yet, the caches are cold).
Samples Steady(const Samples& s, int warmup) {
  Samples out;
  const auto skip = static_cast<std::ptrdiff_t>(std::min<size_t>(static_cast<size_t>(warmup), s.wall.size()));
  out.wall.assign(s.wall.begin() + skip, s.wall.end());
  out.thread.assign(s.thread.begin() + skip, s.thread.end());
  out.process.assign(s.process.begin() + skip, s.process.end());
  return out;
}

std::vector<double> Steady(const std::vector<double>& v, int warmup) {
  return {v.begin() + std::min<std::ptrdiff_t>(warmup, static_cast<std::ptrdiff_t>(v.size())), v.end()};
}

struct Quality {
  double localized_fraction = 0.0;
  Stats position_m, rotation_deg, prior_position_m, prior_rotation_deg;
  Stats candidates, selected, matches, inliers, landmark_keypoints;
};

Quality Assess(const std::vector<IterationRecord>& records, int warmup) {
  std::vector<double> pos, rot, prior_pos, prior_rot, cand, sel, mat, inl, kp;
  size_t localized = 0;
  for (size_t k = static_cast<size_t>(warmup); k < records.size(); ++k) {
    const IterationRecord& r = records[k];
    localized += r.localized ? 1 : 0;
    if (r.localized) {
      pos.push_back(r.error.position_m);
      rot.push_back(r.error.rotation_deg);
    }
    prior_pos.push_back(r.prior_error.position_m);
    prior_rot.push_back(r.prior_error.rotation_deg);
    cand.push_back(static_cast<double>(r.candidates));
    sel.push_back(static_cast<double>(r.selected));
    mat.push_back(static_cast<double>(r.matches));
    inl.push_back(static_cast<double>(r.inliers));
    kp.push_back(static_cast<double>(r.landmark_keypoints));
  }
  Quality q;
  q.localized_fraction = cand.empty() ? 0.0 : static_cast<double>(localized) / static_cast<double>(cand.size());
  q.position_m = Describe(pos);
  q.rotation_deg = Describe(rot);
  q.prior_position_m = Describe(prior_pos);
  q.prior_rotation_deg = Describe(prior_rot);
  q.candidates = Describe(cand);
  q.selected = Describe(sel);
  q.matches = Describe(mat);
  q.inliers = Describe(inl);
  q.landmark_keypoints = Describe(kp);
  return q;
}

nlohmann::json ToJson(const Quality& q) {
  return {{"localized_fraction", q.localized_fraction},
          {"position_error_m", ToJson(q.position_m)},
          {"rotation_error_deg", ToJson(q.rotation_deg)},
          {"prior_position_error_m", ToJson(q.prior_position_m)},
          {"prior_rotation_error_deg", ToJson(q.prior_rotation_deg)},
          {"candidates", ToJson(q.candidates)},
          {"selected", ToJson(q.selected)},
          {"matches", ToJson(q.matches)},
          {"inliers", ToJson(q.inliers)},
          {"landmark_keypoints", ToJson(q.landmark_keypoints)}};
}

void PrintRow(const char* name, const Samples& s) {
  const Stats t = Describe(s.thread), p = Describe(s.process), w = Describe(s.wall);
  std::fprintf(stderr, "  %-26s %8.3f %8.3f %8.3f %8.3f | %8.3f | %8.3f %8.3f\n", name, t.median, t.p95, t.max,
               t.mean, p.median, w.median, w.p95);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"One localization iteration (the tracker's iteration) on a synthetic road scene, against the 100 Hz bar"};
  SceneOptions scene_options;
  loc::SortieLocalizerOptions options;
  size_t selected = 1800;
  double selection_ratio = 0.2;
  int warmup = 10;
  std::string json_path;
  app.add_option("--iterations", scene_options.iterations, "iterations along the path")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--keypoints", scene_options.keypoints_per_camera, "keypoints per camera")
      ->capture_default_str()
      ->check(CLI::Range(10u, 100000u));
  app.add_option("--landmarks", scene_options.target_candidates, "candidate landmarks within the radius (about)")
      ->capture_default_str()
      ->check(CLI::Range(100u, 10000000u));
  app.add_option("--selected", selected, "m: the most landmarks selected per iteration")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--selection-ratio", selection_ratio, "sr")->capture_default_str();
  app.add_option("--step-m", scene_options.step_m, "distance driven per iteration (m)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 5.0));
  app.add_option("--warmup", warmup, "first iterations left out of the statistics")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--facade-fraction", scene_options.facade_fraction,
                 "share of landmarks in facade rows of six sharing a prototype descriptor")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--rematch-radius-px", options.tracker.rematch_radius_px,
                 "LocalizerOptions::rematch_radius_px: the second matching pass (0: off)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 100.0));
  app.add_option("--seed", scene_options.seed, "scene seed")->capture_default_str();
  app.add_option("--json", json_path, "also write the summary here");
  CLI11_PARSE(app, argc, argv);
  if (warmup >= scene_options.iterations) {
    std::fprintf(stderr, "bench_localization_iteration: --warmup must be below --iterations\n");
    return 1;
  }

  options.selector.candidate_radius_m = 30.0;
  options.selector.ranker.function = loc::RankingFunction::kRank;
  options.selector.ranker.selection.selection_ratio = selection_ratio;
  options.selector.ranker.selection.max_landmarks = selected;
  // The simulator's keypoint noise.
  options.tracker.solver.keypoint_sigma_px = perennial::sim::CameraOptions{}.pixel_noise_px;
  scene_options.candidate_radius_m = options.selector.candidate_radius_m;
  {
    std::string why;
    if (!options.Check(&why)) {
      std::fprintf(stderr, "bench_localization_iteration: %s\n", why.c_str());
      return 1;
    }
  }

  const auto build_start = std::chrono::steady_clock::now();
  const Scene scene = MakeScene(scene_options);
  const double build_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - build_start).count();
  std::fprintf(stderr,
               "scene: %.0f m road, %zu landmarks (%zu in facade rows), %zu vertices, %zu observations, %zu marks; "
               "built in %.1f s\n",
               scene.route_length_m, scene.map.landmarks().size(), scene.facade_landmarks,
               scene.map.vertices().size(), scene.map.observations().size(), scene.map.marks().size(), build_s);

  const StepPass step = RunStep(scene, scene_options, options);
  const SplitPass split = RunSplit(scene, scene_options, options);

  // The split pass must be the same computation: the same poses, iteration by iteration.
  double max_pose_difference_m = 0.0;
  size_t status_mismatches = 0;
  for (size_t k = 0; k < step.records.size(); ++k) {
    status_mismatches += step.records[k].localized != split.records[k].localized ? 1 : 0;
    max_pose_difference_m = std::max(
        max_pose_difference_m, (step.records[k].pose.translation - split.records[k].pose.translation).norm());
  }

  const Quality quality = Assess(step.records, warmup);
  const Quality all_quality = Assess(step.records, 0);
  const Samples step_total = Steady(step.total, warmup);
  const Stats step_cpu = Describe(step_total.thread);
  const Stats step_process = Describe(step_total.process);
  const Stats step_wall = Describe(step_total.wall);
  const double rate_median_hz = 1e3 / step_cpu.median;
  const double rate_p95_hz = 1e3 / step_cpu.p95;
  const double throughput_hz = 1e3 / step_cpu.mean;
  const Stats vehicle_cpu = Describe(Steady(step.vehicle, warmup).thread);
  const Stats select_cpu = Describe(Steady(split.select, warmup).thread);

  // A working iteration: localized nearly always, and errors far below what the prior carries
  // and below what a lane-level use tolerates. 10 cm and 0.2 degrees are ~10x what hundreds of
  // inliers at 0.6 px give (the pose solver benchmark's errors are millimetres and millidegrees),
  // so the bar catches a broken solve, not noise.
  const bool working = quality.localized_fraction >= 0.99 && quality.position_m.p95 <= 0.10 &&
                       quality.rotation_deg.p95 <= 0.2;
  const bool reproduces = status_mismatches == 0 && max_pose_difference_m < 1e-9;

  std::fprintf(stderr, "\niterations %d (statistics over the last %d), %u keypoints x %zu cameras, m = %zu, sr = %.2f\n",
               scene_options.iterations, scene_options.iterations - warmup, scene_options.keypoints_per_camera,
               scene.rig.size(), selected, selection_ratio);
  std::fprintf(stderr, "  per iteration (mean): candidates %.0f, selected %.0f, landmark keypoints %.0f, matches %.0f"
               " (%.1f %% wrong), inliers %.0f (%.2f %% wrong)\n",
               quality.candidates.mean, quality.selected.mean, quality.landmark_keypoints.mean, quality.matches.mean,
               100.0 * Describe(Steady(split.wrong_match_fraction, warmup)).mean, quality.inliers.mean,
               100.0 * Describe(Steady(split.wrong_inlier_fraction, warmup)).mean);
  std::fprintf(stderr, "  localized %.1f %% (all iterations %.1f %%); error median/p95/max %.1f/%.1f/%.1f mm, "
               "%.2f/%.2f/%.2f mdeg; prior error median %.1f mm %.0f mdeg\n",
               100.0 * quality.localized_fraction, 100.0 * all_quality.localized_fraction,
               1e3 * quality.position_m.median, 1e3 * quality.position_m.p95, 1e3 * quality.position_m.max,
               1e3 * quality.rotation_deg.median, 1e3 * quality.rotation_deg.p95, 1e3 * quality.rotation_deg.max,
               1e3 * quality.prior_position_m.median, 1e3 * quality.prior_rotation_deg.median);
  std::fprintf(stderr, "  split pass reproduces step: %s (max pose difference %.2e m, %zu status mismatches)\n",
               reproduces ? "yes" : "NO: it no longer mirrors pose_tracker.cc", max_pose_difference_m,
               status_mismatches);
  std::fprintf(stderr, "\n  %-26s %8s %8s %8s %8s | %8s | %8s %8s\n", "ms", "cpu med", "cpu p95", "cpu max",
               "cpu mean", "proc med", "wall med", "wall p95");
  PrintRow("the tracker's iteration", step_total);
  PrintRow("  without the selector", Steady(step.vehicle, warmup));
  PrintRow("split: candidates", Steady(split.candidates, warmup));
  PrintRow("split: Ranker::Select", Steady(split.select, warmup));
  PrintRow("split: gather + predict", Steady(split.predict[0], warmup));
  PrintRow("split: GuidedMatcher", Steady(split.match[0], warmup));
  PrintRow("split: PoseSolver::Solve", Steady(split.solve[0], warmup));
  PrintRow("split: re-match predict", Steady(split.predict[1], warmup));
  PrintRow("split: re-match matcher", Steady(split.match[1], warmup));
  PrintRow("split: re-match Solve", Steady(split.solve[1], warmup));
  PrintRow("split: Ranker::Feedback", Steady(split.feedback, warmup));
  PrintRow("split: total", Steady(split.total, warmup));
  Stats ransac[2], refine[2], matches[2], ransac_iterations[2], rounds[2], refinement_steps[2];
  for (int p = 0; p < 2; ++p) {
    ransac[p] = Describe(Steady(split.ransac_ms[p], warmup));
    refine[p] = Describe(Steady(split.refine_ms[p], warmup));
    matches[p] = Describe(Steady(split.matches[p], warmup));
    ransac_iterations[p] = Describe(Steady(split.ransac_iterations[p], warmup));
    rounds[p] = Describe(Steady(split.refinement_rounds[p], warmup));
    refinement_steps[p] = Describe(Steady(split.refinement_iterations[p], warmup));
    std::fprintf(stderr,
                 "  %s: %.0f matches, solver wall RANSAC %.3f ms (%.1f hypotheses), refinement %.3f ms "
                 "(%.2f rounds, %.1f refinement steps)\n",
                 p == 0 ? "around the prior  " : "re-match (refined)", matches[p].mean, ransac[p].median,
                 ransac_iterations[p].mean, refine[p].median, rounds[p].mean, refinement_steps[p].mean);
  }
  std::fprintf(stderr,
               "\n  rate (thread CPU): %.0f Hz at the median, %.0f Hz at p95, %.0f Hz mean throughput; bar %.0f Hz: %s\n"
               "  the vehicle's share (without the selector, which runs in the cloud; the pose solver's cache"
               " update not included): %.0f Hz at the median, %.0f Hz at p95\n"
               "  paper: > %.0f Hz on a laptop; ratio %.0fx (median)\n"
               "  ranking + selection of %.0f candidates: %.3f ms median, %.3f ms p95 CPU; bar 1 ms: %s\n"
               "  iterations %s\n",
               rate_median_hz, rate_p95_hz, throughput_hz, kBarHz, rate_p95_hz >= kBarHz ? "met (p95)" :
               rate_median_hz >= kBarHz ? "met at the median only" : "NOT met",
               1e3 / vehicle_cpu.median, 1e3 / vehicle_cpu.p95, kPaperHz, rate_median_hz / kPaperHz, quality.candidates.mean, select_cpu.median, select_cpu.p95,
               select_cpu.p95 < 1.0 ? "met (p95)" : select_cpu.median < 1.0 ? "met at the median only" : "NOT met",
               working ? "work" : "DO NOT WORK: the timing is not of a working iteration");

  nlohmann::json summary = {
      {"benchmark", "localization_iteration"},
      {"scene",
       {{"iterations", scene_options.iterations},
        {"warmup", warmup},
        {"keypoints_per_camera", scene_options.keypoints_per_camera},
        {"cameras", scene.rig.size()},
        {"target_candidates", scene_options.target_candidates},
        {"max_landmarks", selected},
        {"selection_ratio", selection_ratio},
        {"candidate_radius_m", options.selector.candidate_radius_m},
        {"step_m", scene_options.step_m},
        {"seed", scene_options.seed},
        {"facade_fraction", scene_options.facade_fraction},
        {"route_length_m", scene.route_length_m},
        {"map_landmarks", scene.map.landmarks().size()},
        {"facade_landmarks", scene.facade_landmarks},
        {"map_vertices", scene.map.vertices().size()},
        {"map_observations", scene.map.observations().size()},
        {"map_marks", scene.map.marks().size()},
        {"build_seconds", build_s}}},
      {"quality", ToJson(quality)},
      {"quality_all_iterations", ToJson(all_quality)},
      {"wrong_match_fraction", ToJson(Describe(Steady(split.wrong_match_fraction, warmup)))},
      {"wrong_inlier_fraction", ToJson(Describe(Steady(split.wrong_inlier_fraction, warmup)))},
      {"step_ms",
       {{"thread_cpu", ToJson(step_cpu)},
        {"process_cpu", ToJson(step_process)},
        {"wall", ToJson(step_wall)},
        {"reported_seconds_field", ToJson(Describe(Steady(step.reported_ms, warmup)))}}},
      {"vehicle_share_ms", Steady(step.vehicle, warmup).ToJsonMs()},
      {"split_ms",
       {{"candidates", Steady(split.candidates, warmup).ToJsonMs()},
        {"select", Steady(split.select, warmup).ToJsonMs()},
        {"predict", Steady(split.predict[0], warmup).ToJsonMs()},
        {"match", Steady(split.match[0], warmup).ToJsonMs()},
        {"solve", Steady(split.solve[0], warmup).ToJsonMs()},
        {"rematch_predict", Steady(split.predict[1], warmup).ToJsonMs()},
        {"rematch_match", Steady(split.match[1], warmup).ToJsonMs()},
        {"rematch_solve", Steady(split.solve[1], warmup).ToJsonMs()},
        {"matches", ToJson(matches[0])},
        {"rematch_matches", ToJson(matches[1])},
        {"solver_ransac_wall", ToJson(ransac[0])},
        {"solver_refinement_wall", ToJson(refine[0])},
        {"rematch_solver_ransac_wall", ToJson(ransac[1])},
        {"rematch_solver_refinement_wall", ToJson(refine[1])},
        {"ransac_iterations", ToJson(ransac_iterations[0])},
        {"refinement_rounds", ToJson(rounds[0])},
        {"refinement_iterations", ToJson(refinement_steps[0])},
        {"rematch_ransac_iterations", ToJson(ransac_iterations[1])},
        {"rematch_refinement_rounds", ToJson(rounds[1])},
        {"rematch_refinement_iterations", ToJson(refinement_steps[1])},
        {"feedback", Steady(split.feedback, warmup).ToJsonMs()},
        {"total", Steady(split.total, warmup).ToJsonMs()},
        {"rematch_radius_px", options.tracker.rematch_radius_px}}},
      {"split_reproduces_step",
       {{"reproduces", reproduces},
        {"max_pose_difference_m", max_pose_difference_m},
        {"status_mismatches", status_mismatches}}},
      {"rate_hz",
       {{"median", rate_median_hz}, {"p95", rate_p95_hz}, {"mean_throughput", throughput_hz}}},
      {"bar_hz", kBarHz},
      {"bar_met_median", rate_median_hz >= kBarHz},
      {"bar_met_p95", rate_p95_hz >= kBarHz},
      {"paper_hz", kPaperHz},
      {"ratio_to_paper_median", rate_median_hz / kPaperHz},
      {"select_bar_ms", 1.0},
      {"select_bar_met_p95", select_cpu.p95 < 1.0},
      {"working", working},
  };
  std::printf("%s\n", summary.dump(2).c_str());
  if (!json_path.empty()) std::ofstream(json_path) << summary.dump(2) << "\n";
  if (!working) return 2;
  return reproduces ? 0 : 3;
}
