#include "landmark_selector_service.h"

#include <chrono>
#include <map>
#include <sstream>

#include "perennial/common/error.h"
#include "perennial/localization/messages.h"

namespace perennial::services {

LandmarkSelectorService::LandmarkSelectorService(const dds::Participant& participant, const std::string& name)
    : Node("landmark-selector", name, participant) {}

LandmarkSelectorService::~LandmarkSelectorService() = default;

void LandmarkSelectorService::OnConfigure(YamlFields& f) {
  localization::LandmarkSelectorOptions o;
  std::string ranking(localization::RankingFunctionName(o.ranker.function));
  f.GetString("ranking", &ranking);
  o.ranker.function = localization::ParseRankingFunction(ranking);
  f.GetNumber("sr", 1e-6, 1.0, &o.ranker.selection.selection_ratio);
  uint64_t max_landmarks = 0;
  f.GetUint64("max_landmarks", 0, uint64_t{1} << 32, &max_landmarks);
  if (max_landmarks > 0) o.ranker.selection.max_landmarks = max_landmarks;
  f.GetNumber("candidate_radius_m", 0.1, 10000.0, &o.candidate_radius_m);
  f.GetNumber("relocalization_radius_m", 0.1, 10000.0, &o.relocalization_radius_m);
  f.GetNumber("downlink_budget", 0.0, 1e12, &o.downlink.budget_bytes_per_s);
  f.GetNumber("downlink_burst_s", 1e-3, 3600.0, &o.downlink.burst_s);
  uint64_t capacity = o.downlink.cache_capacity;
  f.GetUint64("cache_capacity", 1, uint64_t{1} << 32, &capacity);
  o.downlink.cache_capacity = capacity;
  if (const YAML::Node* p = f.Find("partitions")) {
    if (!p->IsSequence() || p->size() == 0) f.Fail("partitions", "must be a non-empty list of partition names");
    partitions_.clear();
    for (const YAML::Node& n : *p) {
      if (!n.IsScalar()) f.Fail("partitions", "must list partition names, not " + DescribeYaml(n));
      partitions_.push_back(n.Scalar());
    }
  }
  f.GetString("pool", &pool_name_);
  f.GetNumber("pool_lease_s", 0.1, 3600.0, &pool_lease_s_);
  std::string why;
  if (!o.Check(&why)) f.Fail("options", why);
  options_ = o;
  if (!pool_name_.empty()) {
    pool_.emplace(name(), static_cast<int64_t>(pool_lease_s_ * 1e9));
    status_topic_.emplace(participant(), dds::topics::kServiceStatus);
    statuses_.emplace(participant(), *status_topic_);
    Watch(*statuses_);
  }
  replica_ = std::make_unique<service::MapReplica>(participant(), name());
  request_topic_.emplace(participant(), dds::topics::kLocalizationRequest);
  selection_topic_.emplace(participant(), dds::topics::kLandmarkSelection);
  requests_.emplace(participant(), *request_topic_, dds::Partitions{partitions_},
                    dds::KeepLast(request_topic_->qos(), dds::kAnswerReaderDepth));
  Watch(*requests_);
  Watch(replica_->version_reader());
  Watch(replica_->chunk_reader());
}

std::string LandmarkSelectorService::EffectiveOptions() const {
  std::ostringstream s;
  s << "ranking: " << localization::RankingFunctionName(options_.ranker.function) << "\n"
    << "sr: " << options_.ranker.selection.selection_ratio << "\n"
    << "max_landmarks: "
    << (options_.ranker.selection.max_landmarks == std::numeric_limits<size_t>::max()
            ? std::string("0  # no cap")
            : std::to_string(options_.ranker.selection.max_landmarks))
    << "\n"
    << "candidate_radius_m: " << options_.candidate_radius_m << "\n"
    << "relocalization_radius_m: " << options_.relocalization_radius_m << "\n"
    << "downlink_budget: " << options_.downlink.budget_bytes_per_s
    << (options_.downlink.budget_bytes_per_s > 0 ? "" : "  # none but what each vehicle asks for") << "\n"
    << "downlink_burst_s: " << options_.downlink.burst_s << "\n"
    << "cache_capacity: " << options_.downlink.cache_capacity << "\n"
    << "partitions: [";
  for (size_t i = 0; i < partitions_.size(); ++i) s << (i ? ", " : "") << '"' << partitions_[i] << '"';
  s << "]\n"
    << "pool: " << (pool_name_.empty() ? "\"\"  # none: every vehicle of the partitions" : pool_name_) << "\n"
    << "pool_lease_s: " << pool_lease_s_;
  return s.str();
}

nlohmann::json LandmarkSelectorService::Detail() const {
  nlohmann::json vehicles = nlohmann::json::object();
  for (const auto& [vehicle, link] : links_) {
    nlohmann::json v = {{"selections", link->selections},
                        {"downlink_payload_bytes", link->payload_bytes},
                        {"downlink_wire_bytes", link->wire_bytes}};
    if (selector_) {
      if (const auto* stats = selector_->Stats(vehicle)) {
        v["feedback_applied"] = stats->feedback_applied;
        v["feedback_dropped"] = stats->feedback_dropped;
        v["landmarks_sent"] = stats->landmarks_sent;
        v["downlink_records"] = stats->downlink.records;
        v["downlink_deferred"] = stats->downlink.deferred;
        v["downlink_filled"] = stats->downlink.filled;
        v["downlink_bytes"] = stats->downlink.bytes;
        v["downlink_evicted"] = stats->downlink.evicted;
        v["downlink_resets"] = stats->downlink.resets;
        v["downlink_over_budget"] = stats->downlink.over_budget;
      }
    }
    vehicles[vehicle] = v;
  }
  const auto map = replica_ ? replica_->map() : nullptr;
  return {{"ranking", localization::RankingFunctionName(options_.ranker.function)},
          {"sr", options_.ranker.selection.selection_ratio},
          {"map_version", map ? map->version() : 0},
          {"map_landmarks", map ? map->landmarks().size() : 0},
          {"maps_installed", maps_installed_},
          {"replica_bytes", replica_ ? replica_->bytes_received() : 0},
          {"vehicles", vehicles},
          {"pool", pool_name_},
          {"pool_members", pool_ ? nlohmann::json(pool_->Live(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                                                  std::chrono::steady_clock::now().time_since_epoch())
                                                                  .count()))
                                 : nlohmann::json::array()},
          {"requests_left_to_pool", left_to_pool_}};
}

