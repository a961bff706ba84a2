// perennial replay FILE.mcap [--topic T]... [--vehicle ID] [--rate R | --step]: a recording of
// `perennial record` back into the mesh, the recorded bytes as they are (dds_writecdr), each
// channel on its DDS topic with its QoS class and in its partitions. --step publishes one frame
// (with the fix and the odometry recorded before it) at a time and waits for its pose estimate, as
// `perennial play --step` does; --rate R follows the recording's clock R times as fast. Samples
// that do not decode (a recording of a faulty peer: bench/malformed) go out as they are with
// --rate, counted as "undecodable"; --step refuses them, since it paces by the frames' stamps.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <thread>

#include "commands.h"
#include "mesh_recording.h"
#include "perennial/common/error.h"
#include "perennial/common/progress.h"
#include "perennial/dds/serialized.h"
#include "perennial/io/recording.h"
#include "perennial/localization/messages.h"
#include "perennial/localization/sortie_localizer.h"
#include "perennial/msg/messages_schema.h"
#include "vehicle_link.h"

namespace perennial::cli {
namespace {

using Clock = std::chrono::steady_clock;

struct ReplayArgs {
  std::string file;
  std::vector<std::string> topics;
  std::string vehicle;
  double rate = 1.0;
  bool step = false;
  double wait_s = 60.0;
  double timeout_s = 30.0;
  bool quiet = false;
  MeshArgs mesh;
};

// Without --topic: the vehicle's sensors, what `perennial play` publishes, and the vehicle's link
// (its downlink budget, which the vehicle announces and no service of the mesh produces). The rest
// of a recording (estimates, selections, statuses, the map) is what a running mesh produces itself.
const std::set<std::string_view>& SensorTopics() {
  static const std::set<std::string_view> topics = {dds::topics::kRig.name,           dds::topics::kFix.name,
                                                    dds::topics::kGnss.name,          dds::topics::kVehicleLink.name,   dds::topics::kWheelOdometry.name,
                                                    dds::topics::kImu.name,           dds::topics::kImages.name,
                                                    dds::topics::kFeatures.name};
  return topics;
}

// One channel of the recording as replay publishes it.
struct ReplayChannel {
  std::string topic;  // the MCAP channel's
  dds::TopicInfo info;
  std::string qos;
  std::vector<std::string> partitions;
  std::unique_ptr<dds::AnyTopic> dds_topic;
  std::unique_ptr<dds::SerializedWriter> writer;
  bool frames = false;  // features or images: the unit of --step
  bool fix = false;
};

struct ReplayMessage {
  uint16_t channel = 0;
  int64_t publish_ns = 0;
  int64_t log_ns = 0;
  std::vector<uint8_t> data;
  std::optional<int64_t> stamp_ns;  // of a frame or a fix
  std::string undecodable;          // a frame or fix that does not decode: why
  std::string frame;                // names a frame in errors
};

std::string Field(const io::McapChannel& c, std::string_view key) {
  const auto it = c.metadata.find(std::string(key));
  return it == c.metadata.end() ? std::string() : it->second;
}

// The channels to replay, checked against this build's table of topics and its IDL.
std::map<uint16_t, ReplayChannel> SelectChannels(io::McapReader& reader, const ReplayArgs& args) {
  const std::string file = reader.path().string();
  std::map<uint16_t, ReplayChannel> out;
  std::set<std::string> requested(args.topics.begin(), args.topics.end()), found;
  bool any_dds = false;
  for (const auto& [id, c] : reader.channels()) {
    const std::string dds_topic = Field(c, kDdsTopicMetadataKey);
    if (dds_topic.empty()) continue;
    any_dds = true;
    if (args.topics.empty() ? !SensorTopics().contains(dds_topic) : !requested.contains(dds_topic)) continue;
    const auto info = dds::FindTopic(dds_topic);
    if (!info) {
      throw InputError(file + ": channel " + c.topic + " names DDS topic " + dds_topic + ", not a topic of the mesh");
    }
    ReplayChannel channel;
    channel.topic = c.topic;
    channel.info = *info;
    const std::string type = Field(c, kDdsTypeMetadataKey);
    if (type != info->type_name) {
      throw InputError(file + ": channel " + c.topic + " carries " + (type.empty() ? "no type" : type) + ", but " +
                       dds_topic + " carries " + std::string(info->type_name));
    }
    // The bytes go out undecoded: they must be of the IDL this build's services decode.
    const auto schema = reader.schemas().find(c.schema_id);
    const msg::MessageSchema expected = msg::SchemaFor(type, info->idl_file);
    if (schema == reader.schemas().end() || schema->second.encoding != expected.encoding ||
        schema->second.data != expected.data) {
      throw InputError(file + ": channel " + c.topic + " was recorded with another IDL of " + type +
                       " than this build's; its bytes would not decode");
    }
    // The class the mesh's readers have now, not the recorded one: a recording made while the
    // odometry was a best-effort stream would not match its reliable readers.
    channel.qos = info->qos;
    const auto partitions = nlohmann::json::parse(Field(c, kDdsPartitionsMetadataKey), nullptr, false);
    if (!partitions.is_array()) throw InputError(file + ": channel " + c.topic + " has no partitions in its metadata");
    for (const auto& p : partitions) {
      const std::string name = p.is_string() ? p.get<std::string>() : std::string("*");
      if (name.find_first_of("*?") != std::string::npos) {
        throw InputError(file + ": channel " + c.topic + " was recorded without knowing its writer's partition");
      }
      channel.partitions.push_back(name);
    }
    if (!args.vehicle.empty() && info->per_vehicle &&
        channel.partitions != std::vector<std::string>{dds::VehiclePartition(args.vehicle).names[0]}) {
      continue;
    }
    channel.frames = dds_topic == dds::topics::kFeatures.name || dds_topic == dds::topics::kImages.name;
    channel.fix = dds_topic == dds::topics::kFix.name;
    found.insert(dds_topic);
    out.emplace(id, std::move(channel));
  }
  if (!any_dds) {
    throw InputError(file + " is not a recording of perennial record (no channel names a DDS topic); a sortie plays "
                            "with perennial play --sortie");
  }
  for (const std::string& t : requested) {
    if (!found.contains(t)) {
      throw InputError(file + " has no channel of topic " + t +
                       (args.vehicle.empty() ? "" : " for vehicle " + args.vehicle));
    }
  }
  if (out.empty()) throw InputError(file + " holds none of the topics to replay");
  return out;
}

// The vehicles whose frames the replay holds (from the partitions of the frame channels).
std::set<std::string> FrameVehicles(const std::map<uint16_t, ReplayChannel>& channels) {
  std::set<std::string> vehicles;
  for (const auto& [id, c] : channels) {
    if (!c.frames) continue;
    for (const std::string& p : c.partitions) vehicles.insert(p.substr(p.find('/') + 1));
  }
  return vehicles;
}

// --step paces one vehicle's frames.
void CheckStep(const std::set<std::string>& vehicles, const std::string& file) {
  if (vehicles.empty()) {
    throw InputError("--step paces the replay by frames, and " + file + " holds no feature frames or images to replay");
  }
  if (vehicles.size() > 1) {
    std::string names;
    for (const std::string& v : vehicles) names += (names.empty() ? "" : ", ") + v;
    throw InputError("--step replays one vehicle, and " + file + " holds frames of " + names + ": pick one with --vehicle");
  }
}

// Every message to replay, in the order their writers published them (the log time is when the
// recorder took them, which interleaves topics differently).
std::vector<ReplayMessage> LoadMessages(io::McapReader& reader, const std::map<uint16_t, ReplayChannel>& channels) {
  io::McapReadOptions options;
  for (const auto& [id, c] : channels) options.topics.push_back(c.topic);
  std::vector<ReplayMessage> out;
  reader.ReadMessages(options, [&](const io::McapMessageView& view) {
    const auto it = channels.find(view.channel->id);
    if (it == channels.end()) return true;
    ReplayMessage m;
    m.channel = it->first;
    m.publish_ns = view.publish_time_ns;
    m.log_ns = view.log_time_ns;
    m.data.assign(view.data.begin(), view.data.end());
    // The stamps pace --step and match estimates to frames. A sample that does not decode (a
    // recording of a faulty peer) goes out as it is, without one.
    try {
      if (it->second.fix) m.stamp_ns = msg::Decode<msg::PoseStamped>(view.data).header.stamp_ns;
      if (it->second.info.name == dds::topics::kFeatures.name) {
        const msg::FeatureFrame f = msg::Decode<msg::FeatureFrame>(view.data);
        m.stamp_ns = f.header.stamp_ns;
        m.frame = "frame " + std::to_string(f.frame_index) + " (stamp_ns " + std::to_string(f.header.stamp_ns) + ")";
      } else if (it->second.info.name == dds::topics::kImages.name) {
        m.stamp_ns = msg::Decode<msg::Image>(view.data).header.stamp_ns;
        m.frame = "the images of stamp_ns " + std::to_string(*m.stamp_ns);
      }
    } catch (const InputError& e) {
      m.undecodable = "message " + std::to_string(view.sequence) + " of " + view.channel->topic + ": " + e.what();
    }
    out.push_back(std::move(m));
    return true;
  });
  std::stable_sort(out.begin(), out.end(),
                   [](const ReplayMessage& a, const ReplayMessage& b) { return a.publish_ns < b.publish_ns; });
  return out;
}

void Run(const ReplayArgs& args) {
  if (!(args.rate > 0.0)) throw InputError("--rate must be > 0");
  io::McapReader reader = io::McapReader::Open(args.file);
  if (reader.status().damaged) {
    throw InputError(args.file + " is incomplete: the recording was cut short or damaged at byte " +
                     std::to_string(reader.status().damage_offset) + " (" + reader.status().message +
                     "); replay takes complete recordings only (perennial mcap info --recover shows what it holds)");
  }
  std::map<uint16_t, ReplayChannel> channels = SelectChannels(reader, args);
  const std::set<std::string> vehicles = FrameVehicles(channels);
  if (args.step) CheckStep(vehicles, args.file);
  std::vector<ReplayMessage> messages = LoadMessages(reader, channels);
  if (messages.empty()) throw InputError(args.file + " holds no message on the topics to replay");
  size_t undecodable = 0;
  for (const ReplayMessage& m : messages) {
    if (m.undecodable.empty()) continue;
    if (args.step) throw InputError(args.file + ": --step paces by the frames' stamps, and " + m.undecodable);
    ++undecodable;
  }

  const dds::Domain domain(MeshDomainOptions(args.mesh));
  const dds::Participant participant(domain);
  const ReplayChannel* frames = nullptr;
  for (auto& [id, c] : channels) {
    c.dds_topic = std::make_unique<dds::AnyTopic>(participant, c.info, c.qos);
    c.writer = std::make_unique<dds::SerializedWriter>(participant, *c.dds_topic, dds::Partitions{c.partitions});
    if (c.frames && (frames == nullptr || c.info.name == dds::topics::kFeatures.name)) frames = &c;
  }
  // One vehicle's frames go out once its mesh is ready, as in `perennial play`; --step then waits for
  // every frame's estimate, in real time they are collected as they come.
  std::unique_ptr<VehicleLink> link;
  if (vehicles.size() == 1) {
    link = std::make_unique<VehicleLink>(participant,
                                         VehicleLinkOptions{*vehicles.begin(), args.wait_s, args.timeout_s, "", 0.0});
    link->WaitForMesh(*frames->writer,
                      frames->info.name == dds::topics::kFeatures.name ? "pose solver" : "camera front-end");
  } else {
    // Several vehicles: a best-effort frame sent before its reader matched would be lost.
    for (const auto& [id, c] : channels) {
      if (c.frames && !c.writer->WaitForReaders(1, std::chrono::duration_cast<std::chrono::nanoseconds>(
                                                       std::chrono::duration<double>(args.wait_s)))) {
        throw InputError("nothing of the mesh reads " + c.topic + " (is it launched, with the same --tag?)");
      }
    }
  }

  Progress progress("replay " + std::filesystem::path(args.file).filename().string(), messages.size(), !args.quiet);
  std::map<std::string, uint64_t> published;
  size_t frame_count = 0;
  const Clock::time_point t0 = Clock::now();
  // The recording's clock starts when the recorder did: a latched sample written long before (a
  // rig the recorder got as a late joiner) goes out at the start, not after that wait.
  int64_t first_ns = messages.front().log_ns;
  for (const ReplayMessage& m : messages) first_ns = std::min(first_ns, m.log_ns);
  for (size_t i = 0; i < messages.size(); ++i) {
    const ReplayMessage& m = messages[i];
    const ReplayChannel& c = channels.at(m.channel);
    if (!args.step) {
      const int64_t since_start = std::max<int64_t>(0, m.publish_ns - first_ns);
      const auto due = t0 + std::chrono::nanoseconds(static_cast<int64_t>(static_cast<double>(since_start) / args.rate));
      if (link) {
        link->CollectUntil(due);  // the player clock, collecting the estimates meanwhile
      } else {
        std::this_thread::sleep_until(due);
      }
    }
    if (link && c.frames && m.stamp_ns) link->FramePublished(*m.stamp_ns);
    const bool wait_for_fix = link && args.step && c.fix;
    const std::uint64_t fixes_before = wait_for_fix ? link->FixesTaken() : 0;
    c.writer->Write(m.data);
    ++published[c.topic];
    if (wait_for_fix) link->WaitForFix(*m.stamp_ns, fixes_before);
    if (c.frames && m.stamp_ns) {
      // A frame of several cameras is several images with one stamp: its estimate follows the last.
      const bool last_of_frame = i + 1 == messages.size() || !channels.at(messages[i + 1].channel).frames ||
                                 messages[i + 1].stamp_ns != m.stamp_ns;
      if (last_of_frame) {
        ++frame_count;
        if (args.step) link->WaitForEstimate(*m.stamp_ns, m.frame);
      }
    }
    progress.Advance();
  }
  if (link && !args.step) link->CollectRemaining(frame_count, std::chrono::seconds(2));
  progress.Finish();

  nlohmann::json doc = {{"file", args.file},
                        {"mode", args.step ? "step" : "rate " + std::to_string(args.rate)},
                        {"messages", messages.size()},
                        {"published", published},
                        {"frames", frame_count},
                        {"undecodable", undecodable},
                        {"seconds", std::chrono::duration<double>(Clock::now() - t0).count()}};
  if (link) {
    std::vector<localization::SortieIteration> iterations;
    std::vector<double> latencies_ms;
    for (const auto& [stamp, e] : link->estimates()) {
      localization::SortieIteration iteration;
      iteration.frame_index = e.estimate.frame_index;
      iteration.result = localization::FromMessage(e.estimate);
      iterations.push_back(std::move(iteration));
      latencies_ms.push_back(e.latency_ms);
    }
    doc["vehicle"] = *vehicles.begin();
    doc["estimates"] = iterations.size();
    doc["localization"] = LocalizationJson(localization::SummarizeIterations(std::move(iterations)));
    doc["downlink_selections"] = link->selections_received();
    doc["downlink_bytes"] = link->downlink_bytes();
    doc["latency_ms"] = PercentilesJson(std::move(latencies_ms));
  }
  PrintJson(doc);
}

}  // namespace

void RegisterReplayCommands(CLI::App& app) {
  auto args = std::make_shared<ReplayArgs>();
  CLI::App* cmd = app.add_subcommand(
      "replay", "Publish a recording of perennial record into the mesh again, byte for byte; prints what was "
                "published (and with --step the vehicle's estimates) as JSON");
  cmd->add_option("file", args->file, "The recording (MCAP, from perennial record)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--topic", args->topics,
                  "A DDS topic to replay (repeatable; default: the vehicle's sensors and link: rig, fix, link, wheel "
                  "odometry, imu, images, features)");
  cmd->add_option("--vehicle", args->vehicle, "Replay only this vehicle's per-vehicle channels");
  cmd->add_option("--rate", args->rate, "Real-time factor of the recording's clock")->capture_default_str();
  cmd->add_flag("--step", args->step,
                "One frame at a time (with the fix and odometry before it), each once its pose estimate came back");
  cmd->add_option("--wait", args->wait_s, "Seconds to wait for the mesh to be ready (--step)")->capture_default_str();
  cmd->add_option("--timeout", args->timeout_s, "Seconds to wait for one pose in --step")->capture_default_str();
  cmd->add_flag("--quiet", args->quiet, "No progress on stderr");
  AddMeshOptions(cmd, &args->mesh);
  cmd->callback([args] {
    if (args->step && args->rate != 1.0) throw InputError("--step and --rate exclude each other");
    Run(*args);
  });
}

}  // namespace perennial::cli
