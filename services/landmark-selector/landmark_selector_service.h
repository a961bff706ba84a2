#pragma once
// The landmark selector (cloud side): localization::LandmarkSelector over a replica of the map
// (service::MapReplica), answering the localization requests of the vehicles it serves.
//
//   in   localization requests (partitions `partitions`, default every vehicle: "vehicle/*"),
//        map versions and map chunks (the replica)
//   out  landmark selections, each in its vehicle's partition vehicle/<id>; map requests
//
// Selectors scale by instances: each serves the vehicles of its partitions with its own replica.
// Instances given the same `pool` name share the vehicles instead (common/pool.h: rendezvous
// hashing over the members whose statuses say they hold a map, each within pool_lease_s of its
// last status): every member reads every request and answers those of the vehicles it owns. A
// member that dies is dropped when its lease runs out, one that stops (or has no map) at once, and
// its vehicles go to the others; a member that joins takes the vehicles it wins. A vehicle's new
// selector does not know its cache and answers against an empty one (localization/downlink.h),
// so a move costs one cold selection; meanwhile the pose solver solves on its cache.
// A request that arrives before the first map is answered with a selection whose status says so
// (the vehicle dead-reckons and asks again with its next frame); a malformed request is rejected
// and counted. Every selection sent is counted per vehicle, in payload bytes (its CDR encoding)
// and estimated bytes on the wire.
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "perennial/dds/topics.h"
#include "perennial/localization/landmark_selector.h"
#include "perennial/service/map_replica.h"
#include "perennial/service/node.h"
#include "perennial/common/pool.h"

namespace perennial::services {

class LandmarkSelectorService : public service::Node {
 public:
  LandmarkSelectorService(const dds::Participant& participant, const std::string& name);
  ~LandmarkSelectorService() override;

  std::string EffectiveOptions() const override;
  nlohmann::json Detail() const override;
  void Tick(int64_t now_ns) override;

 protected:
  void OnConfigure(YamlFields& fields) override;
  size_t OnSpin() override;

 private:
  struct VehicleLink {
    dds::Writer<msg::LandmarkSelection> writer;
    uint64_t selections = 0;
    uint64_t payload_bytes = 0;
    uint64_t wire_bytes = 0;
  };
  void Answer(const msg::LocalizationRequest& request);
  // Takes the pool's statuses (a pool only); returns how many.
  size_t UpdatePool(int64_t now_ns);
  VehicleLink& LinkOf(const std::string& vehicle);

  localization::LandmarkSelectorOptions options_;
  std::vector<std::string> partitions_ = {"vehicle/*"};
  std::unique_ptr<service::MapReplica> replica_;
  std::optional<dds::Topic<msg::LocalizationRequest>> request_topic_;
  std::optional<dds::Topic<msg::LandmarkSelection>> selection_topic_;
  std::optional<dds::Reader<msg::LocalizationRequest>> requests_;
  std::map<std::string, std::unique_ptr<VehicleLink>> links_;
  std::optional<localization::LandmarkSelector> selector_;
  uint64_t maps_installed_ = 0;
  std::string pool_name_;          // empty: no pool, every request of the partitions is answered
  double pool_lease_s_ = 3.0;
  std::optional<Pool> pool_;
  std::optional<dds::Topic<msg::ServiceStatus>> status_topic_;
  std::optional<dds::Reader<msg::ServiceStatus>> statuses_;
  uint64_t left_to_pool_ = 0;      // requests of vehicles another member owns
};

}  // namespace perennial::services
