#include "perennial/sim/simulator.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numeric>
#include <optional>

#include "perennial/common/error.h"
#include "perennial/common/progress.h"
#include "perennial/io/recording.h"
#include "perennial/msg/messages_sim.h"
#include "perennial/sim/gnss.h"
#include "perennial/sim/random.h"

namespace perennial::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kEyeHeight = 1.0;  // occlusion is traced from the rig centre at this height

// ---- rig ----------------------------------------------------------------------------------

struct Mount {
  const char* name;
  double yaw_deg;  // optical axis in the body frame, 0 = forward, 90 = left
  double pitch_down_deg;
  Eigen::Vector3d position;
};
const Mount kMounts[4] = {{"front", 0.0, 15.0, {1.9, 0.0, 0.8}},
                          {"left", 90.0, 25.0, {0.6, 0.95, 1.05}},
                          {"rear", 180.0, 15.0, {-2.1, 0.0, 0.95}},
                          {"right", -90.0, 25.0, {0.6, -0.95, 1.05}}};

geometry::Rigid3d BodyFromCamera(const Mount& m) {
  const double cy = std::cos(m.yaw_deg * kDeg), sy = std::sin(m.yaw_deg * kDeg);
  const double cb = std::cos(m.pitch_down_deg * kDeg), sb = std::sin(m.pitch_down_deg * kDeg);
  Eigen::Matrix3d r;
  r.col(2) = Eigen::Vector3d(cy * cb, sy * cb, -sb);  // optical axis
  r.col(0) = Eigen::Vector3d(sy, -cy, 0.0);           // image x: right of the axis
  r.col(1) = r.col(2).cross(r.col(0));                // image y: down
  return geometry::Rigid3d(Eigen::Quaterniond(r).normalized(), m.position);
}

// ---- trajectory ---------------------------------------------------------------------------

struct Trajectory {
  std::vector<double> s_at_ms;  // arc length along the route at each millisecond
  std::vector<double> lateral_at_ms;
  const Route* route = nullptr;
  double lane_offset = 0.0;
  SmoothNoise* lateral = nullptr;
  double lateral_std = 0.0;

  double duration_s() const { return 1e-3 * static_cast<double>(s_at_ms.size() - 1); }

  Eigen::Vector2d Position(double s) const {
    return route->Position(s) + (lane_offset + lateral_std * (*lateral)(s)) * route->Left(s);
  }
  // world_from_body at time t (seconds from the start).
  geometry::Rigid3d Pose(double t) const {
    const double at = std::clamp(t * 1e3, 0.0, static_cast<double>(s_at_ms.size() - 1));
    const size_t i = std::min(static_cast<size_t>(at), s_at_ms.size() - 2);
    const double f = at - static_cast<double>(i);
    const double s = s_at_ms[i] + f * (s_at_ms[i + 1] - s_at_ms[i]);
    const Eigen::Vector2d p = Position(s);
    const Eigen::Vector2d d = Position(s + 0.5) - Position(s - 0.5);
    const double yaw = std::atan2(d.y(), d.x());
    return geometry::Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())),
                             Eigen::Vector3d(p.x(), p.y(), 0.0));
  }
};

Trajectory Drive(const Route& route, const VehicleOptions& v, SmoothNoise* speed_noise,
                 SmoothNoise* lateral_noise) {
  Trajectory traj;
  traj.route = &route;
  traj.lane_offset = v.lane_offset_m;
  traj.lateral = lateral_noise;
  traj.lateral_std = v.lateral_std_m;
  const double v0 = v.speed_kmh / 3.6;
  constexpr double kLateralAcceleration = 2.0;  // m/s^2, a comfortable urban turn
  double s = 0.0;
  double speed = 0.0;
  traj.s_at_ms.push_back(0.0);
  while (s < route.length() && traj.s_at_ms.size() < 200'000'000) {
    const double kappa = std::abs(route.Curvature(s + 5.0));
    double target = v0 * std::max(0.3, 1.0 + v.speed_variation * (*speed_noise)(s));
    if (kappa > 1e-6) target = std::min(target, std::sqrt(kLateralAcceleration / kappa));
    // Accelerate and brake at most 1.5 m/s^2, so the speed profile is smooth.
    speed += std::clamp(target - speed, -1.5e-3, 1.5e-3);
    s += std::max(speed, 0.3) * 1e-3;
    traj.s_at_ms.push_back(std::min(s, route.length()));
  }
  return traj;
}

// ---- occlusion ----------------------------------------------------------------------------

// Per azimuth bin around the eye: the nearest wall and the nearest tall wall (>= 3 m), so that a
// low car in front of a building does not hide the building's occlusion.
// A monotonic stand-in for the angle of (x, y), in [0, 4): cheaper than atan2 and just as good
// for binning directions.
inline double PseudoAngle(double x, double y) {
  if (y >= 0.0) return x >= 0.0 ? y / (x + y + 1e-300) : 1.0 - x / (y - x);
  return x < 0.0 ? 2.0 - y / (-x - y) : 3.0 + x / (x - y + 1e-300);
}

// Per direction bin around the eye: the nearest wall and the nearest tall wall (>= 3 m), so that a
// low car in front of a building does not hide the building's occlusion.
class OcclusionBuffer {
 public:
  static constexpr int kBins = 720;

