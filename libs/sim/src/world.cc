#include "perennial/sim/world.h"

#include <algorithm>
#include <cmath>

#include "perennial/common/error.h"
#include "perennial/sim/random.h"

namespace perennial::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::vector<double> Signs(Side side) {
  switch (side) {
    case Side::kLeft: return {1.0};
    case Side::kRight: return {-1.0};
    case Side::kBoth: return {1.0, -1.0};
  }
  return {};
}

// Number of landmarks for an expected count: the integer part plus a Bernoulli on the rest, so
// small areas still get their share on average.
int Count(double expected, Rng& rng) {
  const double whole = std::floor(expected);
  return static_cast<int>(whole) + (rng.Bernoulli(expected - whole) ? 1 : 0);
}

class Builder {
 public:
  Builder(const Scenario& scenario, std::uint64_t seed)
      : sc_(scenario), rng_(HashWords({seed, 0x776f726c64ULL})) {
    world_.seed = seed;
    world_.route = Route(sc_.world.route, sc_.world.loop, sc_.world.corner_radius_m);
  }

  World Build() {
    const WorldOptions& w = sc_.world;
    if (w.facades.enabled) Facades(w.facades);
    if (w.trees.enabled) Trees(w.trees);
    if (w.poles.enabled) Poles(w.poles);
    if (w.parking.enabled) Parking(w.parking);
    Ground(w.ground);
    LightAndDescriptors(w.poles.lit_radius_m);
    return std::move(world_);
  }

 private:
  Landmark& Add(LandmarkKind kind, const Eigen::Vector3d& p, const Eigen::Vector3d& normal) {
    Landmark l;
    l.position = p.cast<float>();
    l.normal = normal.cast<float>();
    l.traits.kind = kind;
    l.traits.threshold = static_cast<float>(rng_.Uniform());
    l.strength = static_cast<float>(std::exp(rng_.Normal(0.0, 0.35)));
    world_.landmarks.push_back(l);
    return world_.landmarks.back();
  }

  // True when every point of segment a-b keeps at least `clearance` from the route (so nothing
  // is built across another street or into a corner).
  bool Clear(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double clearance) const {
    const int n = std::max(2, static_cast<int>((b - a).norm() / 2.0) + 1);
    for (int i = 0; i <= n; ++i) {
      if (world_.route.DistanceTo(a + (b - a) * (double(i) / n)) < clearance) return false;
    }
    return true;
  }

  void Facades(const FacadeOptions& o) {
    const Route& r = world_.route;
    for (double sign : Signs(o.side)) {
      double s = rng_.Uniform(0.0, o.gap_m.max);
      while (s < r.length()) {
        const double length = rng_.Uniform(o.length_m.min, o.length_m.max);
        const double offset = rng_.Uniform(o.offset_m.min, o.offset_m.max);
        const double height = rng_.Uniform(o.height_m.min, o.height_m.max);
        const double end = std::min(s + length, r.length());
        const Eigen::Vector2d a = r.Position(s) + sign * offset * r.Left(s);
        const Eigen::Vector2d b = r.Position(end) + sign * offset * r.Left(end);
        if (end - s < 3.0 || !Clear(a, b, offset - 1.0)) {
          s += 3.0;  // a corner or a crossing street: try a little further on
          continue;
        }
        Block(a, b, height, r.Position(0.5 * (s + end)), o);
        s = end + rng_.Uniform(o.gap_m.min, o.gap_m.max);
      }
    }
  }

