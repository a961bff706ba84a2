#pragma once
// The downlink between the landmark selector and a vehicle: a landmark cache on the vehicle and,
// per vehicle on the selector, an encoder that sends only what that cache lacks, within the
// vehicle's byte budget.
//
// Protocol (the fields of LocalizationRequest and LandmarkSelection in localization.idl):
//   - The vehicle's request names the selection whose update its cache applied last
//     (cache_request_id; 0 for an empty cache).
//   - The selector keeps a mirror of each vehicle's cache as of the last update the vehicle
//     acknowledged that way, and the updates it sent since. It answers with an update against
//     the acknowledged cache: the records the cache lacks (or holds from an older map version),
//     the records to evict, and S_k as the ids added to and removed from the acknowledged S.
//   - The vehicle applies an update only to the cache it names (base_request_id) and only as
//     the answer to its open request. A lost, late or superseded update is never applied, and
//     the next request still names the last one that was: the selector then answers against
//     that one. A selector that does not know the named update (it restarted, or the vehicle
//     moved to it) answers against an empty cache (base 0), and the vehicle clears its own.
//     A vehicle that restarts asks with 0.
//   - A map version change invalidates exactly what changed: cached records whose landmark left
//     the map are evicted with the next update, and a cached record whose position or
//     descriptor changed is sent again when it is next selected (each record's content hash is
//     kept with it).
//
// Why this design (bench/downlink/README.md has the measurements): naming the set by its ids on
// every iteration costs 8.7x less than sending the selection whole, sending its change against
// the acknowledged set another 2.4x, packing ids as varints of their gaps and positions as
// float32 another 1.7x. Acknowledging by request id (as Autoware's differential map loading
// names what the vehicle holds) makes a lost update cost one resend of what it carried, not a
// resynchronization, on a keep-last-1 topic that may drop superseded samples.
//
// The budget: a token bucket per vehicle, filled at the budget's rate on the requests' own
// clock (their stamps, so a replay spends it the same way) and holding at most burst_s of it.
// An answer's fixed part (its header and the removals) is always sent; the records and
// additions of S_k are taken best-ranked first while they fit, and the rest are deferred to a
// later iteration (LandmarkSelection.deferred_count). Their places go to candidates the
// vehicle already holds (outside S_k), which cost only their ids. Records are evicted from the cache least
// recently selected first beyond cache_capacity.
#include <cstdint>
#include <deque>
#include <optional>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include "perennial/localization/landmark_set.h"
#include "perennial/map/map.h"

namespace perennial::localization {

// What the selector sends: the update of the vehicle's cache that makes S_k.
struct CacheUpdate {
  // The cache it applies to: the one after the update of selection base_request_id (0: empty).
  uint64_t base_request_id = 0;
  size_t selected = 0;                    // |S_k| once applied
  std::vector<map::LandmarkId> evicted;   // ascending
  LandmarkSet records;                    // ascending ids; positions exact in float32
  std::vector<map::LandmarkId> removed;   // ascending: S_base - S_k
  std::vector<map::LandmarkId> added;     // ascending: S_k - S_base
  size_t deferred = 0;                    // ranked in, not sent for want of budget
  size_t filled = 0;                      // cached candidates that took deferred places

  // The payload bytes the budget charges for it (see DownlinkEncoder::kFixedBytes).
  size_t CostBytes() const;
};

// 64-bit hash of a record as the cache holds it (float32 position, descriptor).
uint64_t RecordHash(const Eigen::Vector3d& position, std::span<const uint8_t> descriptor);
// The position as the downlink carries it (float32).
Eigen::Vector3d DownlinkPosition(const Eigen::Vector3d& position);

// The vehicle's landmark cache (and the selector's mirror of it, which keeps no descriptors).
class LandmarkCache {
 public:
  explicit LandmarkCache(bool keep_descriptors = true) : keep_descriptors_(keep_descriptors) {}

