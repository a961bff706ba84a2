// interop_fastdds_subscriber: a subscriber built with eProsima Fast DDS, on the types fastddsgen
// generated from idl/, that joins a Perennial mesh and prints what it receives.
//
//   interop_fastdds_subscriber --domain-id D --vehicle car-1 [--participant-id 30]
//                              [--peer-indices 33]
//
// It reads the pose estimates of one vehicle (perennial/localization/pose in partition
// "vehicle/<id>", best effort as the mesh's stream class) and the map version
// (perennial/map/version in the default partition; reliable, transient-local, keep-last 1: the
// latched state class), and prints one JSON line per sample on stdout, with every field of the
// IDL type:
//
//   {"topic":"perennial/localization/pose","partition":"vehicle/car-1","sample":{...}}
//   {"topic":"perennial/map/version","partition":"","sample":{...}}
//
// plus one line per event: {"event":"ready",...} once the participant is up and
// {"event":"matched","topic":...,"writers":N} whenever a reader's matched writers change.
// Doubles are printed so that they parse back to the same bits. SIGINT or SIGTERM end it (exit 0);
// errors go to stderr with exit 1.
//
// Transport: UDPv4 on 127.0.0.1 only, no multicast. The built-in transports (shared memory, and
// UDPv4 on every interface) are off; the participant listens on the unicast ports of its
// participant id in the RTPS port scheme, given explicitly, which also keeps Fast DDS from joining
// its default discovery multicast group. Discovery is unicast both ways: Cyclone DDS with Peers
// 127.0.0.1 and ParticipantIndex auto announces itself to the discovery ports of participant
// indices 0 .. MaxAutoParticipantIndex (so a participant id in that range is found), and this
// program announces itself to the same ports (--peer-indices), where the mesh's processes listen.
#include <signal.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/subscriber/qos/SubscriberQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <iostream>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "localizationPubSubTypes.h"
#include "mapPubSubTypes.h"

namespace {

namespace fdds = eprosima::fastdds::dds;
namespace frtps = eprosima::fastrtps::rtps;
using Json = nlohmann::ordered_json;  // fields in IDL order, for a reader of the output

// The topics as libs/dds/include/perennial/dds/topics.h declares them (a Fast DDS program cannot
// include that Cyclone-side header).
constexpr const char* kPoseTopic = "perennial/localization/pose";
constexpr const char* kMapVersionTopic = "perennial/map/version";

// RTPS 2.x well-known ports (9.6.1.1): PB + DG * domain + d1/d3 + PG * participant.
constexpr std::uint32_t kPortBase = 7400, kDomainGain = 250, kParticipantGain = 2;
constexpr std::uint32_t kMetaUnicastOffset = 10, kUserUnicastOffset = 11;

std::uint32_t MetaUnicastPort(std::uint32_t domain, std::uint32_t participant) {
  return kPortBase + kDomainGain * domain + kMetaUnicastOffset + kParticipantGain * participant;
}
std::uint32_t UserUnicastPort(std::uint32_t domain, std::uint32_t participant) {
  return kPortBase + kDomainGain * domain + kUserUnicastOffset + kParticipantGain * participant;
}
frtps::Locator_t Loopback(std::uint32_t port) {
  frtps::Locator_t locator;
  locator.kind = LOCATOR_KIND_UDPv4;
  frtps::IPLocator::setIPv4(locator, 127, 0, 0, 1);
  locator.port = port;
  return locator;
}

// ---- the generated types as JSON, every field ----

Json ToJson(const perennial::msg::Header& h) { return Json{{"stamp_ns", h.stamp_ns()}, {"frame_id", h.frame_id()}}; }
Json ToJson(const perennial::msg::Pose& p) {
  const auto& t = p.position();
  const auto& q = p.orientation();
  return Json{{"position", {{"x", t.x()}, {"y", t.y()}, {"z", t.z()}}},
              {"orientation", {{"x", q.x()}, {"y", q.y()}, {"z", q.z()}, {"w", q.w()}}}};
}
Json ToJson(const perennial::msg::PoseEstimate& m) {
  return Json{{"header", ToJson(m.header())},
              {"vehicle_id", m.vehicle_id()},
              {"frame_index", m.frame_index()},
              {"request_id", m.request_id()},
              {"map_version", m.map_version()},
              {"localized", m.localized()},
              {"relocalization", m.relocalization()},
              {"verified", m.verified()},
              {"status", m.status()},
              {"prior_map_from_body", ToJson(m.prior_map_from_body())},
              {"map_from_body", ToJson(m.map_from_body())},
              {"covariance", m.covariance()},
              {"candidate_count", m.candidate_count()},
              {"selected_count", m.selected_count()},
              {"match_count", m.match_count()},
              {"inlier_count", m.inlier_count()},
              {"has_reference", m.has_reference()},
              {"reference_inlier_count", m.reference_inlier_count()},
              {"observed_landmarks", m.observed_landmarks()},
              {"solve_seconds", m.solve_seconds()}};
}
Json ToJson(const perennial::msg::MapVersion& m) {
  return Json{{"header", ToJson(m.header())},          {"map_id", m.map_id()},
              {"version", m.version()},                {"session_count", m.session_count()},
              {"vertex_count", m.vertex_count()},      {"landmark_count", m.landmark_count()},
              {"change", m.change()}};
}

// One line per sample or event; the listeners of both readers may run on different receive
// threads, and a line must never interleave with another.
class Output {
 public:
  void Line(const Json& line) {
    const std::lock_guard<std::mutex> lock(mutex_);
    // nlohmann prints a double in the shortest form that parses back to the same value.
    std::cout << line.dump() << '\n' << std::flush;
  }

