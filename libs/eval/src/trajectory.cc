#include "perennial/eval/trajectory.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <istream>
#include <limits>
#include <ostream>
#include <sstream>

#include "perennial/common/error.h"

namespace perennial::eval {
namespace {

constexpr int64_t kNsPerSecond = 1'000'000'000;

// One data line of a text file: its 1-based number and its whitespace-separated fields, with
// '#' comments (whole-line or trailing) and a Windows '\r' removed.
struct Line {
  int number = 0;
  std::vector<std::string_view> fields;
};

class LineReader {
 public:
  LineReader(std::istream& in, std::string source) : in_(in), source_(std::move(source)) {}

  // False at the end of the stream; skips blank and comment lines.
  bool Next(Line* line) {
    while (std::getline(in_, text_)) {
      ++number_;
      std::string_view view(text_);
      if (const size_t hash = view.find('#'); hash != std::string_view::npos) {
        view = view.substr(0, hash);
      }
      line->number = number_;
      line->fields.clear();
      size_t i = 0;
      while (i < view.size()) {
        while (i < view.size() && IsSpace(view[i])) ++i;
        const size_t start = i;
        while (i < view.size() && !IsSpace(view[i])) ++i;
        if (i > start) line->fields.push_back(view.substr(start, i - start));
      }
      if (!line->fields.empty()) return true;
    }
    if (in_.bad()) throw InputError(source_ + ": read error after line " + std::to_string(number_));
    return false;
  }

  [[noreturn]] void Fail(const Line& line, const std::string& what) const {
    throw InputError(source_ + ":" + std::to_string(line.number) + ": " + what);
  }

  const std::string& source() const { return source_; }

 private:
  static bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

  std::istream& in_;
  std::string source_;
  std::string text_;
  int number_ = 0;
};

std::optional<double> ParseDouble(std::string_view text) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  double value = 0.0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return value;
}

// Field `index` of `line` as a finite double, or a failure naming the field.
double FieldAsDouble(const LineReader& reader, const Line& line, size_t index,
                     std::string_view field_name) {
  const std::string_view text = line.fields[index];
  const std::optional<double> value = ParseDouble(text);
  if (!value) {
    reader.Fail(line, "field " + std::to_string(index + 1) + " (" + std::string(field_name) +
                          ") is not a number: '" + std::string(text) + "'");
  }
  if (!std::isfinite(*value)) {
    reader.Fail(line, "field " + std::to_string(index + 1) + " (" + std::string(field_name) +
                          ") is not finite: '" + std::string(text) + "'");
  }
  return *value;
}

int64_t FieldAsStamp(const LineReader& reader, const Line& line, size_t index) {
  const std::optional<int64_t> stamp_ns = ParseSecondsToNs(line.fields[index]);
  if (!stamp_ns) {
    FieldAsDouble(reader, line, index, "time in seconds");  // names a text or NaN/inf problem
    reader.Fail(line, "time '" + std::string(line.fields[index]) +
                          "' s is out of the int64 nanosecond range");
  }
  return *stamp_ns;
}

void CheckIncreasing(const LineReader& reader, const Line& line, int64_t previous_ns,
                     int64_t stamp_ns, bool has_previous) {
  if (has_previous && stamp_ns <= previous_ns) {
    reader.Fail(line, "time " + FormatNsAsSeconds(stamp_ns) +
                          " s does not increase (previous " + FormatNsAsSeconds(previous_ns) +
                          " s); trajectories must be sorted by time without duplicates");
  }
}

void CheckOptions(const TrajectoryReadOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError(why);
}

std::ifstream OpenForReading(const std::filesystem::path& path, std::string_view what) {
  std::ifstream in(path);
  if (!in) throw NotFoundError("cannot open " + std::string(what) + " " + path.string());
  return in;
}

std::ofstream OpenForWriting(const std::filesystem::path& path) {
  std::ofstream out(path);
  if (!out) throw NotFoundError("cannot write trajectory file " + path.string());
  return out;
}

void AppendShortest(std::string* out, double value) {
  std::array<char, 32> buffer;
  const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  out->append(buffer.data(), result.ptr);
}

void FinishWriting(std::ofstream& out, const std::filesystem::path& path) {
  out.flush();
  if (!out) throw NotFoundError("cannot write trajectory file " + path.string());
}

}  // namespace

