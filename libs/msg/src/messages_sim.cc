#include "perennial/msg/messages_sim.h"

#include <set>
#include <string>

#include "perennial/common/error.h"
#include "perennial/msg/cdr.h"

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
  w.Write<std::int64_t>(m.header.stamp_ns);
  w.WriteString(m.header.frame_id);
  w.WriteString(m.vehicle_id);
  w.Write<std::uint64_t>(m.frame_index);
  w.WriteSequenceLength(m.cameras.size());
  for (const CameraAssociations& c : m.cameras) Put(w, c);
}
void Get(CdrReader& r, FeatureAssociations* m) {
  m->header.stamp_ns = r.Read<std::int64_t>("Header.stamp_ns");
  m->header.frame_id = r.ReadString("Header.frame_id");
  m->vehicle_id = r.ReadString("FeatureAssociations.vehicle_id");
  m->frame_index = r.Read<std::uint64_t>("FeatureAssociations.frame_index");
  // Smallest camera: index + one sequence length = 8 bytes.
  const std::uint32_t n = r.ReadSequenceLength(8, "FeatureAssociations.cameras");
  m->cameras.resize(n);
  for (CameraAssociations& c : m->cameras) Get(r, &c);
}

template <typename T>
T DecodeValidated(std::span<const std::uint8_t> bytes) {
  CdrReader r(bytes);
  T message;
  Get(r, &message);
  r.ExpectEnd(MessageTraits<T>::kTypeName);
  Validate(message);
  return message;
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
  if (m.vehicle_id.empty()) throw InputError("FeatureAssociations: vehicle_id is empty");
  std::set<std::uint32_t> indices;
  for (const CameraAssociations& c : m.cameras) {
    Validate(c);
    if (!indices.insert(c.camera_index).second) {
      throw InputError("FeatureAssociations: camera_index " + std::to_string(c.camera_index) +
                       " appears twice");
    }
  }
}

std::vector<std::uint8_t> Encode(const CameraAssociations& m) {
  Validate(m);
  CdrWriter w(16 + 8 * m.count());
  Put(w, m);
  return w.Finish();
}

std::vector<std::uint8_t> Encode(const FeatureAssociations& m) {
  Validate(m);
  std::size_t reserve = 64 + m.vehicle_id.size() + m.header.frame_id.size();
  for (const CameraAssociations& c : m.cameras) reserve += 16 + 8 * c.count();
  CdrWriter w(reserve);
  Put(w, m);
  return w.Finish();
}

template <>
CameraAssociations Decode<CameraAssociations>(std::span<const std::uint8_t> bytes) {
  return DecodeValidated<CameraAssociations>(bytes);
}
template <>
FeatureAssociations Decode<FeatureAssociations>(std::span<const std::uint8_t> bytes) {
  return DecodeValidated<FeatureAssociations>(bytes);
}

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