  OcclusionBuffer() {
    // Unit direction of each bin centre, inverting the pseudo-angle quadrant by quadrant.
    for (int b = 0; b < kBins; ++b) {
      const double a = (b + 0.5) * 4.0 / kBins;
      const int q = static_cast<int>(a);
      const double f = a - q;
      Eigen::Vector2d d;
      switch (q) {
        case 0: d = {1.0 - f, f}; break;
        case 1: d = {-f, 1.0 - f}; break;
        case 2: d = {f - 1.0, -f}; break;
        default: d = {f, f - 1.0}; break;
      }
      direction_[b] = d.normalized();
    }
  }

  void Build(const Eigen::Vector2d& eye, double range, const std::vector<const Wall*>& walls) {
    eye_ = eye;
    near_.assign(kBins, nullptr);
    tall_.assign(kBins, nullptr);
    near_d_.assign(kBins, 1e30f);
    tall_d_.assign(kBins, 1e30f);
    for (const Wall* w : walls) {
      const Eigen::Vector2d a = w->a.cast<double>() - eye, b = w->b.cast<double>() - eye;
      if (std::min(a.squaredNorm(), b.squaredNorm()) > (range + 50.0) * (range + 50.0)) continue;
      int first = Bin(a), last = Bin(b);
      int span = last - first;
      if (span < 0) span += kBins;
      if (span > kBins / 2) {  // the shorter way round is from b to a
        std::swap(first, last);
        span = kBins - span;
      }
      for (int k = 0; k <= span; ++k) {
        const int bin = (first + k) % kBins;
        const double t = Hit(direction_[bin], *w);
        if (t <= 0.0) continue;
        if (t < near_d_[bin]) {
          near_d_[bin] = static_cast<float>(t);
          near_[bin] = w;
        }
        if (w->height >= 3.0f && t < tall_d_[bin]) {
          tall_d_[bin] = static_cast<float>(t);
          tall_[bin] = w;
        }
      }
    }
  }

  // True when a wall hides `p` from the eye.
  bool Occluded(const Eigen::Vector3d& p) const {
    const Eigen::Vector2d d(p.x() - eye_.x(), p.y() - eye_.y());
    const double dist = d.norm();
    if (dist < 1e-6) return false;
    const int bin = Bin(d);
    for (const Wall* w : {near_[bin], tall_[bin]}) {
      if (w == nullptr) continue;
      const double t = Hit(d / dist, *w);
      if (t <= 0.0 || t > dist - 0.3) continue;  // the landmark's own surface does not hide it
      const double ray_height = kEyeHeight + (p.z() - kEyeHeight) * t / dist;
      if (ray_height < w->height) return true;
    }
    return false;
  }

 private:
  static int Bin(const Eigen::Vector2d& d) {
    return std::min(kBins - 1, static_cast<int>(PseudoAngle(d.x(), d.y()) * (kBins / 4.0)));
  }

  // Distance along the unit ray from the eye to wall segment w, or -1 when it misses.
  double Hit(const Eigen::Vector2d& dir, const Wall& w) const {
    const Eigen::Vector2d a = w.a.cast<double>() - eye_, e = (w.b - w.a).cast<double>();
    const double den = dir.x() * e.y() - dir.y() * e.x();
    if (std::abs(den) < 1e-12) return -1.0;
    const double t = (a.x() * e.y() - a.y() * e.x()) / den;
    const double u = (a.x() * dir.y() - a.y() * dir.x()) / den;
    return (u >= 0.0 && u <= 1.0) ? t : -1.0;
  }

  Eigen::Vector2d eye_ = Eigen::Vector2d::Zero();
  std::array<Eigen::Vector2d, kBins> direction_;
  std::vector<const Wall*> near_, tall_;
  std::vector<float> near_d_, tall_d_;
};

// ---- landmark grid ------------------------------------------------------------------------

class Grid {
 public:
  static constexpr double kCell = 8.0;
  explicit Grid(const World& world) {
    min_ = Eigen::Vector2d(1e300, 1e300);
    Eigen::Vector2d max(-1e300, -1e300);
    for (const Landmark& l : world.landmarks) {
      min_ = min_.cwiseMin(l.position.head<2>().cast<double>());
      max = max.cwiseMax(l.position.head<2>().cast<double>());
    }
    if (world.landmarks.empty()) min_ = max = Eigen::Vector2d::Zero();
    nx_ = static_cast<int>((max.x() - min_.x()) / kCell) + 1;
    ny_ = static_cast<int>((max.y() - min_.y()) / kCell) + 1;
    start_.assign(static_cast<size_t>(nx_) * ny_ + 1, 0);
    std::vector<int> cell_of(world.landmarks.size());
    for (size_t i = 0; i < world.landmarks.size(); ++i) {
      cell_of[i] = Cell(world.landmarks[i].position.head<2>().cast<double>());
      ++start_[cell_of[i] + 1];
    }
    std::partial_sum(start_.begin(), start_.end(), start_.begin());
    ids_.resize(world.landmarks.size());
    xy_.resize(world.landmarks.size());
    std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
    for (size_t i = 0; i < world.landmarks.size(); ++i) {
      const std::uint32_t at = fill[cell_of[i]]++;
      ids_[at] = static_cast<std::uint32_t>(i);
      xy_[at] = world.landmarks[i].position.head<2>();
    }
  }

