#include "perennial/map/synthetic.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "perennial/common/error.h"

namespace perennial::map {
namespace {

// Counter-based randomness: every draw is a hash of (seed, record, purpose), so a session can be
// generated alone and in any order with the same result.
uint64_t Mix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
uint64_t Hash(uint64_t seed, uint64_t a, uint64_t b) { return Mix(Mix(Mix(seed) ^ a) ^ b); }
double Uniform(uint64_t seed, uint64_t a, uint64_t b) {
  return static_cast<double>(Hash(seed, a, b) >> 11) * 0x1.0p-53;
}
double Normal(uint64_t seed, uint64_t a, uint64_t b) {
  const double u1 = std::max(Uniform(seed, a, b), 1e-300);
  const double u2 = Uniform(seed, a, b ^ 0x5555);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

enum Purpose : uint64_t {
  kCurvature = 1,
  kAlong,
  kLateral,
  kSide,
  kHeight,
  kCreator,
  kReobserve,
  kReobserver,
  kObservationCount,
  kPick,
  kDescriptor,
  kMark = 1000,
  kMarkCount = 2000,
};

constexpr double kCameraHeightM = 1.5;
constexpr double kFocalPx = 320.0;  // 640x400 images, 90 degree horizontal field of view
constexpr double kImageWidth = 640.0;
constexpr double kImageHeight = 400.0;
constexpr int64_t kSessionGapNs = int64_t{3} * 3600 * 1000000000;  // sessions hours apart
constexpr int64_t kVertexPeriodNs = 100000000;                     // 10 Hz keyframes
constexpr int kObservationWindow = 15;  // vertices on each side that may see a landmark

}  // namespace

bool SyntheticMapOptions::Check(std::string* why) const {
  const auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (num_rich_sessions == 0) return fail("num_rich_sessions must be >= 1");
  if (num_vertices < num_rich_sessions) return fail("num_vertices must be >= num_rich_sessions");
  if (!(mean_observations_per_landmark >= 1.0)) {
    return fail("mean_observations_per_landmark must be >= 1");
  }
  if (!(vertex_spacing_m > 0.0)) return fail("vertex_spacing_m must be > 0");
  if (!(max_landmark_distance_m > 2.0)) return fail("max_landmark_distance_m must be > 2");
  if (!(reobserve_fraction >= 0.0 && reobserve_fraction <= 1.0)) {
    return fail("reobserve_fraction must be in [0, 1]");
  }
  if (!(mark_fraction >= 0.0 && mark_fraction <= 1.0))
    return fail("mark_fraction must be in [0, 1]");
  if (descriptor_bytes == 0) return fail("descriptor_bytes must be >= 1");
  if (num_cameras == 0) return fail("num_cameras must be >= 1");
  return true;
}

SyntheticMapGenerator::SyntheticMapGenerator(const SyntheticMapOptions& options)
    : options_(options) {
  std::string why;
  if (!options_.Check(&why)) throw InputError("SyntheticMapOptions: " + why);
  const uint64_t seed = options_.seed;
  const double length = VerticesInSession(0) * options_.vertex_spacing_m + 1.0;
  const auto samples = static_cast<size_t>(std::ceil(length)) + 1;
  // A gently winding road: curvature follows a bounded random walk (radius >= 50 m).
  double heading = 0.0;
  double curvature = 0.0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < samples; ++i) {
    route_.push_back(p);
    heading_.push_back(heading);
    curvature = std::clamp(curvature + 0.002 * (Uniform(seed, i, kCurvature) - 0.5), -0.02, 0.02);
    heading += curvature;
    p += Eigen::Vector3d(std::cos(heading), std::sin(heading), 0.0);
  }
  const uint32_t k_sessions = options_.num_rich_sessions;
  world_.resize(options_.num_landmarks);
  for (uint32_t i = 0; i < options_.num_landmarks; ++i) {
    WorldLandmark& l = world_[i];
    l.s = Uniform(seed, i, kAlong) * (length - 1.0);
    const double side = Uniform(seed, i, kSide) < 0.5 ? -1.0 : 1.0;
    // Nothing stands on the road itself: at least 2 m off the centre line.
    l.lateral =
        side * (2.0 + Uniform(seed, i, kLateral) * (options_.max_landmark_distance_m - 2.0));
    l.height = 8.0 * Uniform(seed, i, kHeight);
    l.creator =
        std::min(k_sessions - 1, static_cast<uint32_t>(Uniform(seed, i, kCreator) * k_sessions));
    l.reobserver = kNone;
    if (l.creator + 1 < k_sessions && Uniform(seed, i, kReobserve) < options_.reobserve_fraction) {
      const uint32_t later = k_sessions - 1 - l.creator;
      l.reobserver =
          l.creator + 1 +
          std::min(later - 1, static_cast<uint32_t>(Uniform(seed, i, kReobserver) * later));
    }
    const double mean = options_.mean_observations_per_landmark;
    l.observations = static_cast<uint32_t>(
        std::max(1.0, std::round(mean + std::sqrt(mean) * Normal(seed, i, kObservationCount))));
  }
  landmark_id_.assign(world_.size(), -1);
  committed_.assign(k_sessions, false);
}

uint32_t SyntheticMapGenerator::VerticesInSession(uint32_t k) const {
  const uint32_t base = options_.num_vertices / options_.num_rich_sessions;
  return base + (k < options_.num_vertices % options_.num_rich_sessions ? 1 : 0);
}

double SyntheticMapGenerator::route_length_m() const {
  return static_cast<double>(route_.size() - 1);
}

Eigen::Vector3d SyntheticMapGenerator::RoutePoint(double s) const {
  s = std::clamp(s, 0.0, route_length_m());
  const auto i = std::min(static_cast<size_t>(s), route_.size() - 2);
  const double t = s - static_cast<double>(i);
  return (1.0 - t) * route_[i] + t * route_[i + 1];
}

Eigen::Vector3d SyntheticMapGenerator::LandmarkPosition(const WorldLandmark& l) const {
  const auto i = std::min(static_cast<size_t>(l.s), heading_.size() - 1);
  const double h = heading_[i];
  const Eigen::Vector3d normal(-std::sin(h), std::cos(h), 0.0);
  return RoutePoint(l.s) + l.lateral * normal + Eigen::Vector3d(0.0, 0.0, l.height);
}

RichSessionInput SyntheticMapGenerator::RichSession(uint32_t k) const {
  if (k >= options_.num_rich_sessions) {
    throw InputError("synthetic rich session " + std::to_string(k) + " does not exist");
  }
  const uint64_t seed = options_.seed;
  const uint32_t num_vertices = VerticesInSession(k);
  const uint32_t cameras = options_.num_cameras;
  RichSessionInput in;
  in.session.name = "synthetic rich " + std::to_string(k);
  in.session.start_ns = static_cast<int64_t>(k) * kSessionGapNs;
  in.session.end_ns =
      in.session.start_ns + static_cast<int64_t>(num_vertices - 1) * kVertexPeriodNs;
  in.session.conditions = {{"source", "synthetic"}, {"lane", std::to_string(k % 3)}};
  in.session.decision = R"({"reason": "synthetic"})";
  // Each session drives its own lane: 1.5 m apart.
  const double lane = (static_cast<double>(k % 3) - 1.0) * 1.5;
  std::vector<Eigen::Isometry3d> body_from_map(num_vertices);
  for (uint32_t i = 0; i < num_vertices; ++i) {
    const double s = i * options_.vertex_spacing_m;
    const double h = heading_[std::min(static_cast<size_t>(s), heading_.size() - 1)];
    NewVertex v;
    v.stamp_ns = in.session.start_ns + static_cast<int64_t>(i) * kVertexPeriodNs;
    v.map_from_body.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(h, Eigen::Vector3d::UnitZ()));
    v.map_from_body.translation =
        RoutePoint(s) + lane * Eigen::Vector3d(-std::sin(h), std::cos(h), 0.0);
    Eigen::Isometry3d map_from_body = Eigen::Isometry3d::Identity();
    map_from_body.linear() = v.map_from_body.rotation.toRotationMatrix();
    map_from_body.translation() = v.map_from_body.translation;
    body_from_map[i] = map_from_body.inverse();
    in.vertices.push_back(v);
  }
  std::vector<uint32_t> next_keypoint(static_cast<size_t>(num_vertices) * cameras, 0);
  const double sector = 2.0 * std::numbers::pi / cameras;
  std::vector<int> window;
  for (uint32_t w = 0; w < world_.size(); ++w) {
    const WorldLandmark& l = world_[w];
    const bool creates = l.creator == k;
    if (!creates && l.reobserver != k) continue;
    LandmarkRef ref = LandmarkRef::New(static_cast<uint32_t>(in.landmarks.size()));
    const Eigen::Vector3d position = LandmarkPosition(l);
    uint32_t count = l.observations;
    if (l.reobserver != kNone)
      count = creates ? std::max(1u, count - count / 3) : std::max(1u, count / 3);
    if (creates) {
      NewLandmark nl;
      nl.position_in_map = position;
      nl.descriptor_count = 1;
      nl.descriptors.resize(options_.descriptor_bytes);
      for (uint32_t b = 0; b < options_.descriptor_bytes; b += 8) {
        const uint64_t bits = Hash(seed, w, kDescriptor + (uint64_t{b} << 8));
        for (uint32_t j = 0; j < 8 && b + j < options_.descriptor_bytes; ++j) {
          nl.descriptors[b + j] = static_cast<uint8_t>(bits >> (8 * j));
        }
      }
      in.landmarks.push_back(std::move(nl));
    } else {
      if (!committed_[l.creator] || landmark_id_[w] < 0) {
        throw InvariantError("synthetic rich session " + std::to_string(k) +
                             " re-observes landmarks of session " + std::to_string(l.creator) +
                             ", which has not been committed");
      }
      ref = LandmarkRef::Existing(LandmarkId(landmark_id_[w]));
    }
    // Observed from `count` distinct vertices around the closest one (a partial shuffle).
    const int centre = std::clamp(static_cast<int>(std::lround(l.s / options_.vertex_spacing_m)), 0,
                                  static_cast<int>(num_vertices) - 1);
    window.clear();
    for (int i = std::max(0, centre - kObservationWindow);
         i <= std::min(static_cast<int>(num_vertices) - 1, centre + kObservationWindow); ++i) {
      window.push_back(i);
    }
    count = std::min<uint32_t>(count, static_cast<uint32_t>(window.size()));
    for (uint32_t j = 0; j < count; ++j) {
      const auto pick = j + static_cast<uint32_t>(
                                Hash(seed, w, kPick + (uint64_t{k} << 8) + (uint64_t{j} << 16)) %
                                (window.size() - j));
      std::swap(window[j], window[pick]);
      const auto vi = static_cast<uint32_t>(window[j]);
      const Eigen::Vector3d in_body = body_from_map[vi] * position;
      const double bearing = std::atan2(in_body.y(), in_body.x());
      const auto camera = static_cast<uint32_t>(
          static_cast<int64_t>(std::floor((bearing + sector / 2.0) / sector) + cameras) % cameras);
      const double relative = std::remainder(bearing - camera * sector, 2.0 * std::numbers::pi);
      const double depth = std::max(0.5, std::hypot(in_body.x(), in_body.y()) * std::cos(relative));
      NewObservation o;
      o.vertex = vi;
      o.camera = CameraIndex(static_cast<int32_t>(camera));
      o.keypoint = next_keypoint[static_cast<size_t>(vi) * cameras + camera]++;
      o.x = static_cast<float>(
          std::clamp(kImageWidth / 2 + kFocalPx * std::tan(relative), 0.0, kImageWidth - 1));
      o.y = static_cast<float>(
          std::clamp(kImageHeight / 2 - kFocalPx * (in_body.z() - kCameraHeightM) / depth, 0.0,
                     kImageHeight - 1));
      o.landmark = ref;
      in.observations.push_back(o);
    }
  }
  return in;
}

