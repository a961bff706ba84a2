#pragma once
// Landmarks as the pose tracker matches against them: id, position in the map frame and one
// descriptor each, column-wise.
#include <Eigen/Core>
#include <cstdint>
#include <string_view>
#include <vector>

#include "perennial/map/types.h"

namespace perennial::localization {

struct LandmarkSet {
  uint32_t descriptor_bytes = 0;
  std::vector<map::LandmarkId> ids;
  std::vector<Eigen::Vector3d> positions;  // parallel to ids
  std::vector<uint8_t> descriptors;        // ids.size() * descriptor_bytes, landmark after landmark

  size_t size() const { return ids.size(); }
  bool empty() const { return ids.empty(); }
  // Throws InputError when the parallel arrays disagree in size or a position is not finite.
  void Check(std::string_view what) const;
};

}  // namespace perennial::localization