  // Calls fn(id, squared horizontal distance) for the landmarks within `range` of p, in a fixed
  // order. Positions are kept per cell, so the scan reads memory in sequence.
  template <typename Fn>
  void ForNear(const Eigen::Vector2d& p, double range, Fn&& fn) const {
    const int x0 = std::max(0, static_cast<int>((p.x() - range - min_.x()) / kCell));
    const int x1 = std::min(nx_ - 1, static_cast<int>((p.x() + range - min_.x()) / kCell));
    const int y0 = std::max(0, static_cast<int>((p.y() - range - min_.y()) / kCell));
    const int y1 = std::min(ny_ - 1, static_cast<int>((p.y() + range - min_.y()) / kCell));
    const double px = p.x(), py = p.y(), range2 = range * range;
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const size_t c = static_cast<size_t>(y) * nx_ + x;
        for (std::uint32_t k = start_[c]; k < start_[c + 1]; ++k) {
          const double dx = xy_[k].x() - px, dy = xy_[k].y() - py;
          const double d2 = dx * dx + dy * dy;
          if (d2 <= range2) fn(ids_[k], d2);
        }
      }
    }
  }

 private:
  int Cell(const Eigen::Vector2d& p) const {
    const int x = std::clamp(static_cast<int>((p.x() - min_.x()) / kCell), 0, nx_ - 1);
    const int y = std::clamp(static_cast<int>((p.y() - min_.y()) / kCell), 0, ny_ - 1);
    return y * nx_ + x;
  }
  Eigen::Vector2d min_;
  int nx_ = 1, ny_ = 1;
  std::vector<std::uint32_t> start_;
  std::vector<std::uint32_t> ids_;
  std::vector<Eigen::Vector2f> xy_;
};

// ---- one traversal ------------------------------------------------------------------------

struct Candidate {
  float response;
  float x, y, size, angle;
  std::int64_t landmark;  // -1 clutter
  double distance;
};

class TraversalSimulator {
 public:
  TraversalSimulator(const Scenario& sc, const World& world, const Grid& grid,
                     const geometry::CameraRig& rig, std::uint64_t seed, int index)
      : sc_(sc), world_(world), grid_(grid), rig_(rig), spec_(sc.traversals[index]),
        seed_(HashWords({seed, 0x7472617600ULL, static_cast<std::uint64_t>(index)})) {
    condition_ = MakeCondition(spec_, sc.world.latitude_deg);
    AppearanceAxes(condition_, axes_);
    const size_t n = world.landmarks.size();
    parked_.resize(world.slots.size());
    for (size_t j = 0; j < world.slots.size(); ++j) {
      parked_[j] = world.ParkedVariant(static_cast<int>(j), spec_.start_ns);
      if (parked_[j] >= 0) ++parked_cars_;
    }
    visibility_.assign(n, 0.0f);
    for (size_t i = 0; i < n; ++i) {
      const Landmark& l = world.landmarks[i];
      const bool car = l.slot >= 0 && parked_[l.slot] == l.variant;
      const double vis = Visibility(l.traits, condition_, car);
      if (vis <= 0.0) continue;
      // Session-to-session variation (exposure, local wetness, what moved): a log-normal factor.
      Rng r(HashWords({seed_, i}));
      const double jitter = std::exp(0.25 * r.Normal());
      if (vis * jitter > l.traits.threshold) visibility_[i] = static_cast<float>(std::min(vis, 1.0));
    }
    for (const Wall& w : world.walls) {
      if (w.slot < 0 || parked_[w.slot] == w.variant) walls_.push_back(&w);
    }
    descriptor_ready_.assign(n, 0);
    descriptors_.resize(n);
    observed_.assign(n, 0);
  }