  // The selection whose update was applied last (0: the cache is empty).
  uint64_t request_id() const { return request_id_; }
  size_t size() const { return records_.size(); }
  // S of the last update, ascending ids.
  const std::vector<map::LandmarkId>& selection() const { return selection_; }
  bool Holds(map::LandmarkId id) const { return records_.contains(id.value()); }
  // The content hash of a cached record (nullopt when not cached).
  std::optional<uint64_t> HashOf(map::LandmarkId id) const;
  // Each cached id with the last request whose S held it (for eviction).
  std::vector<std::pair<map::LandmarkId, uint64_t>> LastSelected() const;

  // Applies the update of selection `request_id`. Throws InputError, the cache unchanged, when
  // `request_id` is not above request_id(), the base is neither 0 nor request_id(), an evicted
  // id is not cached or is in S_k, the records are malformed, a removed id is not in S_base or
  // an added one already is, an id of S_k is not cached once the records are in, or |S_k| is
  // not update.selected. Base 0 clears the cache first.
  void Apply(uint64_t request_id, const CacheUpdate& update);
  void Clear();

  // S as the pose tracker matches against it, ascending ids. Requires keep_descriptors.
  LandmarkSet SelectionSet() const;

 private:
  struct Entry {
    Eigen::Vector3d position;
    std::vector<uint8_t> descriptor;  // empty without keep_descriptors
    uint64_t hash = 0;
    uint64_t last_selected = 0;
  };
  bool keep_descriptors_ = true;
  uint32_t descriptor_bytes_ = 0;
  uint64_t request_id_ = 0;
  std::unordered_map<int64_t, Entry> records_;
  std::vector<map::LandmarkId> selection_;
};

struct DownlinkOptions {
  // Bytes per second for each vehicle (0: none); a vehicle's request may ask for less.
  double budget_bytes_per_s = 0.0;
  // The bucket holds at most this many seconds of budget: how much a quiet spell lets one
  // answer spend at once (and how long it may take on a link of exactly the budget).
  double burst_s = 1.0;
  // Records a vehicle's cache holds at most: ~100 bytes each on the vehicle with 64-byte
  // descriptors (20 MB at the default), ~60 in the selector's mirror. The default holds a
  // district: the City's grown map (75,000 landmarks) 2.7 times; 20,000 held less than the
  // candidates within 30 m of one City frame, and the cache evicted what it would send again.
  size_t cache_capacity = 200000;

  bool Check(std::string* why) const;
};

// Per-vehicle counters of the downlink.
struct DownlinkStats {
  uint64_t updates = 0;
  uint64_t bytes = 0;            // CostBytes of every update
  uint64_t records = 0;          // records sent
  uint64_t deferred = 0;         // landmarks deferred for want of budget
  uint64_t filled = 0;           // cached candidates that took their places
  uint64_t evicted = 0;
  uint64_t resets = 0;           // answers against an empty cache the vehicle did not ask for
  uint64_t over_budget = 0;      // answers whose fixed part alone exceeded the bucket
};

// The record hash of each landmark of one map, by landmark index, computed on first use. The
// selector keeps one per map version for every vehicle's encoder: each encoder hashed every
// record of every answer before (bench/fleet: RecordHash was 11 % of a loaded selector's time).
class RecordHashes {
 public:
  // Keeps `map` by reference: its owner makes a new one when the map changes.
  explicit RecordHashes(const map::Map& map);
  // RecordHash of map.landmarks()[index] as the downlink carries it.
  uint64_t Of(uint32_t index) const;
  const map::Map& map() const { return *map_; }

 private:
  const map::Map* map_;
  mutable std::vector<uint64_t> hashes_;
  mutable std::vector<bool> known_;
};

// The selector's end for one vehicle.
class DownlinkEncoder {
 public:
  // The CDR payload of a LandmarkSelection without its variable parts and with a vehicle id of
  // up to 32 characters, rounded up (msg::Encode of an empty selection: 116 bytes with "car-1").
  static constexpr size_t kFixedBytes = 160;
  // An id in a packed list: at most 3 bytes for gaps below 2^21 (a map region's ids are dense).
  static constexpr size_t kIdBytes = 3;

