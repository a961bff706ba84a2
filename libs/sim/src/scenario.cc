#include "perennial/sim/scenario.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <deque>
#include <set>
#include <sstream>

#include "perennial/common/error.h"
#include "perennial/common/yaml_fields.h"

namespace perennial::sim {

// Defined in the file CMake generates from libs/sim/scenarios/ (libs/sim/CMakeLists.txt).
struct EmbeddedScenario {
  const char* name;
  const char* text;
};
const EmbeddedScenario* EmbeddedScenarios(std::size_t* count);

namespace {

using Fields = YamlFields;

void GetRange(Fields& f, std::string_view key, double lo, double hi, Range* out) {
  const YAML::Node* n = f.Find(key);
  if (n == nullptr) return;
  const std::string field = f.Path(key);
  if (!n->IsSequence() || n->size() != 2) f.Fail(field, "must be a list [min, max], not " + DescribeYaml(*n));
  out->min = f.Number((*n)[0], field + "[0]", lo, hi);
  out->max = f.Number((*n)[1], field + "[1]", lo, hi);
  if (out->min > out->max) f.Fail(field, "= [" + (*n)[0].Scalar() + ", " + (*n)[1].Scalar() + "] has min > max");
}

void GetSide(Fields& f, std::string_view key, Side* out) {
  std::string s;
  if (f.Find(key) == nullptr) return;
  f.GetString(key, &s);
  if (s == "left") {
    *out = Side::kLeft;
  } else if (s == "right") {
    *out = Side::kRight;
  } else if (s == "both") {
    *out = Side::kBoth;
  } else {
    f.Fail(f.Path(key), "= '" + s + "' is not one of left, right, both");
  }
}

template <typename Fn>
void Section(Fields& parent, std::string_view key, bool* present, Fn&& fn) {
  YamlSection(parent, key, present, std::forward<Fn>(fn));
}

constexpr double kMaxDistance = 10000.0;

void ParseWorld(Fields& f, WorldOptions* w) {
  f.GetNumber("latitude_deg", -80.0, 80.0, &w->latitude_deg);
  f.GetBool("loop", &w->loop);
  f.GetNumber("corner_radius_m", 0.0, 100.0, &w->corner_radius_m);
  const YAML::Node* route = f.Find("route");
  if (route == nullptr) f.Fail(f.Path("route"), "is missing (a list of [x, y] waypoints in metres)");
  if (!route->IsSequence() || route->size() < 2) {
    f.Fail(f.Path("route"), "must be a list of at least 2 [x, y] waypoints, not " + DescribeYaml(*route));
  }
  for (std::size_t i = 0; i < route->size(); ++i) {
    const YAML::Node p = (*route)[i];
    const std::string field = f.Path("route") + "[" + std::to_string(i) + "]";
    if (!p.IsSequence() || p.size() != 2) f.Fail(field, "must be [x, y], not " + DescribeYaml(p));
    w->route.push_back({f.Number(p[0], field + "[0]", -kMaxDistance, kMaxDistance),
                        f.Number(p[1], field + "[1]", -kMaxDistance, kMaxDistance)});
    if (i > 0 && w->route[i] == w->route[i - 1]) f.Fail(field, "repeats the previous waypoint");
  }
  Section(f, "facades", &w->facades.enabled, [&](Fields& s) {
    FacadeOptions& o = w->facades;
    GetSide(s, "side", &o.side);
    GetRange(s, "offset_m", 1.0, 200.0, &o.offset_m);
    GetRange(s, "length_m", 1.0, 500.0, &o.length_m);
    GetRange(s, "height_m", 1.0, 200.0, &o.height_m);
    GetRange(s, "gap_m", 0.0, 200.0, &o.gap_m);
    s.GetNumber("landmarks_per_m2", 0.0, 100.0, &o.landmarks_per_m2);
    s.GetNumber("lit_fraction", 0.0, 1.0, &o.lit_fraction);
  });
  Section(f, "trees", &w->trees.enabled, [&](Fields& s) {
    TreeOptions& o = w->trees;
    GetSide(s, "side", &o.side);
    GetRange(s, "offset_m", 0.0, 200.0, &o.offset_m);
    GetRange(s, "spacing_m", 0.5, 500.0, &o.spacing_m);
    GetRange(s, "crown_radius_m", 0.1, 20.0, &o.crown_radius_m);
    GetRange(s, "crown_height_m", 0.5, 50.0, &o.crown_height_m);
    s.GetNumber("landmarks_per_tree", 0.0, 100000.0, &o.landmarks_per_tree);
    s.GetNumber("evergreen_fraction", 0.0, 1.0, &o.evergreen_fraction);
  });
  Section(f, "poles", &w->poles.enabled, [&](Fields& s) {
    PoleOptions& o = w->poles;
    GetSide(s, "side", &o.side);
    GetRange(s, "offset_m", 0.0, 200.0, &o.offset_m);
    GetRange(s, "spacing_m", 1.0, 1000.0, &o.spacing_m);
    s.GetNumber("landmarks_per_pole", 0.0, 10000.0, &o.landmarks_per_pole);
    s.GetNumber("street_light_fraction", 0.0, 1.0, &o.street_light_fraction);
    s.GetNumber("light_height_m", 1.0, 50.0, &o.light_height_m);
    s.GetNumber("lit_radius_m", 0.0, 100.0, &o.lit_radius_m);
  });
  Section(f, "ground", nullptr, [&](Fields& s) {
    GroundOptions& o = w->ground;
    s.GetNumber("half_width_m", 0.0, 100.0, &o.half_width_m);
    s.GetNumber("markings_per_m", 0.0, 10000.0, &o.markings_per_m);
    s.GetNumber("shadows_per_m", 0.0, 10000.0, &o.shadows_per_m);
    s.GetNumber("snow_per_m", 0.0, 10000.0, &o.snow_per_m);
  });
  Section(f, "parking", &w->parking.enabled, [&](Fields& s) {
    ParkingOptions& o = w->parking;
    GetSide(s, "side", &o.side);
    s.GetNumber("offset_m", 1.0, 200.0, &o.offset_m);
    s.GetInt("rows", 1, 20, &o.rows);
    s.GetNumber("row_spacing_m", 2.0, 50.0, &o.row_spacing_m);
    s.GetNumber("slot_length_m", 2.0, 20.0, &o.slot_length_m);
    s.GetNumber("occupancy", 0.0, 1.0, &o.occupancy);
    s.GetNumber("mean_stay_h", 0.01, 10000.0, &o.mean_stay_h);
    s.GetInt("variants", 1, 1000, &o.variants);
    s.GetNumber("landmarks_per_car", 0.0, 10000.0, &o.landmarks_per_car);
    s.GetBool("perpendicular", &o.perpendicular);
    s.GetNumber("marking_landmarks_per_slot", 0.0, 1000.0, &o.marking_landmarks_per_slot);
  });
  Section(f, "aliasing", nullptr, [&](Fields& s) {
    AliasingOptions& o = w->aliasing;
    s.GetNumber("share", 0.0, 1.0, &o.share);
    s.GetInt("prototypes", 1, 1000, &o.prototypes);
    s.GetInt("instance_bits", 0, 256, &o.instance_bits);
    s.GetInt("car_models", 1, 1000, &o.car_models);
  });
}

Weather ParseWeather(Fields& f, const std::string& s, const std::string& field) {
  for (Weather w : {Weather::kSunny, Weather::kOvercast, Weather::kRain, Weather::kSnow, Weather::kFog}) {
    if (s == WeatherName(w)) return w;
  }
  f.Fail(field, "= '" + s + "' is not one of sunny, overcast, rain, snow, fog");
}

int ParseDigits(std::string_view s, std::size_t at, std::size_t n, bool* ok) {
  int v = 0;
  for (std::size_t i = at; i < at + n; ++i) {
    if (i >= s.size() || s[i] < '0' || s[i] > '9') {
      *ok = false;
      return 0;
    }
    v = v * 10 + (s[i] - '0');
  }
  return v;
}

// Days since 1970-01-01 of a proleptic Gregorian date (the era-based civil-date conversion).
int64_t DaysFromCivil(int64_t y, int m, int d) {
  y -= m <= 2 ? 1 : 0;
  const int64_t era = (y >= 0 ? y : y - 399) / 400;
  const int64_t yoe = y - era * 400;
  const int64_t doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const int64_t doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + doe - 719468;
}

}  // namespace

std::string_view WeatherName(Weather weather) {
  switch (weather) {
    case Weather::kSunny: return "sunny";
    case Weather::kOvercast: return "overcast";
    case Weather::kRain: return "rain";
    case Weather::kSnow: return "snow";
    case Weather::kFog: return "fog";
  }
  return "?";
}

int64_t ParseDateTimeNs(std::string_view date, std::string_view time, std::string_view field) {
  bool ok = date.size() == 10 && date[4] == '-' && date[7] == '-' && time.size() == 5 &&
            time[2] == ':';
  const int year = ParseDigits(date, 0, 4, &ok);
  const int month = ParseDigits(date, 5, 2, &ok);
  const int day = ParseDigits(date, 8, 2, &ok);
  const int hour = ParseDigits(time, 0, 2, &ok);
  const int minute = ParseDigits(time, 3, 2, &ok);
  static constexpr int kDaysInMonth[] = {31, 29, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  ok = ok && month >= 1 && month <= 12 && day >= 1 && day <= kDaysInMonth[month - 1] && hour < 24 &&
       minute < 60;
  const bool leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
  if (ok && month == 2 && day == 29 && !leap) ok = false;
  if (!ok) {
    throw InputError(std::string(field) + " = '" + std::string(date) + " " + std::string(time) +
                     "' is not a valid date YYYY-MM-DD and time HH:MM");
  }
  const int64_t seconds = DaysFromCivil(year, month, day) * 86400 + hour * 3600 + minute * 60;
  // int64_t nanoseconds since 1970 span the years 1677 to 2262 only.
  constexpr int64_t kMaxSeconds = std::numeric_limits<int64_t>::max() / 1'000'000'000LL;
  if (seconds > kMaxSeconds || seconds < -kMaxSeconds) {
    throw InputError(std::string(field) + " = '" + std::string(date) + " " + std::string(time) +
                     "' is outside the years 1678 to 2262 that nanosecond stamps can hold");
  }
  return seconds * 1'000'000'000LL;
}

Scenario ParseScenario(std::string_view yaml_text, std::string_view source) {
  YAML::Node root;
  try {
    root = YAML::Load(std::string(yaml_text));
  } catch (const YAML::Exception& e) {
    throw InputError("scenario " + std::string(source) + ": not valid YAML: " + e.what());
  }
  Scenario sc;
  Fields f(root, "", "scenario " + std::string(source));
  f.GetString("name", &sc.name);
  if (sc.name.empty()) f.Fail("name", "is missing or empty");
  f.GetString("description", &sc.description);
  bool have_world = false;
  Section(f, "world", &have_world, [&](Fields& s) { ParseWorld(s, &sc.world); });
  if (!have_world) f.Fail("world", "is missing");
  Section(f, "vehicle", nullptr, [&](Fields& s) {
    VehicleOptions& o = sc.vehicle;
    s.GetString("id", &o.id);
    if (o.id.empty()) s.Fail(s.Path("id"), "is empty");
    s.GetNumber("speed_kmh", 1.0, 150.0, &o.speed_kmh);
    s.GetNumber("speed_variation", 0.0, 0.5, &o.speed_variation);
    s.GetNumber("lateral_std_m", 0.0, 5.0, &o.lateral_std_m);
    s.GetNumber("lane_offset_m", -20.0, 20.0, &o.lane_offset_m);
  });
  Section(f, "camera", nullptr, [&](Fields& s) {
    CameraOptions& o = sc.camera;
    s.GetInt("width", 16, 8192, &o.width);
    s.GetInt("height", 16, 8192, &o.height);
    s.GetNumber("rate_hz", 0.1, 1000.0, &o.rate_hz);
    s.GetNumber("focal_px", 10.0, 10000.0, &o.focal_px);
    if (const YAML::Node* n = s.Find("distortion")) {
      if (!n->IsSequence() || n->size() != 4) {
        s.Fail(s.Path("distortion"), "must be a list of 4 coefficients k1..k4, not " + DescribeYaml(*n));
      }
      for (int i = 0; i < 4; ++i) {
        o.distortion[i] = s.Number((*n)[i], s.Path("distortion") + "[" + std::to_string(i) + "]", -1.0, 1.0);
      }
    }
    s.GetInt("max_keypoints", 1, 100000, &o.max_keypoints);
    s.GetNumber("pixel_noise_px", 0.0, 20.0, &o.pixel_noise_px);
    s.GetNumber("max_range_m", 1.0, 1000.0, &o.max_range_m);
    s.GetNumber("clutter_per_image", 0.0, 100000.0, &o.clutter_per_image);
    s.GetNumber("descriptor_noise", 0.0, 0.5, &o.descriptor_noise);
    s.GetNumber("calibration_error_mm", 0.0, 1000.0, &o.calibration_error_mm);
    s.GetNumber("calibration_error_deg", 0.0, 45.0, &o.calibration_error_deg);
  });
  Section(f, "odometry", nullptr, [&](Fields& s) {
    OdometryOptions& o = sc.odometry;
    s.GetNumber("rate_hz", 0.1, 10000.0, &o.rate_hz);
    s.GetNumber("scale_error_std", 0.0, 0.5, &o.scale_error_std);
    s.GetNumber("yaw_drift_std_deg_per_s", 0.0, 10.0, &o.yaw_drift_std_deg_per_s);
    s.GetNumber("speed_noise_std", 0.0, 1.0, &o.speed_noise_std);
    s.GetNumber("yaw_rate_noise_std_deg_per_s", 0.0, 100.0, &o.yaw_rate_noise_std_deg_per_s);
  });
  Section(f, "gnss", nullptr, [&](Fields& s) {
    GnssOptions& o = sc.gnss;
    s.GetNumber("rate_hz", 0.01, 100.0, &o.rate_hz);
    s.GetNumber("bias_std_m", 0.0, 100.0, &o.bias_std_m);
    s.GetNumber("noise_std_m", 0.0, 100.0, &o.noise_std_m);
    s.GetNumber("vertical_std_m", 0.0, 100.0, &o.vertical_std_m);
    s.GetNumber("outages_per_min", 0.0, 60.0, &o.outages_per_min);
    s.GetNumber("outage_mean_s", 0.0, 3600.0, &o.outage_mean_s);
  });
  Section(f, "reference", nullptr, [&](Fields& s) {
    ReferenceOptions& o = sc.reference;
    s.GetNumber("position_std_m", 0.0, 100.0, &o.position_std_m);
    s.GetNumber("heading_std_deg", 0.0, 45.0, &o.heading_std_deg);
    s.GetNumber("tilt_std_deg", 0.0, 45.0, &o.tilt_std_deg);
  });
  const YAML::Node* traversals = f.Find("traversals");
  if (traversals == nullptr || !traversals->IsSequence() || traversals->size() == 0) {
    f.Fail("traversals", "must be a non-empty list of {date, time, weather}");
  }
  for (std::size_t i = 0; i < traversals->size(); ++i) {
    Fields t((*traversals)[i], "traversals[" + std::to_string(i) + "]", f.subject());
    TraversalSpec spec;
    t.GetString("date", &spec.date);
    t.GetString("time", &spec.time);
    std::string weather = "sunny";
    t.GetString("weather", &weather);
    spec.weather = ParseWeather(t, weather, t.Path("weather"));
    t.GetNumber("snow_cover", 0.0, 1.0, &spec.snow_cover);
    t.Finish();
    if (spec.snow_cover < 0.0) spec.snow_cover = spec.weather == Weather::kSnow ? 1.0 : 0.0;
    spec.start_ns = ParseDateTimeNs(spec.date, spec.time,
                                    "scenario " + std::string(source) + ": " + t.Path("date/time"));
    if (!sc.traversals.empty() && spec.start_ns <= sc.traversals.back().start_ns) {
      t.Fail(t.Path("time"), "= '" + spec.date + " " + spec.time +
                                 "' is not after the previous traversal (list them in chronological order)");
    }
    sc.traversals.push_back(spec);
  }
  f.Finish();
  return sc;
}

std::vector<std::string> BuiltinScenarioNames() {
  std::size_t count = 0;
  const EmbeddedScenario* all = EmbeddedScenarios(&count);
  std::vector<std::string> names;
  for (std::size_t i = 0; i < count; ++i) names.emplace_back(all[i].name);
  return names;
}

std::string_view BuiltinScenarioText(std::string_view name) {
  std::size_t count = 0;
  const EmbeddedScenario* all = EmbeddedScenarios(&count);
  for (std::size_t i = 0; i < count; ++i) {
    if (name == all[i].name) return all[i].text;
  }
  std::string known;
  for (const std::string& n : BuiltinScenarioNames()) known += (known.empty() ? "" : ", ") + n;
  throw NotFoundError("no built-in scenario '" + std::string(name) + "' (built-in: " + known + ")");
}

Scenario LoadScenario(std::string_view name_or_path) {
  for (const std::string& n : BuiltinScenarioNames()) {
    if (n == name_or_path) return ParseScenario(BuiltinScenarioText(n), "libs/sim/scenarios/" + n + ".yaml");
  }
  const std::filesystem::path path(name_or_path);
  std::ifstream in(path);
  if (!in) {
    std::string known;
    for (const std::string& n : BuiltinScenarioNames()) known += (known.empty() ? "" : ", ") + n;
    throw NotFoundError("scenario '" + std::string(name_or_path) +
                        "' is neither a built-in scenario (" + known + ") nor a readable file");
  }
  std::stringstream text;
  text << in.rdbuf();
  return ParseScenario(text.str(), path.string());
}

}  // namespace perennial::sim