void SyntheticMapGenerator::Committed(uint32_t k, const RichSessionIds& ids) {
  if (k >= options_.num_rich_sessions) {
    throw InputError("synthetic rich session " + std::to_string(k) + " does not exist");
  }
  size_t next = 0;
  for (uint32_t w = 0; w < world_.size(); ++w) {
    if (world_[w].creator != k) continue;
    if (next >= ids.landmarks.size()) {
      throw InputError("synthetic rich session " + std::to_string(k) +
                       ": the committed ids hold fewer landmarks than the session created");
    }
    landmark_id_[w] = ids.landmarks[next++].value();
  }
  if (next != ids.landmarks.size()) {
    throw InputError("synthetic rich session " + std::to_string(k) +
                     ": the committed ids hold more landmarks than the session created");
  }
  committed_[k] = true;
}

ObservationSessionInput SyntheticMapGenerator::ObservationSession(uint32_t k) const {
  if (!std::all_of(committed_.begin(), committed_.end(), [](bool c) { return c; })) {
    throw InvariantError("synthetic observation sessions need every rich session committed first");
  }
  ObservationSessionInput in;
  const int64_t start = static_cast<int64_t>(options_.num_rich_sessions + k) * kSessionGapNs;
  in.session.name = "synthetic observation " + std::to_string(k);
  in.session.start_ns = start;
  in.session.end_ns = start + static_cast<int64_t>(route_length_m() * 1e8);
  in.session.conditions = {{"source", "synthetic"}};
  in.session.decision = R"({"reason": "synthetic"})";
  for (uint32_t w = 0; w < world_.size(); ++w) {
    if (Uniform(options_.seed, w, kMark + k) >= options_.mark_fraction) continue;
    in.marks.push_back({LandmarkId(landmark_id_[w]),
                        1 + static_cast<uint32_t>(Hash(options_.seed, w, kMarkCount + k) % 5)});
  }
  return in;
}

