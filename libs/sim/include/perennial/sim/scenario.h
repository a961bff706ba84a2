#pragma once
// Scenario files: a world (route and the structure along it), the vehicle, the sensors and the
// list of traversals with their date, time and weather. YAML, parsed strictly: an unknown field,
// a value of the wrong type or out of its range throws InputError naming the field and the value.
// Every field but world.route and traversals has a default; libs/sim/scenarios/README.md documents them.
//
// The repository's scenarios (libs/sim/scenarios/*.yaml) are compiled into the library, so
// `perennial simulate --scenario city` works from any folder.
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace perennial::sim {

enum class Side : std::uint8_t { kLeft, kRight, kBoth };
enum class Weather : std::uint8_t { kSunny, kOvercast, kRain, kSnow, kFog };

std::string_view WeatherName(Weather weather);  // "sunny", "overcast", "rain", "snow", "fog"

struct Range {
  double min = 0.0;
  double max = 0.0;
};

// Building façades along the route: blocks of random length and height with gaps, landmarks
// spread over the street-facing wall.
struct FacadeOptions {
  bool enabled = false;
  Side side = Side::kBoth;
  Range offset_m = {9.0, 11.0};  // lateral distance of the wall from the route centre line
  Range length_m = {12.0, 40.0};
  Range height_m = {8.0, 22.0};
  Range gap_m = {0.0, 6.0};
  double landmarks_per_m2 = 4.0;
  double lit_fraction = 0.1;  // façade texture lit at night (shop windows, lit signs)
};

// Trees: a crown of vegetation landmarks above a trunk.
struct TreeOptions {
  bool enabled = false;
  Side side = Side::kBoth;
  Range offset_m = {6.0, 8.0};
  Range spacing_m = {8.0, 14.0};
  Range crown_radius_m = {1.5, 3.0};
  Range crown_height_m = {3.0, 7.0};
  double landmarks_per_tree = 300.0;
  double evergreen_fraction = 0.2;  // share of trees that keep their foliage in winter
};

// Poles and street lights: thin vertical structures; street-light lamps are night landmarks and
// light the landmarks around them.
struct PoleOptions {
  bool enabled = false;
  Side side = Side::kBoth;
  Range offset_m = {5.0, 6.0};
  Range spacing_m = {15.0, 30.0};
  double landmarks_per_pole = 20.0;
  double street_light_fraction = 0.5;
  double light_height_m = 6.0;
  double lit_radius_m = 12.0;
};

// Landmarks on the ground within `half_width_m` of the route: markings (stable, hidden by snow
// and weakened by rain), shadows (sunny only, tied to the sun's azimuth) and snow texture (only
// under snow cover).
struct GroundOptions {
  double half_width_m = 7.0;
  double markings_per_m = 6.0;
  double shadows_per_m = 4.0;
  double snow_per_m = 6.0;
};

// Parking slots in rows along the route; each slot holds one of `variants` cars or none, and the
// car changes after a stay of random length (mean `mean_stay_h`).
struct ParkingOptions {
  bool enabled = false;
  Side side = Side::kRight;
  double offset_m = 4.0;  // centre of the first row from the route centre line
  int rows = 1;
  double row_spacing_m = 5.5;
  double slot_length_m = 5.5;  // along the row
  double occupancy = 0.7;
  double mean_stay_h = 4.0;
  int variants = 4;  // distinct cars per slot over the scenario
  double landmarks_per_car = 60.0;
  bool perpendicular = false;  // cars across the row (a parking lot) rather than along it (a street)
  double marking_landmarks_per_slot = 8.0;
};

// Repeated structure: the landmarks of a façade block (its windows and details), every car of
// one model, the lane and slot lines, and the poles are groups whose members may share one of a
// few prototype descriptors. An aliased landmark's stable descriptor is its prototype with
// `instance_bits` bits of its own, so a sibling seen in the same image lies about 2 x
// instance_bits plus the observation noise away, where an unrelated descriptor lies half the bits
// away. `share` is set so that the simulated ratio-test ambiguity matches the one measured on
// KITTI 07 (bench_features_aliasing; libs/sim/scenarios/README.md).
struct AliasingOptions {
  double share = 0.44;  // members of such groups that take a prototype; 0 keeps descriptors unique
  int prototypes = 3;  // per group
  int instance_bits = 8;
  int car_models = 6;  // the parked cars are of this many models
};

struct WorldOptions {
  double latitude_deg = 47.4;
  std::vector<std::array<double, 2>> route;  // waypoints (x east, y north) in metres
  bool loop = false;                          // the route returns to its first waypoint
  double corner_radius_m = 8.0;
  FacadeOptions facades;
  TreeOptions trees;
  PoleOptions poles;
  GroundOptions ground;
  ParkingOptions parking;
  AliasingOptions aliasing;
};

struct VehicleOptions {
  std::string id = "sim";
  double speed_kmh = 30.0;
  double speed_variation = 0.15;  // relative standard deviation of the speed along the route
  double lateral_std_m = 0.4;     // lateral offset from the lane centre
  double lane_offset_m = -1.75;   // lane centre from the route centre line (negative: right)
};

struct CameraOptions {
  int width = 640;
  int height = 400;
  double rate_hz = 12.5;
  double focal_px = 190.0;
  std::array<double, 4> distortion = {0.06, -0.012, 0.002, -0.0002};  // Kannala-Brandt k1..k4
  int max_keypoints = 500;
  double pixel_noise_px = 0.6;
  double max_range_m = 40.0;
  double clutter_per_image = 90.0;
  double descriptor_noise = 0.03;  // per-observation bit-flip probability in daylight at close range
  // Calibration error: each camera's true mounting differs from the recorded one (/rig) by a
  // translation and a rotation drawn per vehicle and camera (standard deviation per axis), the
  // same in every sortie of the vehicle, as a real rig's residual extrinsic error is.
  double calibration_error_mm = 2.0;
  double calibration_error_deg = 0.1;
};

struct OdometryOptions {
  double rate_hz = 50.0;
  double scale_error_std = 0.01;         // per traversal, relative
  double yaw_drift_std_deg_per_s = 0.05;  // per-traversal yaw-rate bias
  double speed_noise_std = 0.02;          // relative, per measurement
  double yaw_rate_noise_std_deg_per_s = 0.3;
};

// The vehicle's GNSS receiver (/gnss/fix, the position a vehicle starts from and checks its
// localization against): per horizontal axis a slowly varying error (multipath, atmosphere and
// satellite geometry, correlated over tens of seconds) plus white noise per fix, and outages
// (under trees, tall facades, in a garage) during which no fix comes. The defaults are a
// consumer receiver in a street: about 1.6 m per axis, 2.2 m horizontally (a single-frequency
// receiver's 2-5 m CEP in a city is this order), with one outage a minute lasting 8 s on average.
struct GnssOptions {
  double rate_hz = 5.0;
  double bias_std_m = 1.5;         // per horizontal axis, wavelengths of 20-200 s
  double noise_std_m = 0.5;        // per fix and horizontal axis
  double vertical_std_m = 3.0;     // height, slowly varying like the bias
  double outages_per_min = 1.0;    // mean rate of outages (a Poisson process over the traversal)
  double outage_mean_s = 8.0;      // mean length (exponential)
};

// The reference trajectory a vehicle records (/reference/pose, world_from_body at every frame):
// a GNSS/INS solution, smooth and off by decimetres (an INS aided by differential GNSS without
// RTK), which the map update poses a sortie by where the localization cannot tie it to the map.
// The ground truth (/ground_truth/pose) is the simulator's exact pose, for evaluation only.
struct ReferenceOptions {
  double position_std_m = 0.1;   // per axis, wavelengths of 30-300 s
  double heading_std_deg = 0.1;  // yaw error, same wavelengths
  double tilt_std_deg = 0.05;    // roll and pitch errors
};

struct TraversalSpec {
  std::string date;  // YYYY-MM-DD
  std::string time;  // HH:MM local solar time
  Weather weather = Weather::kSunny;
  double snow_cover = -1.0;  // 0..1; negative: 1 under snow, 0 otherwise
  int64_t start_ns = 0;      // derived: UTC nanoseconds since 1970 (the date and time read as UTC)
};

struct Scenario {
  std::string name;
  std::string description;
  WorldOptions world;
  VehicleOptions vehicle;
  CameraOptions camera;
  OdometryOptions odometry;
  GnssOptions gnss;
  ReferenceOptions reference;
  std::vector<TraversalSpec> traversals;  // chronological
};

// Parses YAML text; `source` names it in errors ("libs/sim/scenarios/city.yaml").
Scenario ParseScenario(std::string_view yaml_text, std::string_view source);
// A built-in scenario by name ("quick", "city", "parking-lot") or a file path.
Scenario LoadScenario(std::string_view name_or_path);
// Names of the built-in scenarios and their text.
std::vector<std::string> BuiltinScenarioNames();
std::string_view BuiltinScenarioText(std::string_view name);  // throws NotFoundError

// Nanoseconds since 1970-01-01T00:00Z of a proleptic Gregorian date and time; throws InputError
// naming `field` for a malformed or impossible date ("2018-02-30") or time.
int64_t ParseDateTimeNs(std::string_view date, std::string_view time, std::string_view field);

}  // namespace perennial::sim