  SortieSummary Run(const std::filesystem::path& path, const SimulateOptions& options) {
    SortieSummary summary;
    summary.date = spec_.date;
    summary.time = spec_.time;
    summary.condition = condition_;
    summary.parked_cars = parked_cars_;
    summary.start_ns = spec_.start_ns;

    Rng rng(HashWords({seed_, 0x64726976ULL}));
    SmoothNoise speed_noise(rng, 60.0, 200.0);
    SmoothNoise lateral_noise(rng, 30.0, 120.0);
    const Trajectory traj = Drive(world_.route, sc_.vehicle, &speed_noise, &lateral_noise);
    io::McapWriterOptions mcap;
    mcap.compression = options.compression;
    mcap.sync_on_close = options.sync_files;
    io::RecordingWriter writer = io::RecordingWriter::Open(path, mcap);
    const std::string vehicle = sc_.vehicle.id;
    writer.Write(io::topics::kRig, MakeRigDescription(sc_, spec_.start_ns), "state");

    // Odometry errors of this traversal: wheel scale and a yaw-rate bias.
    const OdometryOptions& odo = sc_.odometry;
    const double scale = 1.0 + rng.Normal(0.0, odo.scale_error_std);
    const double yaw_bias = rng.Normal(0.0, odo.yaw_drift_std_deg_per_s) * kDeg;
    const auto odo_period_ns = static_cast<std::int64_t>(std::llround(1e9 / odo.rate_hz));
    const auto frame_period_ns = static_cast<std::int64_t>(std::llround(1e9 / sc_.camera.rate_hz));
    const double duration = traj.duration_s();
    const auto frames = static_cast<std::uint64_t>(std::floor(duration * sc_.camera.rate_hz)) + 1;
    std::int64_t next_odo_ns = spec_.start_ns;
    // GNSS and the reference trajectory draw from streams of their own, so that every other
    // topic is the same whatever their options.
    Rng gnss_rng(HashWords({seed_, 0x676e7373ULL}));
    const GnssModel gnss(sc_.gnss, duration, gnss_rng);
    const auto gnss_period_ns = static_cast<std::int64_t>(std::llround(1e9 / sc_.gnss.rate_hz));
    std::int64_t next_gnss_ns = spec_.start_ns;
    Rng reference_rng(HashWords({seed_, 0x72656665ULL}));
    const ReferenceModel reference(sc_.reference, reference_rng);
    geometry::Rigid3d previous_odo_pose = traj.Pose(0.0);
    Eigen::Vector2d previous_xy = previous_odo_pose.translation.head<2>();

    for (std::uint64_t k = 0; k < frames; ++k) {
      const std::int64_t stamp = spec_.start_ns + static_cast<std::int64_t>(k) * frame_period_ns;
      while (next_odo_ns <= stamp) {
        const double t = 1e-9 * static_cast<double>(next_odo_ns - spec_.start_ns);
        const geometry::Rigid3d pose = traj.Pose(t);
        if (next_odo_ns > spec_.start_ns) {
          writer.Write(io::topics::kWheelOdometry,
                       Odometry(previous_odo_pose, pose, next_odo_ns - odo_period_ns, next_odo_ns, scale,
                                yaw_bias, rng),
                       "stream");
        }
        previous_odo_pose = pose;
        next_odo_ns += odo_period_ns;
      }
      while (next_gnss_ns <= stamp) {
        const double t = 1e-9 * static_cast<double>(next_gnss_ns - spec_.start_ns);
        if (const auto position = gnss.Fix(t, traj.Pose(t).translation, gnss_rng)) {
          msg::PoseStamped fix;
          fix.header = {next_gnss_ns, "world"};
          fix.child_frame_id = std::string(msg::kGnssFrame);
          fix.pose.position = *position;
          writer.Write(io::topics::kGnssFix, fix, "stream");
        }
        next_gnss_ns += gnss_period_ns;
      }
      const double t_frame = 1e-9 * static_cast<double>(stamp - spec_.start_ns);
      const geometry::Rigid3d world_from_body = traj.Pose(t_frame);
      summary.length_m += (world_from_body.translation.head<2>() - previous_xy).norm();
      previous_xy = world_from_body.translation.head<2>();

      msg::PoseStamped gt;
      gt.header = {stamp, "world"};
      gt.child_frame_id = "body";
      gt.pose.position = world_from_body.translation;
      gt.pose.orientation = world_from_body.rotation;
      writer.Write(io::topics::kGroundTruthPose, gt, "stream");
      const geometry::Rigid3d reference_pose = reference.Pose(t_frame, world_from_body);
      msg::PoseStamped ref = gt;
      ref.pose.position = reference_pose.translation;
      ref.pose.orientation = reference_pose.rotation;
      writer.Write(io::topics::kReferencePose, ref, "stream");

      msg::FeatureFrame frame;
      msg::FeatureAssociations assoc;
      frame.header = assoc.header = {stamp, "body"};
      frame.vehicle_id = assoc.vehicle_id = vehicle;
      frame.frame_index = assoc.frame_index = k;
      Frame(world_from_body, k, &frame, &assoc, &summary);
      writer.Write(io::topics::kFeatures, frame, "stream");
      writer.Write(io::topics::kGroundTruthAssociations, assoc, "stream");
    }
    writer.Close();
    summary.end_ns = spec_.start_ns + static_cast<std::int64_t>(frames - 1) * frame_period_ns;
    summary.frame_count = frames;
    for (std::uint8_t o : observed_) summary.observed_landmarks += o;
    summary.bytes = std::filesystem::file_size(path);
    return summary;
  }

  const std::vector<std::uint8_t>& observed() const { return observed_; }