  void Block(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double height,
             const Eigen::Vector2d& street, const FacadeOptions& o) {
    const Eigen::Vector2d along = (b - a).normalized();
    Eigen::Vector2d normal(-along.y(), along.x());
    if (normal.dot(street - a) < 0.0) normal = -normal;
    const double depth = 12.0;
    world_.walls.push_back({a.cast<float>(), b.cast<float>(), static_cast<float>(height)});
    world_.walls.push_back({a.cast<float>(), (a - normal * depth).cast<float>(), static_cast<float>(height)});
    world_.walls.push_back({b.cast<float>(), (b - normal * depth).cast<float>(), static_cast<float>(height)});
    const double width = (b - a).norm();
    const Eigen::Vector3d n3(normal.x(), normal.y(), 0.0);
    const int count = Count(o.landmarks_per_m2 * width * height, rng_);
    const std::int32_t group = next_group_++;
    for (int i = 0; i < count; ++i) {
      const Eigen::Vector2d p = a + along * rng_.Uniform(0.0, width) + normal * rng_.Uniform(-0.05, 0.05);
      Landmark& l = Add(LandmarkKind::kFacade, {p.x(), p.y(), rng_.Uniform(0.2, height)}, n3);
      l.traits.lit = rng_.Bernoulli(o.lit_fraction);
      l.alias_group = group;
    }
    // Lit windows and signs: texture that exists only under artificial light, not by day.
    const int windows = Count(0.25 * o.lit_fraction * o.landmarks_per_m2 * width * height, rng_);
    for (int i = 0; i < windows; ++i) {
      const Eigen::Vector2d p = a + along * rng_.Uniform(0.0, width);
      Landmark& l = Add(LandmarkKind::kNightLight, {p.x(), p.y(), rng_.Uniform(0.5, height)}, n3);
      l.strength *= 1.5f;
    }
  }

  void Trees(const TreeOptions& o) {
    const Route& r = world_.route;
    for (double sign : Signs(o.side)) {
      for (double s = rng_.Uniform(0.0, o.spacing_m.max); s < r.length();
           s += rng_.Uniform(o.spacing_m.min, o.spacing_m.max)) {
        const double offset = rng_.Uniform(o.offset_m.min, o.offset_m.max);
        const Eigen::Vector2d base = r.Position(s) + sign * offset * r.Left(s);
        if (r.DistanceTo(base) < offset - 0.5) continue;
        const double radius = rng_.Uniform(o.crown_radius_m.min, o.crown_radius_m.max);
        const double crown_z = std::max(rng_.Uniform(o.crown_height_m.min, o.crown_height_m.max), radius + 1.0);
        const bool evergreen = rng_.Bernoulli(o.evergreen_fraction);
        const int count = Count(o.landmarks_per_tree, rng_);
        for (int i = 0; i < count; ++i) {
          if (rng_.Bernoulli(0.15)) {  // bark: stable all year
            const double angle = rng_.Uniform(0.0, 2.0 * kPi);
            const Eigen::Vector3d p(base.x() + 0.2 * std::cos(angle), base.y() + 0.2 * std::sin(angle),
                                    rng_.Uniform(0.3, crown_z - radius));
            Landmark& l = Add(LandmarkKind::kVegetation, p, Eigen::Vector3d::Zero());
            l.traits.evergreen = true;
            continue;
          }
          Eigen::Vector3d d(rng_.Normal(), rng_.Normal(), rng_.Normal());
          d /= std::max(d.norm(), 1e-9);
          const double rho = radius * (0.6 + 0.4 * rng_.Uniform());
          Landmark& l = Add(LandmarkKind::kVegetation,
                            Eigen::Vector3d(base.x(), base.y(), crown_z) + rho * d, Eigen::Vector3d::Zero());
          l.traits.evergreen = evergreen;
        }
      }
    }
  }