 private:
  std::mutex mutex_;
};

// Takes every sample as it arrives and prints it. T is the generated type.
template <typename T>
class PrintingListener : public fdds::DataReaderListener {
 public:
  PrintingListener(Output& out, std::string topic, std::string partition)
      : out_(out), topic_(std::move(topic)), partition_(std::move(partition)) {}

  void on_data_available(fdds::DataReader* reader) override {
    T sample;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&sample, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;  // a dispose or unregister notice carries no sample
      out_.Line(Json{{"topic", topic_}, {"partition", partition_}, {"sample", ToJson(sample)}});
    }
  }
  void on_subscription_matched(fdds::DataReader*, const fdds::SubscriptionMatchedStatus& status) override {
    out_.Line(Json{{"event", "matched"}, {"topic", topic_}, {"writers", status.current_count}});
  }
  void on_requested_incompatible_qos(fdds::DataReader*, const fdds::RequestedIncompatibleQosStatus& status) override {
    // A writer on the topic that does not match is a bug of this program's QoS: say so.
    std::fprintf(stderr, "interop_fastdds_subscriber: incompatible QoS on %s (policy id %u)\n", topic_.c_str(),
                 static_cast<unsigned>(status.last_policy_id));
  }

 private:
  Output& out_;
  std::string topic_;
  std::string partition_;
};

struct Args {
  std::uint32_t domain_id = 0;
  std::string vehicle;
  std::uint32_t participant_id = 30;
  std::uint32_t peer_indices = 33;
};