 private:
  msg::WheelOdometry Odometry(const geometry::Rigid3d& a, const geometry::Rigid3d& b, std::int64_t start,
                              std::int64_t end, double scale, double yaw_bias, Rng& rng) const {
    const OdometryOptions& o = sc_.odometry;
    const double dt = 1e-9 * static_cast<double>(end - start);
    const geometry::Rigid3d rel = a.Inverse() * b;
    const double distance = rel.translation.head<2>().norm();
    const double measured = distance * scale * (1.0 + rng.Normal(0.0, o.speed_noise_std));
    const double true_yaw = 2.0 * std::atan2(rel.rotation.z(), rel.rotation.w());
    const double yaw_noise = o.yaw_rate_noise_std_deg_per_s * kDeg * dt;
    const double yaw = true_yaw + yaw_bias * dt + rng.Normal(0.0, yaw_noise);
    // Planar motion on an arc: the chord points along half the heading change.
    msg::WheelOdometry m;
    m.header = {end, "body"};
    m.vehicle_id = sc_.vehicle.id;
    m.start_stamp_ns = start;
    m.previous_from_current.position = {measured * std::cos(0.5 * yaw), measured * std::sin(0.5 * yaw), 0.0};
    m.previous_from_current.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
    m.linear_velocity = {measured / dt, 0.0, 0.0};
    m.angular_velocity = {0.0, 0.0, yaw / dt};
    const double sd_xy = std::max(distance * o.speed_noise_std, 1e-4);
    const double sd_yaw = std::max(yaw_noise, 1e-6);
    m.covariance.diagonal() << sd_xy * sd_xy, sd_xy * sd_xy, 1e-8, 1e-8, 1e-8, sd_yaw * sd_yaw;
    return m;
  }

  const Descriptor& ConditionDescriptor(std::uint32_t id) {
    if (descriptor_ready_[id]) return descriptors_[id];
    Descriptor d = world_.descriptors[id];
    double bits[kNumAppearanceAxes];
    DriftBits(world_.landmarks[id].traits.kind, bits);
    for (int axis = 0; axis < kNumAppearanceAxes; ++axis) {
      const int n = static_cast<int>(std::lround(bits[axis] * axes_[axis]));
      if (n == 0) continue;
      // The landmark's own order of bits along this axis, the same in every traversal: the first
      // n distinct draws of a stream seeded by (world, landmark or its prototype, axis).
      Rng r(HashWords({world_.seed, 0x6178ULL, world_.landmarks[id].DriftKey(id), static_cast<std::uint64_t>(axis)}));
      FlipDistinctBits(n, r, &d);
    }
    descriptors_[id] = d;
    descriptor_ready_[id] = 1;
    return descriptors_[id];
  }

