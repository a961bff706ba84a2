#include "perennial/msg/messages_sim.h"

#include <set>
#include <string>

#include "codec.h"
#include "perennial/common/error.h"

namespace perennial::msg {
namespace {

void Put(CdrWriter& w, const CameraAssociations& m) {
  w.Write<std::uint32_t>(m.camera_index);
  w.WriteSequence(m.landmark_ids);
}
void Get(CdrReader& r, CameraAssociations* m) {
  m->camera_index = r.Read<std::uint32_t>("CameraAssociations.camera_index");
  m->landmark_ids = r.ReadSequence<std::int64_t>("CameraAssociations.landmark_ids");
}

void Put(CdrWriter& w, const FeatureAssociations& m) {
  Put(w, m.header);
  w.WriteString(m.vehicle_id);
  w.Write<std::uint64_t>(m.frame_index);
  w.WriteSequenceLength(m.cameras.size());
  for (const CameraAssociations& c : m.cameras) Put(w, c);
}
void Get(CdrReader& r, FeatureAssociations* m) {
  Get(r, &m->header);
  m->vehicle_id = r.ReadString("FeatureAssociations.vehicle_id");
  m->frame_index = r.Read<std::uint64_t>("FeatureAssociations.frame_index");
  // Smallest camera: index + one sequence length = 8 bytes.
  const std::uint32_t n = r.ReadSequenceLength(8, "FeatureAssociations.cameras");
  m->cameras.resize(n);
  for (CameraAssociations& c : m->cameras) Get(r, &c);
}

// A capacity hint for FeatureAssociations' encoding.
std::size_t FeatureAssociationsBytes(const FeatureAssociations& m) {
  std::size_t bytes = 64 + m.vehicle_id.size() + m.header.frame_id.size();
  for (const CameraAssociations& c : m.cameras) bytes += 16 + 8 * c.count();
  return bytes;
}

}  // namespace

void Validate(const CameraAssociations& m) {
  for (std::size_t i = 0; i < m.landmark_ids.size(); ++i) {
    if (m.landmark_ids[i] < CameraAssociations::kClutterLandmark) {
      throw InputError("CameraAssociations[" + std::to_string(m.camera_index) + "]: landmark_ids[" +
                       std::to_string(i) + "] is " + std::to_string(m.landmark_ids[i]) +
                       " (ids are >= 0, or -1 for clutter)");
    }
  }
}

void Validate(const FeatureAssociations& m) {
  RequireNotEmpty(m.vehicle_id, "FeatureAssociations", "vehicle_id");
  std::set<std::uint32_t> indices;
  for (const CameraAssociations& c : m.cameras) {
    Validate(c);
    if (!indices.insert(c.camera_index).second) {
      throw InputError("FeatureAssociations: camera_index " + std::to_string(c.camera_index) +
                       " appears twice");
    }
  }
}

PERENNIAL_MSG_DEFINE_CODEC(CameraAssociations, 16 + 8 * m.count())
PERENNIAL_MSG_DEFINE_CODEC(FeatureAssociations, FeatureAssociationsBytes(m))

void CheckParallel(const FeatureFrame& frame, const FeatureAssociations& associations) {
  const std::string where = "FeatureAssociations of frame " + std::to_string(frame.frame_index);
  if (associations.vehicle_id != frame.vehicle_id ||
      associations.frame_index != frame.frame_index ||
      associations.header.stamp_ns != frame.header.stamp_ns) {
    throw InputError(where + ": vehicle, frame index or stamp differ from the FeatureFrame's");
  }
  if (associations.cameras.size() != frame.cameras.size()) {
    throw InputError(where + ": " + std::to_string(associations.cameras.size()) +
                     " cameras for " + std::to_string(frame.cameras.size()));
  }
  for (std::size_t i = 0; i < frame.cameras.size(); ++i) {
    const CameraFeatures& f = frame.cameras[i];
    const CameraAssociations& a = associations.cameras[i];
    if (a.camera_index != f.camera_index || a.count() != f.count()) {
      throw InputError(where + ": camera " + std::to_string(f.camera_index) + " has " +
                       std::to_string(f.count()) + " keypoints but " + std::to_string(a.count()) +
                       " associations");
    }
  }
}

}  // namespace perennial::msg
