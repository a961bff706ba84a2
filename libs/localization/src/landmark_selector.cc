#include "perennial/localization/landmark_selector.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <unordered_set>

#include "perennial/common/error.h"
#include "perennial/localization/selection.h"

namespace perennial::localization {

std::string_view RequestPurposeName(RequestPurpose purpose) {
  return purpose == RequestPurpose::kTrack ? "track" : "relocalize";
}

bool LandmarkSelectorOptions::Check(std::string* why) const {
  if (!(candidate_radius_m > 0.0) || !std::isfinite(candidate_radius_m)) {
    *why = "candidate_radius_m must be a positive distance";
    return false;
  }
  if (!(relocalization_radius_m > 0.0) || !std::isfinite(relocalization_radius_m)) {
    *why = "relocalization_radius_m must be a positive distance";
    return false;
  }
  std::string inner;
  if (!downlink.Check(&inner)) {
    *why = inner;
    return false;
  }
  if (!ranker.Check(&inner)) {
    *why = "ranker: " + inner;
    return false;
  }
  return true;
}

namespace {

uint32_t DescriptorBytesOf(const map::Map& map) {
  uint32_t bytes = 0;
  for (const map::Landmark& l : map.landmarks()) {
    const auto b = static_cast<uint32_t>(l.descriptor_bytes());
    if (bytes == 0) bytes = b;
    if (b != bytes) {
      throw InputError("map landmark " + std::to_string(l.id.value()) + " has " + std::to_string(b) +
                       "-byte descriptors, others " + std::to_string(bytes));
    }
  }
  return bytes;
}

}  // namespace

LandmarkSelector::LandmarkSelector(std::shared_ptr<const map::Map> map, const LandmarkSelectorOptions& options)
    : options_(options) {
  std::string why;
  if (!options_.Check(&why)) throw InputError("landmark selector options: " + why);
  SetMap(std::move(map));
}

void LandmarkSelector::SetMap(std::shared_ptr<const map::Map> map) {
  if (map == nullptr) throw InputError("landmark selector: no map");
  const uint32_t bytes = DescriptorBytesOf(*map);
  auto classes = std::make_shared<const AppearanceClasses>(*map, options_.ranker.observation_sessions);
  map_ = std::move(map);
  record_hashes_.emplace(*map_);
  classes_ = std::move(classes);
  descriptor_bytes_ = bytes;
  for (auto& [vehicle, state] : vehicles_) {
    state.ranker = Ranker(classes_, options_.ranker);
    // The last selection named indices of the old map; its feedback is dropped when it arrives.
    state.selection.clear();
    state.selection_request_id = 0;
  }
}

void LandmarkSelector::ForgetVehicle(const std::string& vehicle) { vehicles_.erase(vehicle); }

const VehicleSelectorStats* LandmarkSelector::Stats(const std::string& vehicle) const {
  const auto it = vehicles_.find(vehicle);
  return it == vehicles_.end() ? nullptr : &it->second.stats;
}

std::vector<std::string> LandmarkSelector::Vehicles() const {
  std::vector<std::string> out;
  out.reserve(vehicles_.size());
  for (const auto& [vehicle, state] : vehicles_) out.push_back(vehicle);
  return out;
}

LandmarkSelector::VehicleState& LandmarkSelector::StateOf(const std::string& vehicle) {
  auto it = vehicles_.find(vehicle);
  if (it == vehicles_.end()) {
    it = vehicles_.emplace(vehicle, VehicleState(Ranker(classes_, options_.ranker), options_.downlink)).first;
  }
  return it->second;
}

LandmarkSet LandmarkSelector::Gather(const std::vector<uint32_t>& landmarks) const {
  LandmarkSet set;
  set.descriptor_bytes = descriptor_bytes_;
  set.ids.reserve(landmarks.size());
  set.positions.reserve(landmarks.size());
  set.descriptors.resize(landmarks.size() * descriptor_bytes_);
  for (size_t i = 0; i < landmarks.size(); ++i) {
    const map::Landmark& l = map_->landmarks()[landmarks[i]];
    set.ids.push_back(l.id);
    set.positions.push_back(l.position_in_map);
    // The first descriptor of each landmark.
    std::copy_n(l.descriptors.begin(), descriptor_bytes_,
                set.descriptors.begin() + static_cast<std::ptrdiff_t>(i * descriptor_bytes_));
  }
  return set;
}

void LandmarkSelector::ApplyFeedback(VehicleState& state, const SelectionRequest& request) {
  if (request.feedback_request_id == 0) return;
  if (request.feedback_request_id != state.selection_request_id || state.selection_version != map_->version() ||
      request.feedback_map_version != state.selection_version) {
    ++state.stats.feedback_dropped;
    return;
  }
  // O_{k-1} by id -> indices of this map; it must be a subset of S_{k-1}.
  std::unordered_map<int64_t, uint32_t> in_selection;
  in_selection.reserve(state.selection.size());
  for (const uint32_t index : state.selection) in_selection.emplace(map_->landmarks()[index].id.value(), index);
  std::vector<uint32_t> observed;
  observed.reserve(request.observed.size());
  for (const map::LandmarkId id : request.observed) {
    const auto it = in_selection.find(id.value());
    if (it == in_selection.end()) {
      throw InputError("feedback of request " + std::to_string(request.feedback_request_id) + " names landmark " +
                       std::to_string(id.value()) + ", which that selection did not hold");
    }
    observed.push_back(it->second);
  }
  std::sort(observed.begin(), observed.end());
  if (std::adjacent_find(observed.begin(), observed.end()) != observed.end()) {
    throw InputError("feedback of request " + std::to_string(request.feedback_request_id) +
                     " names a landmark twice");
  }
  state.ranker.Feedback(state.selection, observed);
  state.selection.clear();
  state.selection_request_id = 0;
  ++state.stats.feedback_applied;
}

Selection LandmarkSelector::Select(const std::string& vehicle, const SelectionRequest& request) {
  if (vehicle.empty()) throw InputError("selection request without a vehicle id");
  const std::string where = "request " + std::to_string(request.request_id) + " of vehicle " + vehicle;
  if (request.purpose == RequestPurpose::kTrack && !request.prior_map_from_body) {
    throw InputError(where + ": a tracking request needs a prior pose");
  }
  if (request.prior_map_from_body && (!request.prior_map_from_body->translation.allFinite() ||
                                      !request.prior_map_from_body->rotation.coeffs().allFinite())) {
    throw InputError(where + ": the prior pose is not finite");
  }
  const auto known = vehicles_.find(vehicle);
  const uint64_t last_id = known == vehicles_.end() ? 0 : known->second.last_request_id;
  if (request.request_id == 0 || request.request_id <= last_id) {
    throw InputError(where + ": request ids must increase (the last was " + std::to_string(last_id) + ")");
  }
  VehicleState& state = StateOf(vehicle);
  if (state.last_request_id > 0 && (request.sortie_start || request.stamp_ns < state.last_stamp_ns)) {
    // Another sortie (announced, or time went backwards: a replay). The ranking starts afresh, as
    // every sortie's does offline; the request ids go on.
    state.ranker = Ranker(classes_, options_.ranker);
    state.selection.clear();
    state.selection_request_id = 0;
    if (request.feedback_request_id != 0) ++state.stats.feedback_dropped;
  } else {
    ApplyFeedback(state, request);  // throws before anything changed
  }
  state.last_stamp_ns = request.stamp_ns;
  state.last_request_id = request.request_id;
  ++state.stats.requests;

  Selection out;
  out.request_id = request.request_id;
  out.map_version = map_->version();
  out.purpose = request.purpose;
  std::vector<uint32_t> candidates;
  const double radius = request.purpose == RequestPurpose::kTrack ? options_.candidate_radius_m
                                                                  : options_.relocalization_radius_m;
  if (request.prior_map_from_body) {
    candidates = map_->CandidateLandmarkIndices(request.prior_map_from_body->translation, radius);
  } else {
    candidates.resize(map_->landmarks().size());
    for (uint32_t i = 0; i < candidates.size(); ++i) candidates[i] = i;
  }
  out.candidates = candidates.size();
  if (candidates.empty()) {
    out.status = "no map landmark within " + std::to_string(radius) + " m of the prior";
    return out;
  }
  const auto send = [&](const std::vector<uint32_t>& ranked, const std::vector<uint32_t>* fill) {
    return state.downlink.Encode(*map_, request.request_id, request.cache_request_id, request.stamp_ns,
                                 request.downlink_budget, ranked, fill, &out.update, &*record_hashes_);
  };
  // Under a budget, nearest the prior first: the order in which it takes unranked landmarks (the
  // relocalization set, the fillers of deferred places), the ones the cameras most likely see.
  // (Without one the order does not matter: the vehicle holds a set.)
  std::vector<uint32_t> nearest = candidates;
  const bool budgeted = request.downlink_budget > 0 || options_.downlink.budget_bytes_per_s > 0.0;
  if (budgeted && request.prior_map_from_body) {
    const Eigen::Vector3d at = request.prior_map_from_body->translation;
    std::vector<std::pair<double, uint32_t>> by_distance;
    by_distance.reserve(nearest.size());
    for (const uint32_t i : nearest) by_distance.emplace_back((map_->landmarks()[i].position_in_map - at).squaredNorm(), i);
    std::sort(by_distance.begin(), by_distance.end());
    for (size_t k = 0; k < nearest.size(); ++k) nearest[k] = by_distance[k].second;
  }
  if (request.purpose == RequestPurpose::kRelocalize) {
    out.landmarks = Gather(send(nearest, nullptr));
  } else {
    const RankedSelection selection = state.ranker.Select(candidates);
    std::vector<uint32_t> sent = send(selection.selected, &nearest);
    // The exploration picks are the last of the ranked order, which the kept ones preserve.
    const std::unordered_set<uint32_t> exploring(selection.selected.end() - static_cast<std::ptrdiff_t>(selection.num_exploration),
                                                 selection.selected.end());
    out.exploration = static_cast<size_t>(std::count_if(sent.begin(), sent.end(), [&](uint32_t i) { return exploring.contains(i); }));
    out.landmarks = Gather(sent);
    state.selection = std::move(sent);
    state.selection_request_id = request.request_id;
    state.selection_version = map_->version();
    if (request.with_reference) out.reference = Gather(candidates);
  }
  state.stats.landmarks_sent += out.update.records.size() + out.reference.size();
  state.stats.downlink = state.downlink.stats();
  return out;
}

}  // namespace perennial::localization