  void Frame(const geometry::Rigid3d& world_from_body, std::uint64_t k, msg::FeatureFrame* frame,
             msg::FeatureAssociations* assoc, SortieSummary* summary) {
    const CameraOptions& co = sc_.camera;
    const Condition& c = condition_;
    const double darkness = 1.0 - c.daylight;
    const double range = co.max_range_m;
    const Eigen::Vector2d eye = world_from_body.translation.head<2>();
    occlusion_.Build(eye, range, walls_);
    std::array<geometry::Rigid3d, 4> camera_from_world;
    std::array<Eigen::Vector3d, 4> camera_in_world;
    for (size_t ci = 0; ci < rig_.size(); ++ci) {
      const geometry::Rigid3d world_from_camera = world_from_body * rig_.at(ci).body_from_camera;
      camera_from_world[ci] = world_from_camera.Inverse();
      camera_in_world[ci] = world_from_camera.translation;
    }
    for (auto& v : candidates_) v.clear();
    Rng rng(HashWords({seed_, 0x6672616dULL, k}));
    const double sigma_px = co.pixel_noise_px * (1.0 + darkness);
    const double range_sigma = 0.5 * range;
    const double dark_range_sigma = range_sigma * (0.45 + 0.55 * c.daylight);

    grid_.ForNear(eye, range, [&](std::uint32_t id, double d2) {
      const float vis = visibility_[id];
      if (vis <= 0.0f) return;
      const Landmark& l = world_.landmarks[id];
      const double dist = std::sqrt(d2);
      // In the dark only bright or close texture reaches the detector threshold.
      const double sigma = l.traits.kind == LandmarkKind::kNightLight ? range_sigma : dark_range_sigma;
      const double attenuation = std::exp(-0.5 * d2 / (sigma * sigma) - dist / c.visibility_m);
      const double p_base = 0.9 * (0.4 + 0.6 * vis) * attenuation;
      // One hash per landmark and frame decides detection in each camera (4 x 16 bits).
      const std::uint64_t h = HashWords({seed_, id, k});
      const std::uint64_t lanes = std::min({h >> 48, (h >> 32) & 0xFFFF, (h >> 16) & 0xFFFF, h & 0xFFFF});
      if (static_cast<double>(lanes) / 65536.0 > p_base) return;  // detected in no camera
      const Eigen::Vector3d p = l.position.cast<double>();
      bool occlusion_checked = false;
      for (size_t ci = 0; ci < rig_.size(); ++ci) {
        const double u = static_cast<double>((h >> (48 - 16 * ci)) & 0xFFFF) / 65536.0;
        if (u > p_base) continue;
        const Eigen::Vector3d pc = camera_from_world[ci] * p;
        const geometry::Projection proj = rig_.at(ci).camera.Project(pc);
        if (!proj.valid()) continue;
        double facing = 1.0;
        if (l.normal.squaredNorm() > 0.0f) {
          const Eigen::Vector3d view = (camera_in_world[ci] - p).normalized();
          facing = l.normal.cast<double>().dot(view);
          const double min_facing = l.normal.z() > 0.5f ? 0.04 : 0.15;  // ground seen at grazing angles
          if (facing < min_facing) continue;
        }
        if (u > p_base * std::sqrt(facing)) continue;
        if (!occlusion_checked) {
          if (occlusion_.Occluded(p)) return;
          occlusion_checked = true;
        }
        Candidate cand;
        cand.response = static_cast<float>(l.strength * vis * attenuation * std::sqrt(facing) *
                                           std::exp(0.2 * rng.Normal()));
        // Pixel noise, size and angle are drawn after the selection, for the kept keypoints only.
        cand.x = static_cast<float>(proj.pixel.x());
        cand.y = static_cast<float>(proj.pixel.y());
        cand.landmark = id;
        cand.distance = pc.norm();
        candidates_[ci].push_back(cand);
      }
    });

    const double clutter_mean = co.clutter_per_image * (1.0 + 0.8 * darkness + 0.5 * c.wetness);
    for (size_t ci = 0; ci < rig_.size(); ++ci) {
      std::vector<Candidate>& cands = candidates_[ci];
      const int clutter = static_cast<int>(std::lround(clutter_mean * rng.Uniform(0.8, 1.2)));
      for (int i = 0; i < clutter; ++i) {
        Candidate cand;
        cand.response = static_cast<float>(0.3 * std::exp(0.5 * rng.Normal()));
        cand.x = static_cast<float>(rng.Uniform(0.0, co.width - 1.0));
        cand.y = static_cast<float>(rng.Uniform(0.0, co.height - 1.0));
        cand.size = static_cast<float>(rng.Uniform(6.0, 40.0));
        cand.angle = static_cast<float>(rng.Uniform(0.0, 360.0));
        cand.landmark = -1;
        cand.distance = 0.0;
        cands.push_back(cand);
      }
      // The detector keeps the strongest responses (ties by landmark, then position).
      const auto stronger = [](const Candidate& a, const Candidate& b) {
        if (a.response != b.response) return a.response > b.response;
        if (a.landmark != b.landmark) return a.landmark < b.landmark;
        return a.x < b.x;
      };
      const size_t keep = std::min(cands.size(), static_cast<size_t>(co.max_keypoints));
      std::partial_sort(cands.begin(), cands.begin() + keep, cands.end(), stronger);
      cands.resize(keep);

      msg::CameraFeatures f;
      msg::CameraAssociations a;
      f.camera_index = a.camera_index = static_cast<std::uint32_t>(ci);
      f.descriptor_bytes = kDescriptorBytes;
      f.x.reserve(keep);
      f.y.reserve(keep);
      f.size.reserve(keep);
      f.angle.reserve(keep);
      f.response.reserve(keep);
      f.descriptors.reserve(keep * kDescriptorBytes);
      a.landmark_ids.reserve(keep);
      const geometry::Camera& camera = rig_.at(ci).camera;
      for (size_t i = 0; i < keep; ++i) {
        Candidate& cand = cands[i];
        if (cand.landmark >= 0) {
          cand.x += static_cast<float>(rng.Normal(0.0, sigma_px));
          cand.y += static_cast<float>(rng.Normal(0.0, sigma_px));
          // A keypoint the noise pushed off the image is lost, as a detector would lose it.
          if (!camera.IsInImage(Eigen::Vector2d(cand.x, cand.y))) continue;
          cand.size = static_cast<float>(std::clamp(120.0 / std::max(cand.distance, 0.5), 6.0, 64.0));
          cand.angle = static_cast<float>(
              std::fmod(UnitFromBits(Mix64(static_cast<std::uint64_t>(cand.landmark))) * 360.0 +
                            rng.Normal(0.0, 4.0) + 360.0, 360.0));
        }
        f.x.push_back(cand.x);
        f.y.push_back(cand.y);
        f.size.push_back(cand.size);
        f.angle.push_back(cand.angle);
        f.response.push_back(cand.response);
        a.landmark_ids.push_back(cand.landmark);
        Descriptor d;
        if (cand.landmark >= 0) {
          const auto id = static_cast<std::uint32_t>(cand.landmark);
          d = ConditionDescriptor(id);
          // Observation noise: more in the dark and far away.
          const double p = co.descriptor_noise * (1.0 + 1.5 * darkness) * (1.0 + cand.distance / range);
          const double mean = 512.0 * p;
          const int flips = std::max(0, static_cast<int>(std::lround(mean + std::sqrt(mean * (1.0 - p)) * rng.Normal())));
          for (int b = 0; b < flips; ++b) FlipBit(&d, rng.Below(512));
          observed_[id] = 1;
          ++summary->landmark_keypoints;
        } else {
          d = RandomDescriptor(rng);
        }
        f.descriptors.insert(f.descriptors.end(), d.begin(), d.end());
      }
      summary->keypoints += f.count();
      frame->cameras.push_back(std::move(f));
      assoc->cameras.push_back(std::move(a));
    }
  }

  const Scenario& sc_;
  const World& world_;
  const Grid& grid_;
  const geometry::CameraRig& rig_;
  const TraversalSpec& spec_;
  std::uint64_t seed_;
  Condition condition_;
  double axes_[kNumAppearanceAxes];
  std::vector<int> parked_;
  std::uint64_t parked_cars_ = 0;
  std::vector<float> visibility_;
  std::vector<const Wall*> walls_;
  std::vector<std::uint8_t> descriptor_ready_;
  std::vector<Descriptor> descriptors_;
  std::vector<std::uint8_t> observed_;
  OcclusionBuffer occlusion_;
  std::array<std::vector<Candidate>, 4> candidates_;
};

