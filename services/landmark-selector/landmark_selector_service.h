#pragma once
// The landmark selector (cloud side): localization::LandmarkSelector over a replica of the map
// (service::MapReplica), answering the localization requests of the vehicles it serves.
//
//   in   localization requests (partitions `partitions`, default every vehicle: "vehicle/*"),
//        map versions and map chunks (the replica)
//   out  landmark selections, each in its vehicle's partition vehicle/<id>; map requests
//
// Selectors scale by instances: each serves the vehicles of its partitions with its own replica.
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
};

}  // namespace perennial::services