  void Poles(const PoleOptions& o) {
    const Route& r = world_.route;
    for (double sign : Signs(o.side)) {
      for (double s = rng_.Uniform(0.0, o.spacing_m.max); s < r.length();
           s += rng_.Uniform(o.spacing_m.min, o.spacing_m.max)) {
        const double offset = rng_.Uniform(o.offset_m.min, o.offset_m.max);
        const Eigen::Vector2d base = r.Position(s) + sign * offset * r.Left(s);
        if (r.DistanceTo(base) < offset - 0.5) continue;
        const bool light = rng_.Bernoulli(o.street_light_fraction);
        const double height = light ? o.light_height_m : 3.0;
        const int count = Count(o.landmarks_per_pole, rng_);
        for (int i = 0; i < count; ++i) {
          Add(LandmarkKind::kPole, {base.x(), base.y(), rng_.Uniform(0.3, height)}, Eigen::Vector3d::Zero())
              .alias_group = kPolesGroup;
        }
        if (!light) continue;
        world_.street_lights.emplace_back(base.x(), base.y(), height);
        // The lamp, and the pool of light it throws on the ground.
        for (int i = 0; i < 6; ++i) {
          Landmark& l = Add(LandmarkKind::kNightLight,
                            {base.x() + rng_.Normal(0.0, 0.2), base.y() + rng_.Normal(0.0, 0.2), height},
                            Eigen::Vector3d::Zero());
          l.strength *= 2.0f;
        }
        for (int i = 0; i < count; ++i) {
          const double angle = rng_.Uniform(0.0, 2.0 * kPi);
          const double rho = 3.0 * std::sqrt(rng_.Uniform());
          Add(LandmarkKind::kNightLight, {base.x() + rho * std::cos(angle), base.y() + rho * std::sin(angle), 0.0},
              Eigen::Vector3d::UnitZ());
        }
      }
    }
  }

  void Parking(const ParkingOptions& o) {
    const Route& r = world_.route;
    world_.car_variants = o.variants;
    car_models_group_ = next_group_;
    next_group_ += sc_.world.aliasing.car_models;
    world_.mean_stay_h = o.mean_stay_h;
    world_.occupancy = o.occupancy;
    const double pitch = o.perpendicular ? 2.6 : o.slot_length_m;
    for (double sign : Signs(o.side)) {
      for (int row = 0; row < o.rows; ++row) {
        const double offset = o.offset_m + row * o.row_spacing_m;
        for (double s = 0.5 * pitch; s < r.length(); s += pitch) {
          const Eigen::Vector2d center = r.Position(s) + sign * offset * r.Left(s);
          if (r.DistanceTo(center) < offset - 0.5) continue;
          bool taken = false;
          for (const ParkingSlot& other : world_.slots) taken |= (other.center - center).norm() < 0.9 * pitch;
          if (taken) continue;
          const Eigen::Vector2d t = r.Tangent(s);
          double heading = std::atan2(t.y(), t.x());
          if (o.perpendicular) heading += 0.5 * kPi;
          world_.slots.push_back({center, heading});
          Slot(static_cast<int>(world_.slots.size()) - 1, o, pitch);
        }
      }
    }
  }