// ---- files --------------------------------------------------------------------------------

void WriteAtomically(const std::filesystem::path& path, const std::string& text) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw Error("cannot create " + tmp.string());
    out << text;
    out.flush();
    if (!out) throw Error("cannot write " + tmp.string());
  }
  std::filesystem::rename(tmp, path);
}

nlohmann::json ConditionJson(const Condition& c) {
  return {{"weather", std::string(WeatherName(c.weather))},
          {"day_of_year", c.day_of_year},
          {"hour", c.hour},
          {"sun_elevation_deg", c.sun_elevation_deg},
          {"sun_azimuth_deg", c.sun_azimuth_deg},
          {"daylight", c.daylight},
          {"sunlight", c.sunlight},
          {"foliage", c.foliage},
          {"snow_cover", c.snow_cover},
          {"wetness", c.wetness},
          {"visibility_m", c.visibility_m >= 1e8 ? nlohmann::json(nullptr) : nlohmann::json(c.visibility_m)}};
}

std::string SortieName(int index, const TraversalSpec& spec) {
  char name[64];
  std::snprintf(name, sizeof(name), "sortie_%02d_%sT%c%c-%c%c.mcap", index, spec.date.c_str(), spec.time[0],
                spec.time[1], spec.time[3], spec.time[4]);
  return name;
}

}  // namespace

bool SimulateOptions::Check(std::string* why) const {
  if (compression != io::McapCompression::kNone && compression != io::McapCompression::kLz4 &&
      compression != io::McapCompression::kZstd) {
    if (why != nullptr) *why = "compression is not one of none, lz4, zstd";
    return false;
  }
  return true;
}

geometry::CameraRig MakeRig(const CameraOptions& o) {
  geometry::CameraRig rig;
  for (const Mount& m : kMounts) {
    rig.Add(m.name,
            geometry::Camera::Equidistant(o.width, o.height, o.focal_px, o.focal_px, 0.5 * (o.width - 1),
                                          0.5 * (o.height - 1), o.distortion[0], o.distortion[1],
                                          o.distortion[2], o.distortion[3]),
            BodyFromCamera(m));
  }
  return rig;
}

geometry::CameraRig TrueRig(const Scenario& sc, std::uint64_t seed) {
  const geometry::CameraRig nominal = MakeRig(sc.camera);
  std::uint64_t vehicle = 0xcbf29ce484222325ULL;  // FNV-1a of the id: the same on every platform
  for (const char ch : sc.vehicle.id) vehicle = (vehicle ^ static_cast<unsigned char>(ch)) * 0x100000001b3ULL;
  geometry::CameraRig rig;
  for (size_t ci = 0; ci < nominal.size(); ++ci) {
    const geometry::RigCamera& c = nominal.at(ci);
    Rng rng(HashWords({seed, 0x63616c6962ULL, vehicle, static_cast<std::uint64_t>(ci)}));
    const double mm = sc.camera.calibration_error_mm * 1e-3;
    const double rad = sc.camera.calibration_error_deg * kDeg;
    const Eigen::Vector3d dt(rng.Normal(0.0, mm), rng.Normal(0.0, mm), rng.Normal(0.0, mm));
    const Eigen::Vector3d dw(rng.Normal(0.0, rad), rng.Normal(0.0, rad), rng.Normal(0.0, rad));
    const Eigen::Quaterniond dq = dw.norm() > 0.0 ? Eigen::Quaterniond(Eigen::AngleAxisd(dw.norm(), dw.normalized()))
                                                  : Eigen::Quaterniond::Identity();
    // body_from_true_camera = body_from_recorded_camera * (dq, dt): the error in the camera's frame.
    rig.Add(c.name, c.camera, c.body_from_camera * geometry::Rigid3d(dq, dt));
  }
  return rig;
}

msg::RigDescription MakeRigDescription(const Scenario& sc, std::int64_t stamp_ns) {
  const geometry::CameraRig rig = MakeRig(sc.camera);
  msg::RigDescription d;
  d.header = {stamp_ns, "body"};
  d.vehicle_id = sc.vehicle.id;
  d.rig_name = "sim-4x-fisheye";
  for (const geometry::RigCamera& c : rig) {
    msg::CameraDescription cd;
    const geometry::CameraParameters& p = c.camera.parameters();
    cd.name = c.name;
    cd.model = msg::CameraModel::kEquidistant;
    cd.width = static_cast<std::uint32_t>(p.width);
    cd.height = static_cast<std::uint32_t>(p.height);
    cd.intrinsics = {p.fx, p.fy, p.cx, p.cy};
    cd.distortion.assign(p.distortion.begin(), p.distortion.end());
    cd.body_from_camera.position = c.body_from_camera.translation;
    cd.body_from_camera.orientation = c.body_from_camera.rotation;
    cd.rate_hz = sc.camera.rate_hz;
    d.cameras.push_back(cd);
  }
  return d;
}

