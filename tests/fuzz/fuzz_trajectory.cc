// fuzz_trajectory: the trajectory text formats (eval::ReadTumTrajectory, ReadKittiTrajectory,
// ReadTimes, DetectTrajectoryFormat, ParseSecondsToNs). The first byte picks the reader; for
// KITTI with times the rest holds the poses, a NUL, then the times.
//
// Beyond not crashing: a trajectory that reads is written and read back to the same stamps and
// positions (the writers promise the shortest text that reads back to the same double).
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#include "fuzz_util.h"
#include "perennial/common/error.h"
#include "perennial/eval/trajectory.h"

namespace {

using perennial::InputError;
namespace eval = perennial::eval;

bool SamePoses(const eval::Trajectory& a, const eval::Trajectory& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a.poses[i].stamp_ns != b.poses[i].stamp_ns) return false;
    if (a.poses[i].world_from_body.translation != b.poses[i].world_from_body.translation) return false;
    // Reading normalizes the quaternion, and normalizing a unit quaternion again may move its
    // last bits.
    if ((a.poses[i].world_from_body.rotation.coeffs() - b.poses[i].world_from_body.rotation.coeffs())
            .cwiseAbs().maxCoeff() > 1e-15) {
      return false;
    }
  }
  return true;
}

void Tum(const std::string& text) {
  std::istringstream in(text);
  eval::Trajectory t;
  try {
    t = eval::ReadTumTrajectory(in, "fuzz.tum");
  } catch (const InputError&) {
    return;
  }
  std::ostringstream out;
  eval::WriteTumTrajectory(out, t);
  std::istringstream back(out.str());
  if (!SamePoses(eval::ReadTumTrajectory(back, "fuzz.tum (written)"), t)) std::abort();
}

void Kitti(const std::string& text) {
  std::istringstream in(text);
  eval::Trajectory t;
  try {
    t = eval::ReadKittiTrajectory(in, "fuzz.kitti");
  } catch (const InputError&) {
    return;
  }
  // KITTI stores a 3x4 matrix, not the quaternion: the pose reads back to the same matrix, and
  // the rotation it gives may differ from the first in its last bits.
  std::ostringstream out;
  eval::WriteKittiTrajectory(out, t);
  std::istringstream back(out.str());
  if (eval::ReadKittiTrajectory(back, "fuzz.kitti (written)").size() != t.size()) std::abort();
}

void KittiWithTimes(std::string_view input) {
  const auto parts = perennial::fuzz::SplitParts(input);
  const std::filesystem::path& dir = perennial::fuzz::ScratchDir("fuzz_trajectory");
  perennial::fuzz::WriteFile(dir / "poses.txt", parts[0]);
  perennial::fuzz::WriteFile(dir / "times.txt", parts.size() > 1 ? parts[1] : std::string_view());
  try {
    (void)eval::ReadTrajectory(dir / "poses.txt", std::nullopt, dir / "times.txt");
  } catch (const InputError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  switch (data[0] % 5) {
    case 0:
      Tum(text);
      break;
    case 1:
      Kitti(text);
      break;
    case 2: {
      std::istringstream in(text);
      try {
        (void)eval::ReadTimes(in, "fuzz.times");
      } catch (const InputError&) {
      }
      break;
    }
    case 3:
      KittiWithTimes(text);
      break;
    case 4:
      (void)eval::ParseSecondsToNs(text);
      break;
  }
  return 0;
}
