#pragma once
// Projection-guided matching: with a pose prior, every selected landmark has a predicted pixel in a
// camera; it is matched only against the keypoints of that camera within a search radius of the
// prediction, by Hamming distance. A grid over the keypoints makes the radius query cost
// proportional to the keypoints near the prediction, not to all of them.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "perennial/features/matching.h"
#include "perennial/msg/messages.h"

namespace perennial::features {

struct GuidedMatchOptions {
  // Keypoints farther than this from the predicted pixel are not considered (pixels, inclusive).
  double radius_px = 15.0;
  // Reject matches farther than this fraction of the descriptor's bits.
  double max_distance_fraction = 0.25;
  // Ratio test among the keypoints inside the radius: best < ratio * second best; 1 disables it.
  // Inside a small radius the competitors are few, so the test is looser than for global matching.
  double ratio = 0.9;
  // Keep at most one landmark per keypoint (the closest in Hamming distance; ties to the lower
  // landmark row).
  bool unique_keypoint = true;

  // False, with the reason, when radius_px is not finite and > 0, or ratio or
  // max_distance_fraction are not in (0, 1].
  bool Check(std::string* why) const;
};

// Borrows the features (they must outlive the matcher) and builds a grid over their keypoints.
class GuidedMatcher {
 public:
  // cell_size_px: side of the grid cells; about the search radius is a good choice. Throws
  // InputError when the features do not validate (msg::Validate) or cell_size_px <= 0.
  explicit GuidedMatcher(const msg::CameraFeatures& features, double cell_size_px = 16.0);

  // Indices of the keypoints within `radius` pixels of `center` (inclusive), in no set order.
  void KeypointsNear(const Eigen::Vector2d& center, double radius,
                     std::vector<std::uint32_t>* out) const;

  // Matches landmark i (predicted pixel predicted[i], descriptor row i of landmark_descriptors)
  // against the keypoints near its prediction. A prediction with a non-finite coordinate is
  // skipped (a landmark not visible in this camera). Match::query is the keypoint, Match::train
  // the landmark row; sorted by keypoint. Throws InputError when predicted.size() differs from
  // the number of descriptor rows, or descriptor_bytes differs from the features'.
  std::vector<Match> FindMatches(std::span<const Eigen::Vector2d> predicted,
                                 std::span<const std::uint8_t> landmark_descriptors,
                                 std::uint32_t descriptor_bytes,
                                 const GuidedMatchOptions& options = {}) const;

 private:
  const msg::CameraFeatures* features_;
  double cell_size_;
  int cols_ = 0;
  int rows_ = 0;
  double min_x_ = 0.0;
  double min_y_ = 0.0;
  // Keypoint indices sorted by cell; cell c holds entries [cell_start_[c], cell_start_[c + 1]).
  std::vector<std::uint32_t> cell_start_;
  std::vector<std::uint32_t> keypoints_by_cell_;
  std::vector<std::array<double, 2>> xy_by_cell_;  // their pixels, in the same order
};

}  // namespace perennial::features