SimulationSummary Simulate(const Scenario& scenario, std::uint64_t seed, const std::filesystem::path& out_dir,
                           const SimulateOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError("simulate options: " + why);
  std::filesystem::create_directories(out_dir);
  const std::filesystem::path manifest_path = out_dir / "manifest.json";
  // Whatever was there is no longer complete once we start writing.
  std::filesystem::remove(manifest_path);

  const World world = GenerateWorld(scenario, seed);
  const Grid grid(world);
  const geometry::CameraRig rig = TrueRig(scenario, seed);

  SimulationSummary summary;
  summary.scenario = scenario.name;
  summary.seed = seed;
  summary.route_length_m = world.route.length();
  summary.landmark_count = world.landmarks.size();
  summary.landmarks_by_kind = world.CountByKind();

  // Progress counts traversals: their frame counts are known only after driving them.
  Progress progress("simulate " + scenario.name + " (sorties)", scenario.traversals.size(), options.show_progress);
  std::vector<std::uint8_t> observed_any(world.landmarks.size(), 0);
  for (size_t t = 0; t < scenario.traversals.size(); ++t) {
    TraversalSimulator sim(scenario, world, grid, rig, seed, static_cast<int>(t));
    const std::string name = SortieName(static_cast<int>(t), scenario.traversals[t]);
    SortieSummary s = sim.Run(out_dir / name, options);
    progress.Advance();
    s.file = name;
    for (size_t i = 0; i < observed_any.size(); ++i) observed_any[i] |= sim.observed()[i];
    summary.bytes += s.bytes;
    summary.sorties.push_back(std::move(s));
  }
  progress.Finish();
  for (std::uint8_t o : observed_any) summary.observed_landmarks += o;

  // World ground truth: the route and structure (world.json) and every landmark (landmarks.csv).
  std::string csv = "id,kind,x,y,z\n";
  csv.reserve(world.landmarks.size() * 40);
  char line[128];
  for (size_t i = 0; i < world.landmarks.size(); ++i) {
    const Landmark& l = world.landmarks[i];
    std::snprintf(line, sizeof(line), "%zu,%s,%.3f,%.3f,%.3f\n", i,
                  std::string(LandmarkKindName(l.traits.kind)).c_str(), l.position.x(), l.position.y(),
                  l.position.z());
    csv += line;
  }
  WriteAtomically(out_dir / "landmarks.csv", csv);
  nlohmann::json wj;
  wj["route"] = nlohmann::json::array();
  for (const Eigen::Vector2d& p : world.route.points()) wj["route"].push_back({p.x(), p.y()});
  wj["walls"] = nlohmann::json::array();
  for (const Wall& w : world.walls) {
    if (w.slot < 0) wj["walls"].push_back({w.a.x(), w.a.y(), w.b.x(), w.b.y(), w.height});
  }
  wj["parking_slots"] = nlohmann::json::array();
  for (const ParkingSlot& p : world.slots) wj["parking_slots"].push_back({p.center.x(), p.center.y(), p.heading});
  wj["street_lights"] = nlohmann::json::array();
  for (const Eigen::Vector3d& p : world.street_lights) wj["street_lights"].push_back({p.x(), p.y(), p.z()});
  const std::string world_text = wj.dump();
  WriteAtomically(out_dir / "world.json", world_text);
  summary.bytes += csv.size() + world_text.size();

  nlohmann::json m;
  m["scenario"] = scenario.name;
  m["description"] = scenario.description;
  m["seed"] = seed;
  m["vehicle_id"] = scenario.vehicle.id;
  m["route_length_m"] = summary.route_length_m;
  m["world"] = {{"file", "world.json"}, {"landmarks_file", "landmarks.csv"}, {"landmarks", summary.landmark_count},
                {"observed_landmarks", summary.observed_landmarks}};
  for (int k = 0; k < kNumLandmarkKinds; ++k) {
    m["world"]["landmarks_by_kind"][std::string(LandmarkKindName(static_cast<LandmarkKind>(k)))] =
        summary.landmarks_by_kind[k];
  }
  m["topics"] = {{"rig", io::topics::kRig},
                 {"features", io::topics::kFeatures},
                 {"wheel_odometry", io::topics::kWheelOdometry},
                 {"ground_truth_pose", io::topics::kGroundTruthPose},
                 {"gnss_fix", io::topics::kGnssFix},
                 {"reference_pose", io::topics::kReferencePose},
                 {"ground_truth_associations", io::topics::kGroundTruthAssociations}};
  m["sorties"] = nlohmann::json::array();
  for (const SortieSummary& s : summary.sorties) {
    m["sorties"].push_back({{"file", s.file},
                            {"date", s.date},
                            {"time", s.time},
                            {"start_stamp_ns", s.start_ns},
                            {"end_stamp_ns", s.end_ns},
                            {"condition", ConditionJson(s.condition)},
                            {"length_m", s.length_m},
                            {"frame_count", s.frame_count},
                            {"keypoints", s.keypoints},
                            {"landmark_keypoints", s.landmark_keypoints},
                            {"observed_landmarks", s.observed_landmarks},
                            {"parked_cars", s.parked_cars},
                            {"bytes", s.bytes}});
  }
  const std::string manifest = m.dump(2) + "\n";
  WriteAtomically(manifest_path, manifest);
  summary.bytes += manifest.size();
  return summary;
}

}  // namespace perennial::sim