std::vector<Eigen::Vector3d> Trajectory::Positions() const {
  std::vector<Eigen::Vector3d> positions;
  positions.reserve(poses.size());
  for (const StampedPose& pose : poses) positions.push_back(pose.world_from_body.translation);
  return positions;
}

std::string_view TrajectoryFormatName(TrajectoryFormat format) {
  return format == TrajectoryFormat::kTum ? "tum" : "kitti";
}

std::optional<TrajectoryFormat> TrajectoryFormatFromName(std::string_view name) {
  if (name == "tum") return TrajectoryFormat::kTum;
  if (name == "kitti") return TrajectoryFormat::kKitti;
  return std::nullopt;
}

bool TrajectoryReadOptions::Check(std::string* why) const {
  if (!(quaternion_norm_tolerance >= 0.0 && quaternion_norm_tolerance < 1.0)) {
    if (why) *why = "TrajectoryReadOptions.quaternion_norm_tolerance must be in [0, 1)";
    return false;
  }
  if (!(rotation_tolerance >= 0.0 && rotation_tolerance < 1.0)) {
    if (why) *why = "TrajectoryReadOptions.rotation_tolerance must be in [0, 1)";
    return false;
  }
  return true;
}

std::optional<int64_t> ParseSecondsToNs(std::string_view text) {
  const std::optional<double> approximate = ParseDouble(text);
  if (!approximate || !std::isfinite(*approximate)) return std::nullopt;
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  // Plain decimals ([-]digits[.digits]) are converted digit by digit: a double holds only about
  // 16 significant digits, i.e. 0.2 us at today's Unix times.
  const bool negative = !text.empty() && text.front() == '-';
  if (negative) text.remove_prefix(1);
  const size_t dot = text.find('.');
  const std::string_view whole = text.substr(0, dot);
  const std::string_view fraction = dot == std::string_view::npos ? "" : text.substr(dot + 1);
  const auto all_digits = [](std::string_view s) {
    return std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
  };
  if (all_digits(whole) && all_digits(fraction) && !(whole.empty() && fraction.empty())) {
    // int64 ns reach 9223372036.854775807 s.
    if (whole.size() > 10) return std::nullopt;
    int64_t seconds = 0;
    for (const char c : whole) seconds = 10 * seconds + (c - '0');
    int64_t ns = 0;
    for (size_t i = 0; i < 9; ++i) ns = 10 * ns + (i < fraction.size() ? fraction[i] - '0' : 0);
    if (fraction.size() > 9 && fraction[9] >= '5') ++ns;
    constexpr int64_t kMaxSeconds = std::numeric_limits<int64_t>::max() / kNsPerSecond;
    if (seconds > kMaxSeconds || (seconds == kMaxSeconds && ns > 854775807)) return std::nullopt;
    const int64_t total = seconds * kNsPerSecond + ns;
    return negative ? -total : total;
  }
  // Exponent notation: through the double.
  const double ns = *approximate * 1e9;
  if (!(std::abs(ns) < 9.2e18)) return std::nullopt;
  return std::llround(ns);
}

std::string FormatNsAsSeconds(int64_t stamp_ns) {
  const bool negative = stamp_ns < 0;
  // Unsigned arithmetic so that INT64_MIN has a magnitude too.
  const uint64_t magnitude = negative ? 0 - static_cast<uint64_t>(stamp_ns)
                                      : static_cast<uint64_t>(stamp_ns);
  char text[32];
  std::snprintf(text, sizeof(text), "%s%llu.%09llu", negative ? "-" : "",
                static_cast<unsigned long long>(magnitude / kNsPerSecond),
                static_cast<unsigned long long>(magnitude % kNsPerSecond));
  return text;
}

