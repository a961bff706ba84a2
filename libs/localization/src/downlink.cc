#include "perennial/localization/downlink.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <unordered_set>

#include "perennial/common/error.h"
#include "perennial/localization/landmark_selector.h"

namespace perennial::localization {
namespace {

// The LEB128 length of one value.
size_t VarintBytes(uint64_t v) {
  size_t n = 1;
  while (v >= 0x80) {
    v >>= 7;
    ++n;
  }
  return n;
}

// The packed size of ascending ids (msg/packed_ids.h: the first id, then each gap minus one).
size_t PackedBytes(const std::vector<map::LandmarkId>& ids) {
  size_t n = 0;
  int64_t previous = -1;
  for (const map::LandmarkId id : ids) {
    n += VarintBytes(static_cast<uint64_t>(id.value() - previous - 1));
    previous = id.value();
  }
  return n;
}

bool IsAscending(const std::vector<map::LandmarkId>& ids) {
  for (size_t i = 1; i < ids.size(); ++i) {
    if (!(ids[i - 1].value() < ids[i].value())) return false;
  }
  return true;
}

std::string IdText(map::LandmarkId id) { return std::to_string(id.value()); }

}  // namespace

size_t CacheUpdate::CostBytes() const {
  // Each sequence's 4-byte length is in kFixedBytes; the float positions align to 4 bytes after
  // the packed ids (at most 3 bytes of padding).
  return DownlinkEncoder::kFixedBytes + PackedBytes(evicted) + PackedBytes(records.ids) + 3 +
         records.size() * (3 * sizeof(float) + records.descriptor_bytes) + PackedBytes(removed) +
         PackedBytes(added);
}

Eigen::Vector3d DownlinkPosition(const Eigen::Vector3d& p) {
  // Through a volatile float: GCC 12.2 at -O3 vectorizes {(double)(float)x, (double)(float)y,
  // (double)(float)z} into a plain copy of x and y (the rounding dropped; only z is rounded), in
  // Eigen's constructor as in p.cast<float>().cast<double>(). Downlink tests catch it.
  Eigen::Vector3d out;
  for (int i = 0; i < 3; ++i) {
    volatile float f = static_cast<float>(p[i]);
    out[i] = f;
  }
  return out;
}

uint64_t RecordHash(const Eigen::Vector3d& position, std::span<const uint8_t> descriptor) {
  // FNV-1a over the float32 position's bytes and the descriptor.
  uint64_t h = 0xcbf29ce484222325ULL;
  const auto mix = [&h](const uint8_t* bytes, size_t n) {
    for (size_t i = 0; i < n; ++i) {
      h ^= bytes[i];
      h *= 0x100000001b3ULL;
    }
  };
  const Eigen::Vector3f p = position.cast<float>();
  mix(reinterpret_cast<const uint8_t*>(p.data()), 3 * sizeof(float));
  mix(descriptor.data(), descriptor.size());
  return h;
}

// ---- RecordHashes ----

RecordHashes::RecordHashes(const map::Map& map)
    : map_(&map), hashes_(map.landmarks().size(), 0), known_(map.landmarks().size(), false) {}

uint64_t RecordHashes::Of(uint32_t index) const {
  if (!known_[index]) {
    const map::Landmark& l = map_->landmarks()[index];
    hashes_[index] = RecordHash(DownlinkPosition(l.position_in_map),
                                std::span<const uint8_t>(l.descriptors.data(), l.descriptor_bytes()));
    known_[index] = true;
  }
  return hashes_[index];
}

// ---- LandmarkCache ----

std::optional<uint64_t> LandmarkCache::HashOf(map::LandmarkId id) const {
  const auto it = records_.find(id.value());
  if (it == records_.end()) return std::nullopt;
  return it->second.hash;
}

std::vector<std::pair<map::LandmarkId, uint64_t>> LandmarkCache::LastSelected() const {
  std::vector<std::pair<map::LandmarkId, uint64_t>> out;
  out.reserve(records_.size());
  for (const auto& [id, entry] : records_) out.emplace_back(map::LandmarkId(id), entry.last_selected);
  return out;
}

void LandmarkCache::Clear() {
  records_.clear();
  selection_.clear();
  request_id_ = 0;
  descriptor_bytes_ = 0;
}

void LandmarkCache::Apply(uint64_t request_id, const CacheUpdate& u) {
  const std::string where = "cache update of selection " + std::to_string(request_id);
  if (request_id <= request_id_) {
    throw InputError(where + ": not after the update applied last (" + std::to_string(request_id_) + ")");
  }
  const bool fresh = u.base_request_id == 0;
  if (!fresh && u.base_request_id != request_id_) {
    throw InputError(where + ": made for the cache after selection " + std::to_string(u.base_request_id) +
                     ", this one is after " + std::to_string(request_id_));
  }
  const auto cached = [&](map::LandmarkId id) { return !fresh && records_.contains(id.value()); };
  u.records.Check(where + ": records");
  if (!IsAscending(u.records.ids) || !IsAscending(u.evicted) || !IsAscending(u.removed) || !IsAscending(u.added)) {
    throw InputError(where + ": ids not strictly ascending");
  }
  if (!u.records.empty() && !fresh && !records_.empty() && u.records.descriptor_bytes != descriptor_bytes_) {
    throw InputError(where + ": " + std::to_string(u.records.descriptor_bytes) + "-byte descriptors, the cache holds " +
                     std::to_string(descriptor_bytes_) + "-byte ones");
  }
  for (const map::LandmarkId id : u.evicted) {
    if (!cached(id)) throw InputError(where + ": evicts landmark " + IdText(id) + ", which the cache does not hold");
  }
  // S_k = S_base - removed + added.
  const std::vector<map::LandmarkId> empty;
  const std::vector<map::LandmarkId>& base = fresh ? empty : selection_;
  std::vector<map::LandmarkId> kept;
  kept.reserve(base.size());
  std::set_difference(base.begin(), base.end(), u.removed.begin(), u.removed.end(), std::back_inserter(kept));
  if (kept.size() + u.removed.size() != base.size()) {
    throw InputError(where + ": removes a landmark the selection it updates does not hold");
  }
  std::vector<map::LandmarkId> next;
  next.reserve(kept.size() + u.added.size());
  std::set_union(kept.begin(), kept.end(), u.added.begin(), u.added.end(), std::back_inserter(next));
  if (next.size() != kept.size() + u.added.size() ||
      std::any_of(u.added.begin(), u.added.end(),
                  [&](map::LandmarkId id) { return std::binary_search(base.begin(), base.end(), id); })) {
    throw InputError(where + ": adds a landmark the selection it updates already holds");
  }
  if (next.size() != u.selected) {
    throw InputError(where + ": makes a selection of " + std::to_string(next.size()) + " landmarks, not the " +
                     std::to_string(u.selected) + " it says");
  }
  for (const map::LandmarkId id : next) {
    const bool evicted = std::binary_search(u.evicted.begin(), u.evicted.end(), id);
    if (evicted) throw InputError(where + ": evicts landmark " + IdText(id) + " of the selection");
    if (!cached(id) && !std::binary_search(u.records.ids.begin(), u.records.ids.end(), id)) {
      throw InputError(where + ": selects landmark " + IdText(id) + ", which the cache does not hold");
    }
  }

  // Checked: apply.
  if (fresh) Clear();
  for (const map::LandmarkId id : u.evicted) records_.erase(id.value());
  const uint32_t bytes = u.records.descriptor_bytes;
  for (size_t i = 0; i < u.records.size(); ++i) {
    const std::span<const uint8_t> d(u.records.descriptors.data() + i * bytes, bytes);
    Entry& e = records_[u.records.ids[i].value()];
    e.position = u.records.positions[i];
    e.hash = RecordHash(e.position, d);
    if (keep_descriptors_) e.descriptor.assign(d.begin(), d.end());
  }
  if (!u.records.empty()) descriptor_bytes_ = bytes;
  for (const map::LandmarkId id : next) records_.at(id.value()).last_selected = request_id;
  selection_ = std::move(next);
  request_id_ = request_id;
}

LandmarkSet LandmarkCache::SelectionSet() const {
  if (!keep_descriptors_) throw std::logic_error("LandmarkCache::SelectionSet of a cache without descriptors");
  LandmarkSet set;
  set.descriptor_bytes = descriptor_bytes_;
  set.ids = selection_;
  set.positions.reserve(selection_.size());
  set.descriptors.reserve(selection_.size() * descriptor_bytes_);
  for (const map::LandmarkId id : selection_) {
    const Entry& e = records_.at(id.value());
    set.positions.push_back(e.position);
    set.descriptors.insert(set.descriptors.end(), e.descriptor.begin(), e.descriptor.end());
  }
  return set;
}

// ---- DownlinkEncoder ----

bool DownlinkOptions::Check(std::string* why) const {
  if (!(budget_bytes_per_s >= 0.0) || !std::isfinite(budget_bytes_per_s)) {
    *why = "downlink budget must be >= 0 bytes per second (0: none)";
    return false;
  }
  if (!(burst_s > 0.0) || !std::isfinite(burst_s)) {
    *why = "downlink burst_s must be a positive number of seconds";
    return false;
  }
  if (cache_capacity < 1) {
    *why = "downlink cache_capacity must be at least 1 record";
    return false;
  }
  return true;
}

void DownlinkEncoder::Acknowledge(const map::Map& map, uint64_t acknowledged) {
  // The vehicle still holds the acknowledged cache: the updates sent since stay pending, since
  // one may yet reach the vehicle late and be applied there (DownlinkReceiver::Absorb).
  if (acknowledged == mirror_.request_id()) return;
  const auto it = std::find_if(pending_.begin(), pending_.end(),
                               [&](const Pending& p) { return p.request_id == acknowledged; });
  bool known = false;
  if (acknowledged != 0 && it != pending_.end()) {
    try {
      mirror_.Apply(it->request_id, it->update);
      known = true;
      // Records sent under another map version than the one the mirror was checked against.
      if (it->version != checked_version_) {
        for (const map::LandmarkId id : it->update.records.ids) {
          if (map.FindLandmark(id) == nullptr) gone_.push_back(id);
        }
      }
    } catch (const InputError&) {
      known = false;  // cannot happen for updates this encoder made; start over
    }
  }
  if (!known) {
    if (acknowledged != 0) ++stats_.resets;  // the vehicle holds a cache this encoder does not know
    mirror_.Clear();
    gone_.clear();
    pending_.clear();
    return;
  }
  // Those sent before the acknowledged one can no longer apply (their base is older).
  std::erase_if(pending_, [&](const Pending& p) { return p.request_id <= acknowledged; });
}

void DownlinkEncoder::Refill(int64_t stamp_ns, double budget) {
  budget_ = budget;
  if (budget <= 0.0) return;
  const double depth = budget * options_.burst_s;
  if (!last_stamp_ns_) {
    tokens_ = depth;
  } else {
    const double dt = std::max<int64_t>(0, stamp_ns - *last_stamp_ns_) * 1e-9;
    tokens_ = std::min(depth, tokens_ + budget * dt);
  }
  last_stamp_ns_ = std::max(stamp_ns, last_stamp_ns_.value_or(stamp_ns));
}

std::vector<uint32_t> DownlinkEncoder::Encode(const map::Map& map, uint64_t request_id, uint64_t acknowledged,
                                              int64_t stamp_ns, uint32_t vehicle_budget,
                                              const std::vector<uint32_t>& ranked,
                                              const std::vector<uint32_t>* fill, CacheUpdate* update,
                                              const RecordHashes* hashes) {
  Acknowledge(map, acknowledged);
  if (checked_version_ != map.version()) {
    gone_.clear();
    for (const auto& [id, last] : mirror_.LastSelected()) {
      if (map.FindLandmark(id) == nullptr) gone_.push_back(id);
    }
    checked_version_ = map.version();
  }
  double budget = options_.budget_bytes_per_s;
  if (vehicle_budget > 0) budget = budget > 0.0 ? std::min(budget, double(vehicle_budget)) : double(vehicle_budget);
  Refill(stamp_ns, budget);

  CacheUpdate u;
  u.base_request_id = mirror_.request_id();
  // Records of landmarks the map no longer has.
  std::sort(gone_.begin(), gone_.end());
  gone_.erase(std::unique(gone_.begin(), gone_.end()), gone_.end());
  std::erase_if(gone_, [&](map::LandmarkId id) { return !mirror_.Holds(id); });
  u.evicted = gone_;

  const std::vector<map::LandmarkId>& base = mirror_.selection();
  std::vector<map::LandmarkId> in_ranked;  // ascending
  in_ranked.reserve(ranked.size());
  for (const uint32_t i : ranked) in_ranked.push_back(map.landmarks()[i].id);
  std::sort(in_ranked.begin(), in_ranked.end());
  // What must be sent whatever the budget: the header, the evictions, the removals of landmarks
  // S_k no longer ranks (a kept landmark whose record must be sent again and is deferred is
  // removed too, at a few bytes).
  size_t fixed = kFixedBytes + 3 + 10 + kIdBytes * u.evicted.size();
  for (const map::LandmarkId id : base) {
    if (!std::binary_search(in_ranked.begin(), in_ranked.end(), id)) fixed += kIdBytes;  // an upper bound: a filler may keep it
  }
  const bool shared_hashes = hashes != nullptr && &hashes->map() == &map;
  const auto record_hash = [&](uint32_t i, std::span<const uint8_t> descriptor) {
    const map::Landmark& l = map.landmarks()[i];
    return shared_hashes && l.descriptor_bytes() == descriptor.size()
               ? hashes->Of(i)
               : RecordHash(DownlinkPosition(l.position_in_map), descriptor);
  };
  const bool limited = budget > 0.0;
  double left = tokens_ - static_cast<double>(fixed);
  if (limited && left < 0.0) ++stats_.over_budget;

  const uint32_t descriptor_bytes = ranked.empty() ? 0 : static_cast<uint32_t>(map.landmarks()[ranked[0]].descriptor_bytes());
  const size_t record_cost = kIdBytes + 3 * sizeof(float) + descriptor_bytes;
  std::vector<uint32_t> kept;
  kept.reserve(ranked.size());
  std::vector<std::pair<map::LandmarkId, uint32_t>> new_records;  // id, landmark index
  std::vector<map::LandmarkId> next;
  next.reserve(ranked.size());
  for (const uint32_t i : ranked) {
    const map::Landmark& l = map.landmarks()[i];
    const std::span<const uint8_t> d(l.descriptors.data(), descriptor_bytes);
    const bool current = mirror_.HashOf(l.id) == record_hash(i, d);
    const bool in_base = std::binary_search(base.begin(), base.end(), l.id);
    const size_t cost = (current ? 0 : record_cost) + (in_base ? 0 : kIdBytes);
    if (limited && cost > 0 && static_cast<double>(cost) > left) {
      ++u.deferred;
      continue;
    }
    left -= static_cast<double>(cost);
    kept.push_back(i);
    next.push_back(l.id);
    if (!current) new_records.emplace_back(l.id, i);
  }
  // What the budget deferred, cached candidates outside S_k replace, as many as were deferred:
  // they cost only their ids, and a landmark the vehicle holds was selected before.
  if (u.deferred > 0 && fill != nullptr) {
    std::unordered_set<uint32_t> taken(kept.begin(), kept.end());
    for (const uint32_t i : ranked) taken.insert(i);
    size_t room = u.deferred;
    for (const uint32_t i : *fill) {
      if (room == 0) break;
      if (taken.contains(i)) continue;
      const map::Landmark& l = map.landmarks()[i];
      const std::span<const uint8_t> d(l.descriptors.data(), descriptor_bytes);
      if (mirror_.HashOf(l.id) != record_hash(i, d)) continue;
      const size_t cost = std::binary_search(base.begin(), base.end(), l.id) ? 0 : kIdBytes;
      if (limited && cost > 0 && static_cast<double>(cost) > left) continue;
      left -= static_cast<double>(cost);
      kept.push_back(i);
      next.push_back(l.id);
      ++u.filled;
      --room;
    }
  }
  std::sort(next.begin(), next.end());
  std::set_difference(base.begin(), base.end(), next.begin(), next.end(), std::back_inserter(u.removed));
  std::set_difference(next.begin(), next.end(), base.begin(), base.end(), std::back_inserter(u.added));
  u.selected = next.size();

  // Beyond the capacity: evict the least recently selected records outside S_k, down to 90 % of
  // it so that evictions come in batches rather than a few on every iteration.
  size_t holding = mirror_.size() - u.evicted.size();
  for (const auto& [id, index] : new_records) {
    if (!mirror_.Holds(id)) ++holding;
  }
  if (holding > options_.cache_capacity) {
    const size_t target = std::max<size_t>(next.size(), options_.cache_capacity * 9 / 10);
    std::vector<std::pair<map::LandmarkId, uint64_t>> candidates;
    for (const auto& [id, last] : mirror_.LastSelected()) {
      if (std::binary_search(next.begin(), next.end(), id) ||
          std::binary_search(u.evicted.begin(), u.evicted.end(), id)) {
        continue;
      }
      candidates.emplace_back(id, last);
    }
    std::sort(candidates.begin(), candidates.end(), [](const auto& a, const auto& b) {
      return a.second != b.second ? a.second < b.second : a.first.value() < b.first.value();
    });
    for (size_t k = 0; k < candidates.size() && holding > target; ++k, --holding) {
      u.evicted.push_back(candidates[k].first);
    }
    std::sort(u.evicted.begin(), u.evicted.end());
  }

  std::sort(new_records.begin(), new_records.end(),
            [](const auto& a, const auto& b) { return a.first.value() < b.first.value(); });
  u.records.descriptor_bytes = descriptor_bytes;
  u.records.ids.reserve(new_records.size());
  u.records.positions.reserve(new_records.size());
  u.records.descriptors.reserve(new_records.size() * descriptor_bytes);
  for (const auto& [id, index] : new_records) {
    const map::Landmark& l = map.landmarks()[index];
    u.records.ids.push_back(id);
    u.records.positions.push_back(DownlinkPosition(l.position_in_map));
    u.records.descriptors.insert(u.records.descriptors.end(), l.descriptors.begin(),
                                 l.descriptors.begin() + descriptor_bytes);
  }

  const size_t cost = u.CostBytes();
  if (limited) tokens_ -= static_cast<double>(cost);
  ++stats_.updates;
  stats_.bytes += cost;
  stats_.records += u.records.size();
  stats_.deferred += u.deferred;
  stats_.filled += u.filled;
  stats_.evicted += u.evicted.size();
  pending_.push_back({request_id, map.version(), u});
  if (pending_.size() > kMaxPending) pending_.pop_front();
  *update = std::move(u);
  return kept;
}

// ---- DownlinkReceiver ----

void DownlinkReceiver::Prepare(SelectionRequest* request) {
  // A cache from requests this vehicle's ids have not reached (the tracker was made anew while the
  // cache was kept) cannot be named: start again empty.
  if (cache_.request_id() >= request->request_id) cache_.Clear();
  request->cache_request_id = cache_.request_id();
  request->downlink_budget = budget_;
}

bool DownlinkReceiver::Absorb(const Selection& late) {
  if (!late.ok()) return false;
  try {
    cache_.Apply(late.request_id, late.update);
  } catch (const InputError&) {
    return false;
  }
  ++applied_;
  return true;
}

Selection DownlinkReceiver::Receive(Selection answer) {
  if (!answer.ok()) return answer;
  try {
    cache_.Apply(answer.request_id, answer.update);
    answer.landmarks = cache_.SelectionSet();
    ++applied_;
  } catch (const InputError& e) {
    cache_.Clear();
    ++rejected_;
    answer.landmarks = LandmarkSet{};
    answer.status = std::string("the landmark cache refused the update (it starts again empty): ") + e.what();
  }
  return answer;
}

}  // namespace perennial::localization
