#include "perennial/map/map.h"

#include <algorithm>
#include <bit>
#include <cmath>

#include "perennial/common/error.h"

namespace perennial::map {

bool MapOptions::Check(std::string* why) const {
  if (!(grid_cell_m > 0.0) || !std::isfinite(grid_cell_m)) {
    if (why)
      *why = "grid_cell_m must be a positive finite length, got " + std::to_string(grid_cell_m);
    return false;
  }
  return true;
}

template <typename Records>
void Map::IdIndex::Build(const Records& records) {
  direct_.clear();
  sorted_.clear();
  if (records.empty()) return;
  int64_t lo = std::numeric_limits<int64_t>::max();
  int64_t hi = std::numeric_limits<int64_t>::min();
  for (const auto& r : records) {
    if (!r.id.valid()) continue;
    lo = std::min(lo, r.id.value());
    hi = std::max(hi, r.id.value());
  }
  if (lo > hi) return;
  const auto n = static_cast<int64_t>(records.size());
  // A direct table costs 4 bytes per id in range; allow it up to a few times the record count.
  if (hi - lo < 4 * n + 1024) {
    min_id_ = lo;
    direct_.assign(static_cast<size_t>(hi - lo + 1), kNoIndex);
    for (uint32_t i = 0; i < records.size(); ++i) {
      const auto& id = records[i].id;
      if (!id.valid()) continue;
      uint32_t& slot = direct_[static_cast<size_t>(id.value() - lo)];
      if (slot == kNoIndex) slot = i;  // duplicates are reported by CheckInvariants
    }
  } else {
    sorted_.reserve(records.size());
    for (uint32_t i = 0; i < records.size(); ++i) {
      if (records[i].id.valid()) sorted_.emplace_back(records[i].id.value(), i);
    }
    std::stable_sort(sorted_.begin(), sorted_.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
  }
}

uint32_t Map::IdIndex::Find(int64_t id) const {
  if (!direct_.empty()) {
    if (id < min_id_ || id - min_id_ >= static_cast<int64_t>(direct_.size())) return kNoIndex;
    return direct_[static_cast<size_t>(id - min_id_)];
  }
  const auto it = std::lower_bound(sorted_.begin(), sorted_.end(), id,
                                   [](const auto& e, int64_t v) { return e.first < v; });
  return it != sorted_.end() && it->first == id ? it->second : kNoIndex;
}

Map::Map() : Map(MapData{}) {}

Map::Map(MapData data, MapVersion version, const MapOptions& options)
    : data_(std::move(data)), version_(version), options_(options) {
  std::string why;
  if (!options_.Check(&why)) throw InputError("MapOptions: " + why);
  constexpr size_t kMaxRecords = kNoIndex - 1;
  if (data_.sessions.size() > kMaxRecords || data_.vertices.size() > kMaxRecords ||
      data_.landmarks.size() > kMaxRecords || data_.observations.size() > kMaxRecords ||
      data_.marks.size() > kMaxRecords) {
    throw InputError("map too large: more than 2^32-2 records of one kind");
  }
  session_index_.Build(data_.sessions);
  vertex_index_.Build(data_.vertices);
  landmark_index_.Build(data_.landmarks);

  const size_t num_landmarks = data_.landmarks.size();
  const size_t num_vertices = data_.vertices.size();
  std::vector<uint32_t> obs_landmark(data_.observations.size());
  std::vector<uint32_t> obs_vertex(data_.observations.size());
  obs_begin_.assign(num_landmarks + 1, 0);
  seen_begin_.assign(num_vertices + 1, 0);
  for (size_t i = 0; i < data_.observations.size(); ++i) {
    const Observation& o = data_.observations[i];
    obs_landmark[i] = LandmarkIndex(o.landmark);
    obs_vertex[i] = VertexIndex(o.vertex);
    if (obs_landmark[i] != kNoIndex) ++obs_begin_[obs_landmark[i] + 1];
    if (obs_landmark[i] != kNoIndex && obs_vertex[i] != kNoIndex) ++seen_begin_[obs_vertex[i] + 1];
  }
  for (size_t l = 0; l < num_landmarks; ++l) obs_begin_[l + 1] += obs_begin_[l];
  for (size_t v = 0; v < num_vertices; ++v) seen_begin_[v + 1] += seen_begin_[v];
  obs_of_landmark_.resize(obs_begin_.back());
  seen_landmarks_.resize(seen_begin_.back());
  {
    std::vector<uint32_t> obs_fill(obs_begin_.begin(), obs_begin_.end() - 1);
    std::vector<uint32_t> seen_fill(seen_begin_.begin(), seen_begin_.end() - 1);
    for (uint32_t i = 0; i < data_.observations.size(); ++i) {
      if (obs_landmark[i] == kNoIndex) continue;
      obs_of_landmark_[obs_fill[obs_landmark[i]]++] = i;
      if (obs_vertex[i] != kNoIndex) seen_landmarks_[seen_fill[obs_vertex[i]]++] = obs_landmark[i];
    }
  }
  // A vertex sees a landmark once even if several of its cameras observe it: deduplicate in place.
  {
    uint32_t write = 0;
    for (size_t v = 0; v < num_vertices; ++v) {
      const uint32_t b = seen_begin_[v];
      const uint32_t e = seen_begin_[v + 1];
      std::sort(seen_landmarks_.begin() + b, seen_landmarks_.begin() + e);
      seen_begin_[v] = write;
      for (uint32_t k = b; k < e; ++k) {
        if (k == b || seen_landmarks_[k] != seen_landmarks_[k - 1]) {
          seen_landmarks_[write++] = seen_landmarks_[k];
        }
      }
    }
    seen_begin_[num_vertices] = write;
    seen_landmarks_.resize(write);
    seen_landmarks_.shrink_to_fit();
  }

  mark_begin_.assign(num_landmarks + 1, 0);
  std::vector<uint32_t> mark_landmark(data_.marks.size());
  for (size_t i = 0; i < data_.marks.size(); ++i) {
    mark_landmark[i] = LandmarkIndex(data_.marks[i].landmark);
    if (mark_landmark[i] != kNoIndex) ++mark_begin_[mark_landmark[i] + 1];
  }
  for (size_t l = 0; l < num_landmarks; ++l) mark_begin_[l + 1] += mark_begin_[l];
  marks_of_landmark_.resize(mark_begin_.back());
  {
    std::vector<uint32_t> fill(mark_begin_.begin(), mark_begin_.end() - 1);
    for (uint32_t i = 0; i < data_.marks.size(); ++i) {
      if (mark_landmark[i] != kNoIndex) marks_of_landmark_[fill[mark_landmark[i]]++] = i;
    }
  }

  // Z_l = sessions of the landmark's observations (through their vertices) union its marks.
  z_begin_.assign(num_landmarks + 1, 0);
  z_sessions_.reserve(num_landmarks * 2);
  landmarks_per_session_.assign(data_.sessions.size(), 0);
  std::vector<SessionId> scratch;
  for (uint32_t l = 0; l < num_landmarks; ++l) {
    scratch.clear();
    for (const uint32_t o : ObservationsOf(l)) {
      if (obs_vertex[o] != kNoIndex) scratch.push_back(data_.vertices[obs_vertex[o]].session);
    }
    for (const uint32_t m : MarksOf(l)) scratch.push_back(data_.marks[m].session);
    std::sort(scratch.begin(), scratch.end());
    scratch.erase(std::unique(scratch.begin(), scratch.end()), scratch.end());
    for (const SessionId s : scratch) {
      const uint32_t si = SessionIndex(s);
      if (si != kNoIndex) ++landmarks_per_session_[si];
    }
    z_sessions_.insert(z_sessions_.end(), scratch.begin(), scratch.end());
    z_begin_[l + 1] = static_cast<uint32_t>(z_sessions_.size());
  }
  z_sessions_.shrink_to_fit();

  std::vector<Eigen::Vector3d> positions;
  positions.reserve(num_vertices);
  for (const Vertex& v : data_.vertices) positions.push_back(v.map_from_body.translation);
  grid_ = VertexGrid(positions, options_.grid_cell_m);
}

MapData Map::ReleaseData() && {
  MapData out = std::move(data_);
  *this = Map();
  return out;
}

uint32_t Map::SessionIndex(SessionId id) const { return session_index_.Find(id.value()); }
uint32_t Map::VertexIndex(VertexId id) const { return vertex_index_.Find(id.value()); }
uint32_t Map::LandmarkIndex(LandmarkId id) const { return landmark_index_.Find(id.value()); }

const Session* Map::FindSession(SessionId id) const {
  const uint32_t i = SessionIndex(id);
  return i == kNoIndex ? nullptr : &data_.sessions[i];
}
const Vertex* Map::FindVertex(VertexId id) const {
  const uint32_t i = VertexIndex(id);
  return i == kNoIndex ? nullptr : &data_.vertices[i];
}
const Landmark* Map::FindLandmark(LandmarkId id) const {
  const uint32_t i = LandmarkIndex(id);
  return i == kNoIndex ? nullptr : &data_.landmarks[i];
}

std::span<const SessionId> Map::SessionsObserving(uint32_t landmark_index) const {
  return {z_sessions_.data() + z_begin_[landmark_index],
          z_sessions_.data() + z_begin_[landmark_index + 1]};
}
std::span<const uint32_t> Map::ObservationsOf(uint32_t landmark_index) const {
  return {obs_of_landmark_.data() + obs_begin_[landmark_index],
          obs_of_landmark_.data() + obs_begin_[landmark_index + 1]};
}
std::span<const uint32_t> Map::MarksOf(uint32_t landmark_index) const {
  return {marks_of_landmark_.data() + mark_begin_[landmark_index],
          marks_of_landmark_.data() + mark_begin_[landmark_index + 1]};
}
std::span<const uint32_t> Map::LandmarksObservedFrom(uint32_t vertex_index) const {
  return {seen_landmarks_.data() + seen_begin_[vertex_index],
          seen_landmarks_.data() + seen_begin_[vertex_index + 1]};
}

uint64_t Map::TotalObservationCount(uint32_t landmark_index) const {
  uint64_t total = ObservationsOf(landmark_index).size();
  for (const uint32_t m : MarksOf(landmark_index)) total += data_.marks[m].count;
  return total;
}

size_t Map::LandmarksObservedIn(SessionId session) const {
  const uint32_t i = SessionIndex(session);
  return i == kNoIndex ? 0 : landmarks_per_session_[i];
}

std::vector<uint32_t> Map::VerticesWithin(const Eigen::Vector3d& position_in_map,
                                          double radius_m) const {
  std::vector<uint32_t> out;
  grid_.Query(position_in_map, radius_m, &out);
  return out;
}

std::vector<uint32_t> Map::CandidateLandmarkIndices(const Eigen::Vector3d& position_in_map,
                                                    double radius_m) const {
  std::vector<uint32_t> vertices;
  grid_.Query(position_in_map, radius_m, &vertices);
  // A bit per landmark deduplicates the union and yields it sorted; clearing it costs
  // num_landmarks / 8 bytes, far below the cost of sorting the union.
  std::vector<uint64_t> seen((data_.landmarks.size() + 63) / 64, 0);
  size_t count = 0;
  for (const uint32_t v : vertices) {
    for (const uint32_t l : LandmarksObservedFrom(v)) {
      uint64_t& word = seen[l >> 6];
      const uint64_t bit = uint64_t{1} << (l & 63);
      count += (word & bit) == 0;
      word |= bit;
    }
  }
  std::vector<uint32_t> out;
  out.reserve(count);
  for (size_t w = 0; w < seen.size(); ++w) {
    uint64_t word = seen[w];
    while (word != 0) {
      out.push_back(static_cast<uint32_t>(w * 64 + static_cast<size_t>(std::countr_zero(word))));
      word &= word - 1;
    }
  }
  return out;
}

std::vector<LandmarkId> Map::CandidateLandmarks(const Eigen::Vector3d& position_in_map,
                                                double radius_m) const {
  std::vector<LandmarkId> out;
  for (const uint32_t l : CandidateLandmarkIndices(position_in_map, radius_m)) {
    out.push_back(data_.landmarks[l].id);
  }
  return out;
}

}  // namespace perennial::map