Trajectory ReadTumTrajectory(std::istream& in, const std::string& source_name,
                             const TrajectoryReadOptions& options) {
  CheckOptions(options);
  static constexpr std::array<std::string_view, 8> kFieldNames = {"t", "tx", "ty", "tz",
                                                                  "qx", "qy", "qz", "qw"};
  LineReader reader(in, source_name);
  Trajectory trajectory;
  Line line;
  while (reader.Next(&line)) {
    if (line.fields.size() != 8) {
      reader.Fail(line, "TUM line has " + std::to_string(line.fields.size()) +
                            " fields, expected 8 (t tx ty tz qx qy qz qw)");
    }
    const int64_t stamp_ns = FieldAsStamp(reader, line, 0);
    std::array<double, 8> v;
    for (size_t i = 1; i < 8; ++i) v[i] = FieldAsDouble(reader, line, i, kFieldNames[i]);
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);  // Eigen's constructor takes w first
    const double norm = q.norm();
    if (!(std::abs(norm - 1.0) <= options.quaternion_norm_tolerance)) {
      std::ostringstream what;
      what << "quaternion (qx qy qz qw) = (" << v[4] << " " << v[5] << " " << v[6] << " " << v[7]
           << ") has norm " << norm << ", not 1 within " << options.quaternion_norm_tolerance;
      reader.Fail(line, what.str());
    }
    CheckIncreasing(reader, line, trajectory.empty() ? 0 : trajectory.poses.back().stamp_ns,
                    stamp_ns, !trajectory.empty());
    trajectory.poses.push_back(
        {stamp_ns, geometry::Rigid3d(q.normalized(), Eigen::Vector3d(v[1], v[2], v[3]))});
  }
  return trajectory;
}

Trajectory ReadTumTrajectory(const std::filesystem::path& path,
                             const TrajectoryReadOptions& options) {
  std::ifstream in = OpenForReading(path, "trajectory file");
  return ReadTumTrajectory(in, path.string(), options);
}

Trajectory ReadKittiTrajectory(std::istream& in, const std::string& source_name,
                               const TrajectoryReadOptions& options) {
  CheckOptions(options);
  LineReader reader(in, source_name);
  Trajectory trajectory;
  trajectory.has_stamps = false;
  Line line;
  while (reader.Next(&line)) {
    if (line.fields.size() != 12) {
      reader.Fail(line, "KITTI line has " + std::to_string(line.fields.size()) +
                            " fields, expected 12 (a 3x4 pose matrix, row-major)");
    }
    Eigen::Matrix<double, 3, 4> matrix;
    for (size_t i = 0; i < 12; ++i) {
      char name[16];
      std::snprintf(name, sizeof(name), "row %zu col %zu", i / 4 + 1, i % 4 + 1);
      matrix(i / 4, i % 4) = FieldAsDouble(reader, line, i, name);
    }
    geometry::Rigid3d world_from_body;
    try {
      world_from_body = geometry::Rigid3d::FromMatrix3x4(matrix, options.rotation_tolerance);
    } catch (const InputError& e) {
      reader.Fail(line, e.what());
    }
    const int64_t index = static_cast<int64_t>(trajectory.size());
    trajectory.poses.push_back({index * kNsPerSecond, world_from_body});
  }
  return trajectory;
}

std::vector<int64_t> ReadTimes(std::istream& in, const std::string& source_name) {
  LineReader reader(in, source_name);
  std::vector<int64_t> times;
  Line line;
  while (reader.Next(&line)) {
    if (line.fields.size() != 1) {
      reader.Fail(line, "times line has " + std::to_string(line.fields.size()) +
                            " fields, expected 1 (time in seconds)");
    }
    const int64_t stamp_ns = FieldAsStamp(reader, line, 0);
    CheckIncreasing(reader, line, times.empty() ? 0 : times.back(), stamp_ns, !times.empty());
    times.push_back(stamp_ns);
  }
  return times;
}