int Run(const Args& args) {
  if (UserUnicastPort(args.domain_id, std::max(args.participant_id, args.peer_indices)) > 65535) {
    throw std::runtime_error("domain " + std::to_string(args.domain_id) +
                             " with these participant ids has ports above 65535");
  }
  fdds::DomainParticipantQos pqos;
  pqos.name("interop_fastdds_subscriber");
  pqos.transport().use_builtin_transports = false;
  auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
  udp->interfaceWhiteList.push_back("127.0.0.1");
  pqos.transport().user_transports.push_back(udp);
  auto& wire = pqos.wire_protocol();
  wire.participant_id = static_cast<std::int32_t>(args.participant_id);
  // Explicit unicast locators: without them Fast DDS would also listen on its default multicast
  // locator for discovery.
  wire.builtin.metatrafficUnicastLocatorList.push_back(Loopback(MetaUnicastPort(args.domain_id, args.participant_id)));
  wire.default_unicast_locator_list.push_back(Loopback(UserUnicastPort(args.domain_id, args.participant_id)));
  for (std::uint32_t i = 0; i < args.peer_indices; ++i) {
    if (i != args.participant_id) {
      wire.builtin.initialPeersList.push_back(Loopback(MetaUnicastPort(args.domain_id, i)));
    }
  }

  fdds::DomainParticipantFactory* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipant* participant = factory->create_participant(args.domain_id, pqos);
  if (participant == nullptr) {
    throw std::runtime_error("cannot create the participant (is port " +
                             std::to_string(MetaUnicastPort(args.domain_id, args.participant_id)) + " in use?)");
  }

  // The type names are the IDL's scoped names, as Cyclone's idlc registers them
  // ("perennial::msg::PoseEstimate"): readers and writers match on topic and type name.
  fdds::TypeSupport pose_type(new perennial::msg::PoseEstimatePubSubType());
  fdds::TypeSupport version_type(new perennial::msg::MapVersionPubSubType());
  if (pose_type.register_type(participant) != ReturnCode_t::RETCODE_OK ||
      version_type.register_type(participant) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("cannot register the types");
  }
  fdds::Topic* pose_topic = participant->create_topic(kPoseTopic, pose_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Topic* version_topic =
      participant->create_topic(kMapVersionTopic, version_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (pose_topic == nullptr || version_topic == nullptr) throw std::runtime_error("cannot create the topics");

  Output out;
  const std::string partition = "vehicle/" + args.vehicle;
  fdds::SubscriberQos vehicle_qos = fdds::SUBSCRIBER_QOS_DEFAULT;
  vehicle_qos.partition().push_back(partition.c_str());
  fdds::Subscriber* vehicle_subscriber = participant->create_subscriber(vehicle_qos);
  fdds::Subscriber* default_subscriber = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (vehicle_subscriber == nullptr || default_subscriber == nullptr) {
    throw std::runtime_error("cannot create the subscribers");
  }

  // The stream class: best effort (a reliable reader would not match a best-effort writer),
  // volatile. The history is deeper than the writers' 8 so that a burst is not overwritten
  // before the listener takes it. fastddsgen sizes its buffers for sequences of 100 elements;
  // a larger sample (observed_landmarks) needs the reallocating payload pool.
  fdds::DataReaderQos pose_qos = fdds::DATAREADER_QOS_DEFAULT;
  pose_qos.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
  pose_qos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  pose_qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  pose_qos.history().depth = 256;
  pose_qos.endpoint().history_memory_policy = frtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  // The latched state class: reliable and transient-local, so that this late joiner gets the
  // newest version; keep-last 1 per map.
  fdds::DataReaderQos version_qos = fdds::DATAREADER_QOS_DEFAULT;
  version_qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  version_qos.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  version_qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  version_qos.history().depth = 1;
  version_qos.endpoint().history_memory_policy = frtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;

  PrintingListener<perennial::msg::PoseEstimate> pose_listener(out, kPoseTopic, partition);
  PrintingListener<perennial::msg::MapVersion> version_listener(out, kMapVersionTopic, "");
  fdds::DataReader* pose_reader = vehicle_subscriber->create_datareader(pose_topic, pose_qos, &pose_listener);
  fdds::DataReader* version_reader =
      default_subscriber->create_datareader(version_topic, version_qos, &version_listener);
  if (pose_reader == nullptr || version_reader == nullptr) throw std::runtime_error("cannot create the readers");

  out.Line(Json{{"event", "ready"},
                {"domain_id", args.domain_id},
                {"participant_id", args.participant_id},
                {"metatraffic_unicast_port", MetaUnicastPort(args.domain_id, args.participant_id)}});

  // Everything else happens on Fast DDS's threads; this one waits for the end signal (blocked in
  // main before any thread was started, so it is delivered here).
  sigset_t stop;
  sigemptyset(&stop);
  sigaddset(&stop, SIGINT);
  sigaddset(&stop, SIGTERM);
  int signal_number = 0;
  sigwait(&stop, &signal_number);

  participant->delete_contained_entities();
  factory->delete_participant(participant);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Before Fast DDS starts its threads, which inherit the mask: only sigwait receives them.
  sigset_t stop;
  sigemptyset(&stop);
  sigaddset(&stop, SIGINT);
  sigaddset(&stop, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop, nullptr);

  CLI::App app{"A Fast DDS subscriber of the mesh's pose estimates and map version (JSON lines on stdout)"};
  Args args;
  app.add_option("--domain-id", args.domain_id, "DDS domain id of the mesh")->required()->check(CLI::Range(0, 232));
  app.add_option("--vehicle", args.vehicle, "Vehicle whose pose estimates to read (partition vehicle/<id>)")
      ->required();
  app.add_option("--participant-id", args.participant_id,
                 "RTPS participant id: the unicast ports, outside the indices the mesh's processes take")
      ->capture_default_str()
      ->check(CLI::Range(0, 119));
  app.add_option("--peer-indices", args.peer_indices,
                 "Announce to the discovery ports of participant indices 0..N-1 (Cyclone's MaxAutoParticipantIndex + 1)")
      ->capture_default_str()
      ->check(CLI::Range(1, 120));
  CLI11_PARSE(app, argc, argv);
  try {
    return Run(args);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "interop_fastdds_subscriber: error: %s\n", e.what());
    return 1;
  }
}