SyntheticMapCounts WriteSyntheticMap(const SyntheticMapOptions& options, MapStore* store,
                                     const WriteOptions& write_options) {
  SyntheticMapGenerator generator(options);
  SyntheticMapCounts counts;
  for (uint32_t k = 0; k < options.num_rich_sessions; ++k) {
    const RichSessionInput session = generator.RichSession(k);
    generator.Committed(k, store->AddRichSession(session, write_options));
    ++counts.sessions;
    counts.vertices += session.vertices.size();
    counts.landmarks += session.landmarks.size();
    counts.observations += session.observations.size();
  }
  for (uint32_t k = 0; k < options.num_observation_sessions; ++k) {
    const ObservationSessionInput session = generator.ObservationSession(k);
    store->AddObservationSession(session, write_options);
    ++counts.sessions;
    counts.marks += session.marks.size();
  }
  return counts;
}

Map SyntheticMapInMemory(const SyntheticMapOptions& o) {
  SyntheticMapGenerator gen(o);
  MapData data;
  int64_t next_session = 1;
  int64_t next_vertex = 1;
  int64_t next_landmark = 1;
  for (uint32_t k = 0; k < o.num_rich_sessions; ++k) {
    const RichSessionInput in = gen.RichSession(k);
    RichSessionIds ids;
    ids.session = SessionId(next_session++);
    data.sessions.push_back({ids.session, in.session.name, SessionKind::kRich,
                             in.session.start_ns, in.session.end_ns, in.session.conditions,
                             in.session.decision});
    for (const NewVertex& v : in.vertices) {
      ids.vertices.push_back(VertexId(next_vertex++));
      data.vertices.push_back({ids.vertices.back(), ids.session, v.stamp_ns, v.map_from_body});
    }
    for (const NewLandmark& l : in.landmarks) {
      ids.landmarks.push_back(LandmarkId(next_landmark++));
      Landmark ml;
      ml.id = ids.landmarks.back();
      ml.position_in_map = l.position_in_map;
      ml.descriptor_count = l.descriptor_count;
      ml.descriptors = l.descriptors;
      ml.created_by = ids.session;
      data.landmarks.push_back(std::move(ml));
    }
    for (const NewObservation& ob : in.observations) {
      Observation mo;
      mo.vertex = ids.vertices[ob.vertex];
      mo.landmark = ob.landmark.is_new() ? ids.landmarks[ob.landmark.new_index()]
                                         : ob.landmark.existing_id();
      mo.camera = ob.camera;
      mo.keypoint = ob.keypoint;
      mo.x = ob.x;
      mo.y = ob.y;
      ++data.landmarks[static_cast<size_t>(mo.landmark.value() - 1)].observation_count;
      data.observations.push_back(mo);
    }
    gen.Committed(k, ids);
  }
  for (uint32_t k = 0; k < o.num_observation_sessions; ++k) {
    const ObservationSessionInput in = gen.ObservationSession(k);
    const SessionId id(next_session++);
    data.sessions.push_back({id, in.session.name, SessionKind::kObservation,
                             in.session.start_ns, in.session.end_ns, in.session.conditions,
                             in.session.decision});
    for (const Mark& mk : in.marks) data.marks.push_back({mk.landmark, id, mk.count});
  }
  return Map(std::move(data));
}

}  // namespace perennial::map
