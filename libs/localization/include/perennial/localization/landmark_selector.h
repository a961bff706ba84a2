#pragma once
// The cloud half of the localization loop (METHOD.md, "Iterative localization with landmark
// selection", steps 2-3 and 7): for each request of a vehicle, the candidates C_k near its prior,
// the ranking f and the selection policy Omega(f, sr, m), and the feedback O_{k-1} of its previous
// selection. The vehicle half is the PoseTracker (pose_tracker.h); the two speak only through
// SelectionRequest and Selection, so the offline loop (LocalizeSortie) and the DDS services drive
// the same objects with the same messages.
//
// Landmarks are named by LandmarkId at this boundary: dense indices change with every map version,
// ids do not. The selector keeps one ranking state per vehicle, and every vehicle shares the
// appearance classes of the current map. SetMap (a new map version) rebuilds the classes and
// restarts every vehicle's ranking window, as at the start of a sortie: the classes of the old
// version are not those of the new one (a new session changes Z_l of the landmarks it observed).
// The exploration quota of f_rank samples the new classes in the first iterations after that.
//
// Not thread-safe: one selector per thread (a service scales by instances, each with its own
// replica of the map).
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "perennial/geometry/rigid3d.h"
#include "perennial/localization/downlink.h"
#include "perennial/localization/landmark_set.h"
#include "perennial/localization/ranking.h"
#include "perennial/map/map.h"

namespace perennial::localization {

enum class RequestPurpose : int32_t {
  // S_k: the ranked selection from the candidates near the prior; its feedback trains the ranking.
  kTrack = 0,
  // Every landmark within the relocalization radius of the prior (of the whole map without a
  // prior), unranked: the vehicle lost track and matches by descriptor alone.
  kRelocalize = 1,
};

// "track", "relocalize".
std::string_view RequestPurposeName(RequestPurpose purpose);

// What the vehicle asks for in iteration k.
struct SelectionRequest {
  int64_t stamp_ns = 0;     // the frame's stamp
  uint64_t frame_index = 0;
  uint64_t request_id = 0;  // > 0, increasing per vehicle
  RequestPurpose purpose = RequestPurpose::kTrack;
  std::optional<geometry::Rigid3d> prior_map_from_body;  // required for kTrack
  // Also return every candidate (the reference Omega(f_0, 1.0) of r_obs; evaluation only, it
  // multiplies what is sent by 1/sr).
  bool with_reference = false;
  // The first request of a sortie: the vehicle's ranking starts afresh (no feedback of another
  // sortie's light).
  bool sortie_start = false;
  // Feedback of the previous kTrack selection: its request id (0: none), the map version it was
  // selected from, and O_{k-1}, the landmarks of that selection that were inliers (a subset of
  // it).
  uint64_t feedback_request_id = 0;
  map::MapVersion feedback_map_version = 0;
  std::vector<map::LandmarkId> observed;
  // The vehicle's landmark cache (downlink.h): the selection whose update it applied last (0:
  // empty), and the vehicle's downlink budget in bytes per second (0: none).
  uint64_t cache_request_id = 0;
  uint32_t downlink_budget = 0;
};

struct Selection {
  uint64_t request_id = 0;
  map::MapVersion map_version = 0;
  RequestPurpose purpose = RequestPurpose::kTrack;
  size_t candidates = 0;   // |C_k|
  size_t exploration = 0;  // how many landmarks of S_k came from the exploration quota
  // S_k. From the selector: best first (kTrack), the landmarks the update makes the vehicle's
  // cache select. On the vehicle, after DownlinkReceiver::Receive: the cache's, ascending ids.
  LandmarkSet landmarks;
  // S_k as the downlink carries it: the update of the vehicle's cache.
  CacheUpdate update;
  LandmarkSet reference;   // C_k, when asked for (sent whole: evaluation only)
  std::string status;      // empty when landmarks were selected, else why not

  bool ok() const { return status.empty(); }
};

struct LandmarkSelectorOptions {
  // C_k: landmarks observed from map vertices within this radius of the prior position.
  double candidate_radius_m = 30.0;
  RankerOptions ranker;
  // kRelocalize: wider than the candidate radius, since a vehicle that lost track for a few
  // iterations has dead-reckoned away from where it is.
  double relocalization_radius_m = 60.0;
  DownlinkOptions downlink;

  bool Check(std::string* why) const;
};

// Per-vehicle counters of the selector (what it was asked and what it sent).
struct VehicleSelectorStats {
  uint64_t requests = 0;
  uint64_t feedback_applied = 0;
  // Feedback that could not be applied: it named a request other than the vehicle's last kTrack
  // selection (a lost or reordered message, a restart of either side) or a selection of an
  // older map version.
  uint64_t feedback_dropped = 0;
  uint64_t landmarks_sent = 0;
  DownlinkStats downlink;
};

class LandmarkSelector {
 public:
  // Throws InputError for options that do not Check, a null map, or a map whose landmarks'
  // descriptors differ in size.
  LandmarkSelector(std::shared_ptr<const map::Map> map, const LandmarkSelectorOptions& options);

  // Answers one request of `vehicle`: applies its feedback, then selects. Throws InputError for a
  // malformed request (request id 0 or not above the vehicle's last one, a kTrack request without
  // prior, a non-finite prior, feedback that is not a subset of the selection it names); the
  // vehicle's state is then unchanged. Every other outcome (no candidate) is a Selection whose
  // status says why. S_k goes through the vehicle's DownlinkEncoder (downlink.h): what the
  // budget defers is not in S_k, and the feedback of the next request refers to what was sent.
  Selection Select(const std::string& vehicle, const SelectionRequest& request);

  // Moves to another map version (see the header comment). Throws like the constructor.
  void SetMap(std::shared_ptr<const map::Map> map);
  // Forgets a vehicle (it ended its sortie, or moved to another selector instance).
  void ForgetVehicle(const std::string& vehicle);

  const map::Map& map() const { return *map_; }
  map::MapVersion map_version() const { return map_->version(); }
  uint32_t descriptor_bytes() const { return descriptor_bytes_; }
  const LandmarkSelectorOptions& options() const { return options_; }
  // nullptr for a vehicle the selector has not seen.
  const VehicleSelectorStats* Stats(const std::string& vehicle) const;
  std::vector<std::string> Vehicles() const;

 private:
  struct VehicleState {
    VehicleState(Ranker r, const DownlinkOptions& downlink_options)
        : ranker(std::move(r)), downlink(downlink_options) {}
    Ranker ranker;
    uint64_t last_request_id = 0;
    int64_t last_stamp_ns = 0;
    // The last kTrack selection, to which the next feedback refers.
    uint64_t selection_request_id = 0;
    map::MapVersion selection_version = 0;
    std::vector<uint32_t> selection;  // landmark indices of this map, S_k's order
    DownlinkEncoder downlink;
    VehicleSelectorStats stats;
  };

  VehicleState& StateOf(const std::string& vehicle);
  void ApplyFeedback(VehicleState& state, const SelectionRequest& request);
  LandmarkSet Gather(const std::vector<uint32_t>& landmarks) const;

  std::shared_ptr<const map::Map> map_;
  std::optional<RecordHashes> record_hashes_;  // of map_, shared by the vehicles' encoders
  std::shared_ptr<const AppearanceClasses> classes_;
  LandmarkSelectorOptions options_;
  uint32_t descriptor_bytes_ = 0;
  std::map<std::string, VehicleState> vehicles_;
};

}  // namespace perennial::localization
