#include "perennial/localization/landmark_set.h"

#include <string>

#include "perennial/common/error.h"

namespace perennial::localization {

void LandmarkSet::Check(std::string_view what) const {
  const std::string where(what);
  if (positions.size() != ids.size()) {
    throw InputError(where + ": " + std::to_string(ids.size()) + " landmark ids but " +
                     std::to_string(positions.size()) + " positions");
  }
  if (descriptors.size() != ids.size() * descriptor_bytes) {
    throw InputError(where + ": " + std::to_string(descriptors.size()) + " descriptor bytes for " +
                     std::to_string(ids.size()) + " landmarks of " + std::to_string(descriptor_bytes) + " bytes");
  }
  if (!ids.empty() && descriptor_bytes == 0) throw InputError(where + ": landmarks without descriptors");
  for (size_t i = 0; i < positions.size(); ++i) {
    if (!positions[i].allFinite()) {
      throw InputError(where + ": landmark " + std::to_string(ids[i].value()) + " has a non-finite position");
    }
  }
}

}  // namespace perennial::localization
