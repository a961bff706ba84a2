#pragma once
// Keypoints and binary descriptors from camera images, as the msg::CameraFeatures the pose solver
// and the map builder consume (the same message the simulator writes).
//
// The default pair, ORB keypoints with BRISK descriptors (512 bits, 64 bytes), was chosen by
// measurement on the shared real data (bench_features_choice; table in bench/features/README.md):
// features of consecutive KITTI 07 frames and of EuRoC V1_01 stereo pairs (500 spread keypoints),
// matched by brute force with the default ratio test, each match checked against the true
// relative pose (2 px epipolar threshold; random keypoint pairs pass it 1.3-2 % of the time).
// Of the pairs that run in tens of milliseconds, ORB+BRISK gave the most inliers on both sets
// (186 per KITTI pair, 131 per EuRoC pair, against 154 and 119 for ORB+ORB) at an inlier ratio
// within 1.5 points of ORB+ORB (0.91 / 0.89) and about the same time, and its 512-bit descriptor
// is the simulator's size, so simulated and real maps share one descriptor size. BRISK keypoints
// were about 3 times slower; AKAZE was the most accurate (0.97, 250 inliers) but 20-25 times
// slower (hundreds of ms per image), too slow for the online front-end. FREAK is not in Debian's
// OpenCV (no xfeatures2d module), so it was not a candidate.
//
// Spread over the image: the detector is asked for several times the budget, then keypoints are
// taken in rounds over a grid of cells, the strongest remaining one of every cell per round, until
// the budget is reached. Textured cells still give more than one keypoint when others are empty,
// but no corner of the image can take the whole budget.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "perennial/msg/messages.h"

namespace perennial::features {

enum class Detector : std::uint8_t {
  kOrb,    // FAST corners on an image pyramid, ranked by the Harris score, oriented
  kBrisk,  // AGAST corners in scale space
  kAkaze,  // Hessian extrema in a nonlinear scale space
};

enum class Descriptor : std::uint8_t {
  kOrb,    // rBRIEF, 256 bits (32 bytes)
  kBrisk,  // BRISK sampling pattern, 512 bits (64 bytes)
  kAkaze,  // MLDB, 486 bits (61 bytes); needs Detector::kAkaze keypoints
};

std::string_view DetectorName(Detector detector);      // "orb", "brisk", "akaze"
std::string_view DescriptorName(Descriptor descriptor);  // "orb", "brisk", "akaze"
// Inverse of the names above; throws InputError naming the accepted names.
Detector ParseDetector(std::string_view name);
Descriptor ParseDescriptor(std::string_view name);
// Bytes per descriptor: 32, 64 or 61.
std::uint32_t DescriptorBytes(Descriptor descriptor);

// The default keypoint budget is per rig, split evenly over its cameras, so that the pose solver
// sees about as many keypoints whatever the rig: 500 a camera on the paper's four fish-eyes, 1000
// on a stereo pair, 2000 on one camera. A budget per image (500, chosen on the four-camera
// simulation) starved one-camera rigs: KITTI 07 (map ::2, localize 1::2) localized at 16.5 mm
// with 500 and 9.3 mm with 2000; EuRoC V1_01's stereo pair, which the choice did not use, at
// 1.07 mm with 500 a camera and 0.93 mm with 1000 (bench notes of issue 13).
inline constexpr int kKeypointsPerRig = 2000;

struct ExtractorOptions {
  Detector detector = Detector::kOrb;
  Descriptor descriptor = Descriptor::kBrisk;
  // At most this many keypoints per image (fewer on images without enough texture).
  int max_keypoints = 500;
  // When > 0, the images of a rig of n cameras get ceil(keypoints_per_rig / n) each instead of
  // max_keypoints: ForRig below, which the extraction of a sortie and the camera front-end apply.
  // 0: max_keypoints per image whatever the rig.
  int keypoints_per_rig = kKeypointsPerRig;
  // The detector is asked for oversampling * max_keypoints candidates, which the grid then thins.
  // ORB keeps its candidates by Harris score over the whole image: at 3 times the budget the
  // right third of KITTI 07 frame 0 (a textured market stall, but lower contrast than the trees on
  // the left) got no keypoint at all; at 20 times every region of an 8x4 grid has some.
  double oversampling = 20.0;
  // Cell side of the spreading grid in pixels; 0 picks it so that the image has about
  // max_keypoints / 2 cells (two keypoints per cell on an evenly textured image).
  int cell_size_px = 0;
  // ORB: FAST threshold and pyramid; low enough that dim images still yield the budget.
  int orb_fast_threshold = 12;
  int orb_levels = 8;
  double orb_scale_factor = 1.2;
  // BRISK detector: AGAST threshold and octaves.
  int brisk_threshold = 20;
  int brisk_octaves = 3;
  // AKAZE detector response threshold.
  double akaze_threshold = 0.0005;

  // False, with the reason in `why`, for a budget below 1, oversampling below 1, a negative cell
  // size, out-of-range detector parameters, or an AKAZE descriptor on non-AKAZE keypoints.
  bool Check(std::string* why) const;
};

// `options` for the images of a rig of `cameras` cameras: max_keypoints set from keypoints_per_rig
// when it is > 0 (ceil(keypoints_per_rig / cameras), at least 1), unchanged otherwise.
ExtractorOptions ForRig(ExtractorOptions options, std::size_t cameras);

// Detects and describes keypoints. Not thread-safe (OpenCV's detectors keep state); use one
// extractor per thread. Deterministic: the same image gives the same features.
class FeatureExtractor {
 public:
  // Throws InputError with the reason from ExtractorOptions::Check.
  explicit FeatureExtractor(const ExtractorOptions& options = {});
  ~FeatureExtractor();
  FeatureExtractor(FeatureExtractor&&) noexcept;
  FeatureExtractor& operator=(FeatureExtractor&&) noexcept;

  const ExtractorOptions& options() const;
  std::uint32_t descriptor_bytes() const;

  // Features of one image: mono8 is used as is, rgb8/bgr8/rgba8/bgra8 are converted to grey and
  // mono16 is scaled to 8 bits. Keypoints come strongest-first within each grid round, with x, y
  // (pixels, (0, 0) the centre of the top-left pixel), size (diameter, pixels), angle (degrees),
  // response, and their descriptors. An image too small or too flat for the detector gives no
  // keypoints (not an error). Throws InputError when the image does not validate (msg::Validate).
  msg::CameraFeatures Extract(const msg::Image& image, std::uint32_t camera_index = 0);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Reads an 8-bit grey or colour image file (PNG, JPEG, ...) as a msg::Image (mono8 or bgr8).
// Throws NotFoundError when the file is missing and InputError when it does not decode.
msg::Image ReadImageFile(const std::filesystem::path& path);

}  // namespace perennial::features