  void Slot(int slot, const ParkingOptions& o, double pitch) {
    const ParkingSlot& ps = world_.slots[slot];
    const Eigen::Vector2d u(std::cos(ps.heading), std::sin(ps.heading));  // long axis
    const Eigen::Vector2d v(-u.y(), u.x());
    // Slot markings: the two lines that bound the slot across its long axis... or along it.
    const double half_span = 0.5 * (o.perpendicular ? pitch : o.slot_length_m);
    const double line_half_length = 0.5 * (o.perpendicular ? o.slot_length_m : 2.2);
    const int marks = Count(o.marking_landmarks_per_slot, rng_);
    for (int i = 0; i < marks; ++i) {
      const double side = rng_.Bernoulli(0.5) ? 1.0 : -1.0;
      const Eigen::Vector2d p = o.perpendicular
                                    ? ps.center + side * half_span * v + rng_.Uniform(-1, 1) * line_half_length * u
                                    : ps.center + side * half_span * u + rng_.Uniform(-1, 1) * line_half_length * v;
      Add(LandmarkKind::kGroundMarking, {p.x(), p.y(), 0.0}, Eigen::Vector3d::UnitZ()).alias_group = kLinesGroup;
    }
    for (int variant = 0; variant < o.variants; ++variant) {
      const double length = rng_.Uniform(4.0, 4.9);
      const double width = rng_.Uniform(1.7, 1.9);
      const double height = rng_.Uniform(1.4, 1.6);
      const double yaw = rng_.Normal(0.0, 0.04);
      const Eigen::Vector2d cu(std::cos(ps.heading + yaw), std::sin(ps.heading + yaw));
      const Eigen::Vector2d cv(-cu.y(), cu.x());
      const Eigen::Vector2d c = ps.center + rng_.Normal(0.0, 0.15) * cu + rng_.Normal(0.0, 0.1) * cv;
      const Eigen::Vector2d corners[4] = {c + 0.5 * length * cu + 0.5 * width * cv,
                                          c - 0.5 * length * cu + 0.5 * width * cv,
                                          c - 0.5 * length * cu - 0.5 * width * cv,
                                          c + 0.5 * length * cu - 0.5 * width * cv};
      for (int k = 0; k < 4; ++k) {
        world_.walls.push_back({corners[k].cast<float>(), corners[(k + 1) % 4].cast<float>(),
                                static_cast<float>(height), slot, variant});
      }
      const double side_area = 2.0 * (length + width) * height;
      const double top_area = length * width;
      const int count = Count(o.landmarks_per_car, rng_);
      for (int i = 0; i < count; ++i) {
        Eigen::Vector3d p;
        Eigen::Vector3d n;
        if (rng_.Uniform() * (side_area + top_area) < top_area) {
          const Eigen::Vector2d q = c + rng_.Uniform(-0.5, 0.5) * length * cu + rng_.Uniform(-0.5, 0.5) * width * cv;
          p = {q.x(), q.y(), height};
          n = Eigen::Vector3d::UnitZ();
        } else {
          const int k = static_cast<int>(rng_.Below(4));
          const Eigen::Vector2d e = corners[(k + 1) % 4] - corners[k];
          const Eigen::Vector2d q = corners[k] + rng_.Uniform() * e;
          const Eigen::Vector2d out = Eigen::Vector2d(e.y(), -e.x()).normalized();  // corners run counter-clockwise
          p = {q.x(), q.y(), rng_.Uniform(0.25, height)};
          n = {out.x(), out.y(), 0.0};
        }
        Landmark& l = Add(LandmarkKind::kParkedCar, p, n);
        l.slot = slot;
        l.variant = variant;
        // The car's model: a draw apart from the world's stream, so that the geometry does not
        // depend on the aliasing options.
        l.alias_group = car_models_group_ +
                        static_cast<std::int32_t>(HashWords({world_.seed, 0x6d6f64656cULL, static_cast<std::uint64_t>(slot),
                                                             static_cast<std::uint64_t>(variant)}) %
                                                  static_cast<std::uint64_t>(sc_.world.aliasing.car_models));
      }
    }
  }

  void Ground(const GroundOptions& o) {
    const Route& r = world_.route;
    const double hw = o.half_width_m;
    auto on_ground = [&](LandmarkKind kind, double per_m, double half_width, bool lines) {
      const int count = Count(per_m * r.length(), rng_);
      for (int i = 0; i < count; ++i) {
        const double s = rng_.Uniform(0.0, r.length());
        double lateral = rng_.Uniform(-half_width, half_width);
        const bool on_line = lines && rng_.Bernoulli(0.6);
        if (on_line) {  // centre and edge lines
          static constexpr double kLines[3] = {0.0, -1.0, 1.0};
          lateral = kLines[rng_.Below(3)] * std::max(hw - 0.5, 0.0) + rng_.Normal(0.0, 0.08);
        }
        const Eigen::Vector2d p = r.Position(s) + lateral * r.Left(s);
        Landmark& l = Add(kind, {p.x(), p.y(), 0.0}, Eigen::Vector3d::UnitZ());
        if (on_line) l.alias_group = kLinesGroup;
        if (kind == LandmarkKind::kShadow) ShadowSun(&l.traits);
      }
    };
    on_ground(LandmarkKind::kGroundMarking, o.markings_per_m, hw, true);
    on_ground(LandmarkKind::kShadow, o.shadows_per_m, hw + 3.0, false);
    on_ground(LandmarkKind::kSnow, o.snow_per_m, hw + 2.0, false);
  }

