#include "perennial/features/guided_matching.h"

#include <algorithm>
#include <cmath>

#include "hamming_kernel.h"
#include "perennial/common/error.h"

namespace perennial::features {

bool GuidedMatchOptions::Check(std::string* why) const {
  auto fail = [why](const char* reason) {
    if (why != nullptr) *why = std::string("GuidedMatchOptions: ") + reason;
    return false;
  };
  if (!(radius_px > 0.0) || !std::isfinite(radius_px)) {
    return fail("radius_px must be a finite number > 0");
  }
  if (!(ratio > 0.0 && ratio <= 1.0)) return fail("ratio must be in (0, 1]");
  if (!(max_distance_fraction > 0.0 && max_distance_fraction <= 1.0)) {
    return fail("max_distance_fraction must be in (0, 1]");
  }
  return true;
}

GuidedMatcher::GuidedMatcher(const msg::CameraFeatures& features, double cell_size_px)
    : features_(&features), cell_size_(cell_size_px) {
  msg::Validate(features);
  if (!(cell_size_px > 0.0) || !std::isfinite(cell_size_px)) {
    throw InputError("GuidedMatcher: cell_size_px must be a finite number > 0");
  }
  const std::size_t n = features.count();
  if (n == 0) return;
  double max_x = features.x[0];
  double max_y = features.y[0];
  min_x_ = max_x;
  min_y_ = max_y;
  for (std::size_t i = 0; i < n; ++i) {
    min_x_ = std::min(min_x_, static_cast<double>(features.x[i]));
    min_y_ = std::min(min_y_, static_cast<double>(features.y[i]));
    max_x = std::max(max_x, static_cast<double>(features.x[i]));
    max_y = std::max(max_y, static_cast<double>(features.y[i]));
  }
  // A grid much finer than the keypoints are dense only costs memory: at most ~4 cells each.
  const double area = std::max(1.0, (max_x - min_x_ + 1.0) * (max_y - min_y_ + 1.0));
  cell_size_ = std::max(cell_size_, std::sqrt(area / (4.0 * static_cast<double>(n) + 16.0)));
  cols_ = static_cast<int>((max_x - min_x_) / cell_size_) + 1;
  rows_ = static_cast<int>((max_y - min_y_) / cell_size_) + 1;
  std::vector<std::uint32_t> cell(n);
  cell_start_.assign(static_cast<std::size_t>(cols_) * rows_ + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const int c = std::min(cols_ - 1, static_cast<int>((features.x[i] - min_x_) / cell_size_));
    const int r = std::min(rows_ - 1, static_cast<int>((features.y[i] - min_y_) / cell_size_));
    cell[i] = static_cast<std::uint32_t>(r * cols_ + c);
    ++cell_start_[cell[i] + 1];
  }
  for (std::size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
  keypoints_by_cell_.resize(n);
  std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t i = 0; i < n; ++i) keypoints_by_cell_[fill[cell[i]]++] = static_cast<std::uint32_t>(i);
  xy_by_cell_.resize(n);
  for (std::size_t j = 0; j < n; ++j) {
    const std::uint32_t k = keypoints_by_cell_[j];
    xy_by_cell_[j] = {static_cast<double>(features.x[k]), static_cast<double>(features.y[k])};
  }
}

void GuidedMatcher::KeypointsNear(const Eigen::Vector2d& center, double radius,
                                  std::vector<std::uint32_t>* out) const {
  out->clear();
  if (keypoints_by_cell_.empty() || !center.allFinite() || !(radius >= 0.0)) return;
  const double x0 = (center.x() - radius - min_x_) / cell_size_;
  const double x1 = (center.x() + radius - min_x_) / cell_size_;
  const double y0 = (center.y() - radius - min_y_) / cell_size_;
  const double y1 = (center.y() + radius - min_y_) / cell_size_;
  if (x1 < 0.0 || y1 < 0.0 || x0 >= cols_ || y0 >= rows_) return;
  const int c0 = std::max(0, static_cast<int>(std::floor(x0)));
  const int c1 = std::min(cols_ - 1, static_cast<int>(std::floor(x1)));
  const int r0 = std::max(0, static_cast<int>(std::floor(y0)));
  const int r1 = std::min(rows_ - 1, static_cast<int>(std::floor(y1)));
  const double r2 = radius * radius;
  // Cells c0..c1 of a grid row are consecutive in the cell order, so their keypoints are one
  // range, scanned with their coordinates laid out beside them.
  for (int r = r0; r <= r1; ++r) {
    const std::size_t row = static_cast<std::size_t>(r) * cols_;
    const std::uint32_t end = cell_start_[row + c1 + 1];
    for (std::uint32_t j = cell_start_[row + c0]; j < end; ++j) {
      const double dx = xy_by_cell_[j][0] - center.x();
      const double dy = xy_by_cell_[j][1] - center.y();
      if (dx * dx + dy * dy <= r2) out->push_back(keypoints_by_cell_[j]);
    }
  }
}

std::vector<Match> GuidedMatcher::FindMatches(std::span<const Eigen::Vector2d> predicted,
                                              std::span<const std::uint8_t> landmark_descriptors,
                                              std::uint32_t descriptor_bytes,
                                              const GuidedMatchOptions& options) const {
  std::string why;
  if (!options.Check(&why)) throw InputError(why);
  internal::RequireSameSize(features_->descriptor_bytes, descriptor_bytes, "GuidedMatcher");
  const std::size_t landmarks =
      internal::RowCount(landmark_descriptors, descriptor_bytes, "GuidedMatcher landmarks");
  if (landmarks != predicted.size()) {
    throw InputError("GuidedMatcher: " + std::to_string(predicted.size()) +
                     " predicted pixels for " + std::to_string(landmarks) +
                     " landmark descriptors");
  }
  const auto max_distance = static_cast<std::uint32_t>(
      std::floor(options.max_distance_fraction * 8.0 * descriptor_bytes));
  std::vector<Match> matches;
  std::vector<std::uint32_t> near;
  for (std::size_t l = 0; l < landmarks; ++l) {
    KeypointsNear(predicted[l], options.radius_px, &near);
    if (near.empty()) continue;
    const std::uint8_t* descriptor = landmark_descriptors.data() + l * descriptor_bytes;
    Neighbor best;
    Neighbor second;
    for (std::uint32_t k : near) {
      const std::uint32_t d = internal::Hamming(
          descriptor, features_->descriptors.data() + std::size_t{k} * descriptor_bytes,
          descriptor_bytes);
      if (d < best.distance || (d == best.distance && k < best.train)) {
        second = best;
        best = {k, d};
      } else if (d < second.distance) {
        second = {k, d};
      }
    }
    if (best.distance > max_distance) continue;
    if (options.ratio < 1.0 && second.train != Neighbor::kNone &&
        !(best.distance < options.ratio * second.distance)) {
      continue;
    }
    matches.push_back({best.train, static_cast<std::uint32_t>(l), best.distance});
  }
  std::sort(matches.begin(), matches.end(), [](const Match& a, const Match& b) {
    if (a.query != b.query) return a.query < b.query;
    if (a.distance != b.distance) return a.distance < b.distance;
    return a.train < b.train;
  });
  if (options.unique_keypoint) {
    matches.erase(std::unique(matches.begin(), matches.end(),
                              [](const Match& a, const Match& b) { return a.query == b.query; }),
                  matches.end());
  }
  return matches;
}

}  // namespace perennial::features
