#pragma once
// A simulated world: the route, the structure along it and its 3D landmarks, generated
// deterministically from a scenario and a seed. World frame: x east, y north, z up, ground z = 0.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "perennial/sim/appearance.h"
#include "perennial/sim/random.h"
#include "perennial/sim/scenario.h"

namespace perennial::sim {

inline constexpr int kDescriptorBytes = 64;  // 512-bit binary descriptors
using Descriptor = std::array<std::uint8_t, kDescriptorBytes>;

// A descriptor of independent fair bits: eight bytes per draw of `rng`, low byte first.
inline Descriptor RandomDescriptor(Rng& rng) {
  Descriptor d;
  for (int i = 0; i < kDescriptorBytes; i += 8) {
    const std::uint64_t bits = rng.Next();
    for (int k = 0; k < 8; ++k) d[i + k] = static_cast<std::uint8_t>(bits >> (8 * k));
  }
  return d;
}

inline void FlipBit(Descriptor* d, unsigned bit) { (*d)[bit >> 3] ^= static_cast<std::uint8_t>(1u << (bit & 7)); }

// Flips the first `n` distinct bits `rng` draws: the stream's own order of bits, so the same
// stream flips nested sets for growing n.
inline void FlipDistinctBits(int n, Rng& rng, Descriptor* d) {
  std::uint64_t used[kDescriptorBytes / 8] = {};
  for (int flipped = 0; flipped < n;) {
    const unsigned bit = rng.Below(8 * kDescriptorBytes);
    if (used[bit >> 6] >> (bit & 63) & 1) continue;
    used[bit >> 6] |= 1ULL << (bit & 63);
    FlipBit(d, bit);
    ++flipped;
  }
}

// The smoothed route and its arc length, sampled densely enough (<= 0.5 m) for linear
// interpolation to stay within millimetres of the smooth curve.
class Route {
 public:
  Route() = default;
  // Waypoints with each corner rounded by a quadratic Bézier fillet whose tangent length is that
  // of a circular arc of corner_radius_m (shortened to fit short segments).
  Route(const std::vector<std::array<double, 2>>& waypoints, bool loop, double corner_radius_m);

  double length() const { return arc_.empty() ? 0.0 : arc_.back(); }
  // Position, unit tangent and unit left normal at arc length s (clamped to [0, length]).
  Eigen::Vector2d Position(double s) const;
  Eigen::Vector2d Tangent(double s) const;
  Eigen::Vector2d Left(double s) const;
  // Signed curvature (1/m, positive turning left) around s, from the tangent over +-2 m.
  double Curvature(double s) const;
  // Smallest distance from `p` to the route.
  double DistanceTo(const Eigen::Vector2d& p) const;
  const std::vector<Eigen::Vector2d>& points() const { return points_; }

 private:
  size_t Segment(double s, double* t) const;
  std::vector<Eigen::Vector2d> points_;
  std::vector<double> arc_;
};

struct Landmark {
  Eigen::Vector3f position;
  // Outward surface normal; zero for landmarks seen from every side (vegetation, poles).
  Eigen::Vector3f normal;
  AppearanceTraits traits;
  float strength = 1.0f;  // detector response scale (texture contrast)
  std::int32_t slot = -1;  // parked cars: the slot and the car variant it belongs to
  std::int32_t variant = -1;
  // The repeated structure it belongs to (AliasingOptions): a façade block, a car model, the lines
  // (kLinesGroup), the poles (kPolesGroup); -1 for none.
  std::int32_t alias_group = -1;
  // Its group's prototype when it is aliased (its descriptor is the prototype with bits of its
  // own, and it drifts with the conditions as its siblings do); -1 otherwise.
  std::int32_t prototype = -1;
  bool aliased() const { return prototype >= 0; }
  // What seeds the landmark's appearance drift (the bits each condition axis flips): its own id,
  // or its group and prototype when aliased, since repeated structure changes alike under one light.
  std::uint64_t DriftKey(std::uint64_t id) const {
    return aliased() ? (1ULL << 62) | (static_cast<std::uint64_t>(alias_group) << 20) | static_cast<std::uint64_t>(prototype)
                     : id;
  }
};

// Groups of AliasingOptions with fixed ids; blocks and car models are numbered from kFirstGroup.
inline constexpr std::int32_t kLinesGroup = 0;
inline constexpr std::int32_t kPolesGroup = 1;
inline constexpr std::int32_t kFirstGroup = 2;

// A vertical wall (façade or car side) that hides what lies behind it, up to `height`.
struct Wall {
  Eigen::Vector2f a;
  Eigen::Vector2f b;
  float height = 0.0f;
  std::int32_t slot = -1;  // car walls exist only while their car is parked
  std::int32_t variant = -1;
};

struct ParkingSlot {
  Eigen::Vector2d center;
  double heading = 0.0;  // of a parked car's long axis
};

struct World {
  Route route;
  std::vector<Landmark> landmarks;  // id = index
  std::vector<Descriptor> descriptors;  // the stable descriptor of each landmark
  std::vector<Wall> walls;
  std::vector<ParkingSlot> slots;
  std::vector<Eigen::Vector3d> street_lights;
  int car_variants = 0;
  double mean_stay_h = 1.0;
  double occupancy = 0.0;
  std::uint64_t seed = 0;

  std::array<std::uint64_t, kNumLandmarkKinds> CountByKind() const;
  // The car variant parked in `slot` at `stamp_ns`, or -1 when the slot is empty.
  int ParkedVariant(int slot, std::int64_t stamp_ns) const;
};

// Deterministic in (scenario.world, seed). Throws InputError when the route is degenerate
// (shorter than 10 m).
World GenerateWorld(const Scenario& scenario, std::uint64_t seed);

}  // namespace perennial::sim