  // A shadow is cast at one position of the sun; draw it from the sun positions of this place
  // and of the scenario's dates in daylight hours, so that shadows can appear at all.
  void ShadowSun(AppearanceTraits* traits) {
    for (int attempt = 0; attempt < 20; ++attempt) {
      TraversalSpec spec = sc_.traversals[rng_.Below(static_cast<std::uint32_t>(sc_.traversals.size()))];
      const int minutes = 6 * 60 + static_cast<int>(rng_.Below(12 * 60));
      constexpr int64_t kNsPerDay = 86400LL * 1'000'000'000LL;
      spec.start_ns = spec.start_ns / kNsPerDay * kNsPerDay + minutes * 60LL * 1'000'000'000LL;
      const Condition c = MakeCondition(spec, sc_.world.latitude_deg);
      if (c.sun_elevation_deg < 3.0 && attempt + 1 < 20) continue;
      traits->sun_azimuth_deg = static_cast<float>(c.sun_azimuth_deg);
      traits->sun_elevation_deg = static_cast<float>(std::max(c.sun_elevation_deg, 3.0));
      return;
    }
  }

  void LightAndDescriptors(double lit_radius) {
    const double r2 = lit_radius * lit_radius;
    for (Landmark& l : world_.landmarks) {
      if (l.traits.kind == LandmarkKind::kNightLight || l.traits.lit) continue;
      for (const Eigen::Vector3d& light : world_.street_lights) {
        const double dx = l.position.x() - light.x();
        const double dy = l.position.y() - light.y();
        if (dx * dx + dy * dy < r2) {
          l.traits.lit = true;
          break;
        }
      }
    }
    world_.descriptors.resize(world_.landmarks.size());
    for (Descriptor& d : world_.descriptors) d = RandomDescriptor(rng_);
    Alias(sc_.world.aliasing);
  }

  // Members of repeated structure take one of their group's prototypes with bits of their own.
  // Streams seeded by (world, landmark) and (world, group, prototype), apart from the world's, so
  // that the geometry and every unique descriptor are the same whatever the options.
  void Alias(const AliasingOptions& o) {
    if (o.share <= 0.0) return;
    for (std::size_t id = 0; id < world_.landmarks.size(); ++id) {
      Landmark& l = world_.landmarks[id];
      if (l.alias_group < 0) continue;
      Rng own(HashWords({world_.seed, 0x616c696173ULL, id}));
      if (!own.Bernoulli(o.share)) continue;
      const std::uint32_t prototype = own.Below(static_cast<std::uint32_t>(o.prototypes));
      Rng shared(HashWords({world_.seed, 0x70726f746fULL, static_cast<std::uint64_t>(l.alias_group), prototype}));
      Descriptor& d = world_.descriptors[id];
      d = RandomDescriptor(shared);
      FlipDistinctBits(o.instance_bits, own, &d);
      l.prototype = static_cast<std::int32_t>(prototype);
    }
  }

  const Scenario& sc_;
  Rng rng_;
  World world_;
  std::int32_t next_group_ = kFirstGroup;
  std::int32_t car_models_group_ = kFirstGroup;
};

}  // namespace

std::array<std::uint64_t, kNumLandmarkKinds> World::CountByKind() const {
  std::array<std::uint64_t, kNumLandmarkKinds> counts{};
  for (const Landmark& l : landmarks) ++counts[static_cast<int>(l.traits.kind)];
  return counts;
}

int World::ParkedVariant(int slot, std::int64_t stamp_ns) const {
  if (slot < 0 || car_variants <= 0) return -1;
  const std::uint64_t slot_hash = HashWords({seed, 0x736c6f74ULL, static_cast<std::uint64_t>(slot)});
  const double hours = static_cast<double>(stamp_ns) / 3.6e12;
  const auto stay = static_cast<std::int64_t>(std::floor(hours / mean_stay_h + UnitFromBits(slot_hash)));
  const std::uint64_t h = HashWords({slot_hash, static_cast<std::uint64_t>(stay)});
  if (UnitFromBits(h) >= occupancy) return -1;
  return static_cast<int>(Mix64(h) % static_cast<std::uint64_t>(car_variants));
}

World GenerateWorld(const Scenario& scenario, std::uint64_t seed) {
  return Builder(scenario, seed).Build();
}

}  // namespace perennial::sim