  explicit DownlinkEncoder(const DownlinkOptions& options) : options_(options), mirror_(false) {}

  // The update that makes the vehicle's S_k hold `ranked` (landmark indices of `map`, best
  // first), or as much of it as the budget allows. When the budget defers some of `ranked`,
  // landmarks of `fill` (the candidates C_k; may be null) that the vehicle's cache holds
  // current take up to as many places, in `fill`'s order: they cost only their ids.
  // `acknowledged` is the request's cache_request_id, `vehicle_budget` its downlink_budget (0:
  // none), `stamp_ns` its stamp. `hashes` (optional) holds the records' hashes of `map`.
  // Returns the indices S_k holds: the kept ones of `ranked` in ranked order, then the fillers.
  std::vector<uint32_t> Encode(const map::Map& map, uint64_t request_id, uint64_t acknowledged, int64_t stamp_ns,
                               uint32_t vehicle_budget, const std::vector<uint32_t>& ranked,
                               const std::vector<uint32_t>* fill, CacheUpdate* update,
                               const RecordHashes* hashes = nullptr);

  // The mirror of the vehicle's cache as of its last acknowledgement.
  const LandmarkCache& mirror() const { return mirror_; }
  const DownlinkStats& stats() const { return stats_; }
  // The budget in force for the last answer (0: none).
  double budget_bytes_per_s() const { return budget_; }

 private:
  struct Pending {
    uint64_t request_id = 0;
    map::MapVersion version = 0;  // of the map it was made from
    CacheUpdate update;
  };
  // Moves the mirror to the update the vehicle names (or empties it when it is not known).
  void Acknowledge(const map::Map& map, uint64_t acknowledged);
  void Refill(int64_t stamp_ns, double budget);

  DownlinkOptions options_;
  LandmarkCache mirror_;
  // Updates sent since the acknowledged one, oldest first (at most kMaxPending).
  std::deque<Pending> pending_;
  static constexpr size_t kMaxPending = 16;
  // The map version the mirror's ids were last checked against (evictions of removed ones).
  std::optional<map::MapVersion> checked_version_;
  std::vector<map::LandmarkId> gone_;  // cached ids the current map no longer has
  double budget_ = 0.0;
  double tokens_ = 0.0;
  std::optional<int64_t> last_stamp_ns_;
  DownlinkStats stats_;
};

struct Selection;
struct SelectionRequest;

// The vehicle's end: what each request says of the cache, and each answer applied to it.
class DownlinkReceiver {
 public:
  // `budget_bytes_per_s`: the vehicle's downlink budget, sent with every request (0: none).
  explicit DownlinkReceiver(uint32_t budget_bytes_per_s = 0) : budget_(budget_bytes_per_s) {}

  // Sets the request's cache_request_id and downlink_budget (clears a cache made of updates of
  // requests at or after this one's id, which a request cannot name).
  void Prepare(SelectionRequest* request);
  // The answer to the open request with S_k from the cache (landmarks, ascending ids). A failed
  // selection passes through. An update the cache cannot apply clears the cache (the next
  // request asks from an empty one) and becomes a failed selection that says why.
  Selection Receive(Selection answer);
  // An answer that came after its frame was done otherwise (solved on the cache): applies its
  // update when it fits the cache as it is; returns false, the cache unchanged, when it does not
  // (or the selection failed).
  bool Absorb(const Selection& late);
  // Forgets the cache (a restart of the vehicle).
  void Clear() { cache_.Clear(); }

  const LandmarkCache& cache() const { return cache_; }
  uint32_t budget_bytes_per_s() const { return budget_; }
  void set_budget_bytes_per_s(uint32_t budget) { budget_ = budget; }
  uint64_t updates_applied() const { return applied_; }
  uint64_t updates_rejected() const { return rejected_; }

 private:
  LandmarkCache cache_;
  uint32_t budget_ = 0;
  uint64_t applied_ = 0;
  uint64_t rejected_ = 0;
};

}  // namespace perennial::localization