Trajectory ReadKittiTrajectory(const std::filesystem::path& path,
                               const std::optional<std::filesystem::path>& times,
                               const TrajectoryReadOptions& options) {
  std::ifstream in = OpenForReading(path, "trajectory file");
  Trajectory trajectory = ReadKittiTrajectory(in, path.string(), options);
  if (times) {
    std::ifstream times_in = OpenForReading(*times, "times file");
    const std::vector<int64_t> stamps = ReadTimes(times_in, times->string());
    if (stamps.size() != trajectory.size()) {
      throw InputError("times file " + times->string() + " has " + std::to_string(stamps.size()) +
                       " times but " + path.string() + " has " +
                       std::to_string(trajectory.size()) + " poses");
    }
    for (size_t i = 0; i < stamps.size(); ++i) trajectory.poses[i].stamp_ns = stamps[i];
    trajectory.has_stamps = true;
  }
  return trajectory;
}

TrajectoryFormat DetectTrajectoryFormat(const std::filesystem::path& path) {
  std::ifstream in = OpenForReading(path, "trajectory file");
  LineReader reader(in, path.string());
  Line line;
  if (!reader.Next(&line)) {
    throw InputError(path.string() + ": no poses (the file is empty or only has comments)");
  }
  if (line.fields.size() == 8) return TrajectoryFormat::kTum;
  if (line.fields.size() == 12) return TrajectoryFormat::kKitti;
  reader.Fail(line, "cannot tell the trajectory format: the first data line has " +
                        std::to_string(line.fields.size()) +
                        " fields; TUM has 8 (t tx ty tz qx qy qz qw), KITTI 12 (3x4 matrix)");
}

Trajectory ReadTrajectory(const std::filesystem::path& path,
                          std::optional<TrajectoryFormat> format,
                          const std::optional<std::filesystem::path>& kitti_times,
                          const TrajectoryReadOptions& options) {
  if (!format) format = DetectTrajectoryFormat(path);
  if (*format == TrajectoryFormat::kTum) {
    if (kitti_times) {
      throw InputError("a times file applies to KITTI trajectories only, but " + path.string() +
                       " is read as TUM (it has its own times)");
    }
    return ReadTumTrajectory(path, options);
  }
  return ReadKittiTrajectory(path, kitti_times, options);
}

void WriteTumTrajectory(std::ostream& out, const Trajectory& trajectory) {
  out << "# t tx ty tz qx qy qz qw\n";
  std::string line;
  for (const StampedPose& pose : trajectory.poses) {
    line = FormatNsAsSeconds(pose.stamp_ns);
    const Eigen::Vector3d& t = pose.world_from_body.translation;
    const Eigen::Quaterniond& q = pose.world_from_body.rotation;
    for (const double value : {t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()}) {
      line += ' ';
      AppendShortest(&line, value);
    }
    line += '\n';
    out << line;
  }
}

void WriteTumTrajectory(const std::filesystem::path& path, const Trajectory& trajectory) {
  std::ofstream out = OpenForWriting(path);
  WriteTumTrajectory(out, trajectory);
  FinishWriting(out, path);
}

void WriteKittiTrajectory(std::ostream& out, const Trajectory& trajectory) {
  std::string line;
  for (const StampedPose& pose : trajectory.poses) {
    const Eigen::Matrix<double, 3, 4> matrix = pose.world_from_body.ToMatrix3x4();
    line.clear();
    for (int i = 0; i < 12; ++i) {
      if (i > 0) line += ' ';
      AppendShortest(&line, matrix(i / 4, i % 4));
    }
    line += '\n';
    out << line;
  }
}

void WriteKittiTrajectory(const std::filesystem::path& path, const Trajectory& trajectory) {
  std::ofstream out = OpenForWriting(path);
  WriteKittiTrajectory(out, trajectory);
  FinishWriting(out, path);
}

}  // namespace perennial::eval