LandmarkSelectorService::VehicleLink& LandmarkSelectorService::LinkOf(const std::string& vehicle) {
  auto it = links_.find(vehicle);
  if (it == links_.end()) {
    auto link = std::make_unique<VehicleLink>(VehicleLink{
        dds::Writer<msg::LandmarkSelection>(participant(), *selection_topic_, dds::VehiclePartition(vehicle))});
    it = links_.emplace(vehicle, std::move(link)).first;
  }
  return *it->second;
}

void LandmarkSelectorService::Answer(const msg::LocalizationRequest& m) {
  const localization::SelectionRequest request = localization::FromMessage(m);
  localization::Selection selection;
  if (!selector_) {
    selection.request_id = request.request_id;
    selection.purpose = request.purpose;
    selection.status = "the selector has no map yet";
  } else {
    selection = selector_->Select(m.vehicle_id, request);
  }
  const msg::LandmarkSelection out = localization::ToMessage(selection, m.vehicle_id, m.header.stamp_ns);
  VehicleLink& link = LinkOf(m.vehicle_id);
  link.writer.Write(out);
  const size_t payload = msg::Encode(out).size();
  ++link.selections;
  link.payload_bytes += payload;
  link.wire_bytes += dds::WireBytesEstimate(payload);
  CountOut();
}

size_t LandmarkSelectorService::OnSpin() {
  size_t n = 0;
  try {
    if (replica_->Spin()) {
      const auto map = replica_->map();
      if (selector_) {
        selector_->SetMap(map);
      } else {
        selector_.emplace(map, options_);
      }
      ++maps_installed_;
      ++n;
      if (pool_ && maps_installed_ == 1) RequestStatus();  // the pool learns at once that it serves
    }
  } catch (const InputError& e) {
    Reject("map chunk", e.what());
  }
  // The newest request of each vehicle is answered, as the topic's keep-last 1 did before the
  // reader kept more (qos.h, kAnswerReaderDepth): a selector that fell behind answers the newest
  // frame, and a superseded request costs no selection and no downlink.
  std::map<std::string, msg::LocalizationRequest> newest;
  n += TakeEach(*requests_, "localization request", [&](const msg::LocalizationRequest& m) {
    newest.insert_or_assign(m.vehicle_id, m);  // in the order the vehicle sent them
  });
  const int64_t now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                             std::chrono::steady_clock::now().time_since_epoch()).count();
  if (pool_) n += UpdatePool(now_ns);
  for (const auto& [vehicle, m] : newest) {
    if (pool_ && !pool_->Serves(vehicle, now_ns)) {
      ++left_to_pool_;
      continue;
    }
    try {
      Answer(m);
    } catch (const InputError& e) {
      Reject("localization request", e.what());
    }
  }
  return n;
}

size_t LandmarkSelectorService::UpdatePool(int64_t now_ns) {
  pool_->SetSelfServing(selector_.has_value());
  const std::vector<msg::ServiceStatus> taken = statuses_->Take(256);
  for (const msg::ServiceStatus& s : taken) {
    if (s.service != "landmark-selector" || s.name == name()) continue;
    const auto detail = nlohmann::json::parse(s.detail_json, nullptr, false);
    const bool member = !detail.is_discarded() && detail.value("pool", std::string()) == pool_name_;
    if (!member) continue;
    pool_->Announce(s.name, s.state == msg::LifecycleState::kActive && detail.value("map_version", uint64_t{0}) > 0,
                    now_ns);
  }
  return taken.size();
}

void LandmarkSelectorService::Tick(int64_t now_ns) {
  if (replica_) replica_->Tick(now_ns);
}

}  // namespace perennial::services
