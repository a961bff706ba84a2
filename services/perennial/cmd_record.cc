// perennial record --out FILE.mcap [--topic T]... [--vehicle ID]... [--duration S]: the mesh's live
// topics as the wire carries them (raw CDR from dds_takecdr, never decoded) into an MCAP recording
// that describes itself: one channel per topic and writer partition, with the topic's IDL schema
// (omgidl) and, in the channel's metadata, the DDS topic, type, QoS class and partitions that
// `perennial replay` publishes it with again.
#include <fnmatch.h>
#include <pthread.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <thread>

#include "commands.h"
#include "mesh_recording.h"
#include "perennial/common/error.h"
#include "perennial/common/progress.h"
#include "perennial/dds/serialized.h"
#include "perennial/io/recording.h"
#include "perennial/msg/messages_schema.h"

namespace perennial::cli {
namespace {

using Clock = std::chrono::steady_clock;

struct RecordArgs {
  std::string out;
  std::vector<std::string> topics;
  std::vector<std::string> vehicles;
  double duration_s = 0.0;
  std::string compression = "zstd";
  bool quiet = false;
  MeshArgs mesh;
};

// The QoS of the topic's class with a deep history: the recorder takes every sample, and one
// that arrives while the previous batch is being written must not overwrite an untaken one.
// (Keep-all "queue" topics stay keep-all: the recorder is then one more reader they wait for.)
dds::Qos RecordingQos(const dds::Qos& topic_qos) {
  dds::Qos qos = topic_qos;
  dds_history_kind_t kind = DDS_HISTORY_KEEP_LAST;
  int32_t depth = 0;
  if (dds_qget_history(qos.get(), &kind, &depth) && kind == DDS_HISTORY_KEEP_LAST) {
    dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, 1024);
  }
  return qos;
}

std::string ChannelTopic(const std::vector<std::string>& partitions, std::string_view dds_topic) {
  std::string prefix;
  for (const std::string& p : partitions) prefix += (prefix.empty() ? "" : ",") + p;
  return prefix.empty() ? std::string(dds_topic) : prefix + "/" + std::string(dds_topic);
}

// SIGINT and SIGTERM are blocked in every thread (Cyclone's inherit the mask: block before the
// domain is created) and taken by one thread with sigwait, which wakes the recording loop through
// a guard condition: nothing runs in a signal handler.
class StopSignal {
 public:
  static void Block() {
    sigset_t set = Set();
    pthread_sigmask(SIG_BLOCK, &set, nullptr);
  }
  // Starts the waiting thread; `guard` must stay valid until the process ends or the guard is
  // deleted (a trigger on a deleted handle is an error Cyclone returns, not a crash).
  static void Watch(dds_entity_t guard) {
    std::thread([guard] {
      sigset_t set = Set();
      int signal = 0;
      if (sigwait(&set, &signal) == 0) {
        signal_ = signal;
        dds_set_guardcondition(guard, true);
      }
    }).detach();  // blocked in sigwait until a signal comes; ends with the process
  }
  static int signal() { return signal_.load(); }

 private:
  static sigset_t Set() {
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    return set;
  }
  static inline std::atomic<int> signal_{0};
};

class Recorder {
 public:
  Recorder(const dds::Participant& participant, const RecordArgs& args, io::McapWriter* writer)
      : writer_(writer) {
    for (const dds::TopicInfo& info : SelectedTopics(args.topics)) {
      auto source = std::make_unique<Source>();
      source->info = info;
      source->topic = std::make_unique<dds::AnyTopic>(participant, info);
      source->patterns = info.per_vehicle ? (args.vehicles.empty() ? dds::AllVehiclesPartition()
                                                                   : dds::VehiclePartitions(args.vehicles))
                                          : dds::Partitions{};
      source->reader = std::make_unique<dds::SerializedReader>(participant, *source->topic, source->patterns,
                                                               RecordingQos(source->topic->qos()));
      counts_[std::string(info.name)] = 0;
      sources_.push_back(std::move(source));
    }
  }

  void Attach(dds::WaitSet& waitset) const {
    for (const auto& source : sources_) waitset.Attach(*source->reader);
  }

  // Takes everything the readers hold into the file.
  void Drain() {
    const int64_t log_time = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                 std::chrono::system_clock::now().time_since_epoch())
                                 .count();
    for (auto& source : sources_) {
      for (;;) {
        std::vector<dds::SerializedSample> samples = source->reader->TakeSamples(256);
        if (samples.empty()) break;
        for (const dds::SerializedSample& s : samples) {
          Channel& channel = ChannelOf(*source, s.publication);
          // log time: when it was taken here; publish time: when its writer wrote it (the order
          // replay re-creates across topics).
          const int64_t publish_time = s.source_timestamp_ns > 0 ? s.source_timestamp_ns : log_time;
          writer_->Write(channel.id, channel.sequence++, log_time, publish_time, s.cdr);
          ++channel.messages;
          ++counts_[std::string(source->info.name)];
          ++messages_;
        }
      }
    }
  }

  uint64_t messages() const { return messages_; }
  size_t topic_count() const { return sources_.size(); }

  nlohmann::json Summary() const {
    nlohmann::json channels = nlohmann::json::array();
    for (const auto& [topic, c] : channels_) {
      channels.push_back({{"topic", topic},
                          {"dds_topic", c.dds_topic},
                          {"partitions", c.partitions},
                          {"type", c.type},
                          {"qos", c.qos},
                          {"messages", c.messages}});
    }
    return {{"messages", messages_}, {"topics", counts_}, {"channels", channels}};
  }

 private:
  struct Source {
    dds::TopicInfo info;
    std::unique_ptr<dds::AnyTopic> topic;
    dds::Partitions patterns;
    std::unique_ptr<dds::SerializedReader> reader;
    std::map<dds_instance_handle_t, std::string> channel_of_writer;
  };
  struct Channel {
    uint16_t id = 0;
    uint32_t sequence = 0;
    uint64_t messages = 0;
    std::string dds_topic, type, qos;
    std::vector<std::string> partitions;
  };

  static std::vector<dds::TopicInfo> SelectedTopics(const std::vector<std::string>& names) {
    std::vector<dds::TopicInfo> out;
    if (names.empty()) {
      for (const dds::TopicInfo& info : dds::AllTopics()) out.push_back(info);
      return out;
    }
    for (const std::string& name : names) {
      const auto info = dds::FindTopic(name);
      if (!info) {
        std::string known;
        for (const dds::TopicInfo& t : dds::AllTopics()) known += "\n  " + std::string(t.name);
        throw InputError("--topic " + name + " is not a topic of the mesh; the topics are:" + known);
      }
      const bool twice = std::any_of(out.begin(), out.end(), [&](const dds::TopicInfo& t) { return t.name == name; });
      if (!twice) out.push_back(*info);
    }
    return out;
  }

  // The partitions the sample was published in: those of its writer that this reader matched
  // (a selector serving several vehicles writes in all of theirs).
  static std::vector<std::string> SamplePartitions(const Source& source, dds_instance_handle_t publication) {
    std::vector<std::string> writer_partitions;
    try {
      writer_partitions = source.reader->PublicationPartitions(publication);
    } catch (const dds::DdsError&) {
      // The writer left before its sample was taken: its partition is the reader's when that is
      // exact, unknown (the reader's pattern, which replay refuses to write in) otherwise.
      return source.patterns.names;
    }
    std::vector<std::string> out;
    for (const std::string& p : writer_partitions) {
      for (const std::string& pattern : source.patterns.names) {
        if (fnmatch(pattern.c_str(), p.c_str(), 0) == 0) {
          out.push_back(p);
          break;
        }
      }
    }
    return out;
  }

  Channel& ChannelOf(Source& source, dds_instance_handle_t publication) {
    auto known = source.channel_of_writer.find(publication);
    if (known != source.channel_of_writer.end()) return channels_.at(known->second);
    const std::vector<std::string> partitions = SamplePartitions(source, publication);
    const std::string topic = ChannelTopic(partitions, source.info.name);
    source.channel_of_writer[publication] = topic;
    if (auto it = channels_.find(topic); it != channels_.end()) return it->second;

    const std::string type(source.info.type_name);
    auto schema = schema_ids_.find(type);
    if (schema == schema_ids_.end()) {
      const msg::MessageSchema s = msg::SchemaFor(type, source.info.idl_file);
      schema = schema_ids_.emplace(type, writer_->AddSchema(s.name, s.encoding, s.data)).first;
    }
    Channel channel;
    channel.dds_topic = source.info.name;
    channel.type = type;
    channel.qos = source.info.qos;
    channel.partitions = partitions;
    channel.id = writer_->AddChannel(topic, schema->second, msg::kMessageEncoding,
                                     {{std::string(io::kQosMetadataKey), channel.qos},
                                      {std::string(kDdsTopicMetadataKey), channel.dds_topic},
                                      {std::string(kDdsTypeMetadataKey), channel.type},
                                      {std::string(kDdsPartitionsMetadataKey), nlohmann::json(partitions).dump()}});
    return channels_.emplace(topic, std::move(channel)).first->second;
  }

  io::McapWriter* writer_;
  std::vector<std::unique_ptr<Source>> sources_;
  std::map<std::string, uint16_t> schema_ids_;
  std::map<std::string, Channel> channels_;
  std::map<std::string, uint64_t> counts_;
  uint64_t messages_ = 0;
};

void Run(const RecordArgs& args) {
  if (args.out.empty()) throw InputError("--out must name the recording");
  if (args.duration_s < 0.0) throw InputError("--duration must be >= 0 (0: until SIGINT or SIGTERM)");
  const auto compression = io::ParseMcapCompression(args.compression);
  if (!compression) throw InputError("--compression must be zstd, lz4 or none, not " + args.compression);
  for (const std::string& v : args.vehicles) dds::VehiclePartition(v);  // refuses a bad id before starting

  StopSignal::Block();
  const dds::DomainOptions domain_options = MeshDomainOptions(args.mesh);
  const dds::Domain domain(domain_options);
  const dds::Participant participant(domain);
  const dds::GuardCondition stop(participant);
  StopSignal::Watch(stop.handle());

  io::McapWriterOptions options;
  options.compression = *compression;
  io::McapWriter writer = io::McapWriter::Open(args.out, options);
  std::string vehicles;
  for (const std::string& v : args.vehicles) vehicles += (vehicles.empty() ? "" : ",") + v;
  const std::string profile = domain_options.config.front() == '<' ? "xml" : domain_options.config;
  writer.AddMetadata("perennial.record", {{"recorder", "perennial record"},
                                          {"dds_profile", profile},
                                          {"domain_id", std::to_string(domain_options.domain_id)},
                                          {"tag", domain_options.tag},
                                          {"vehicles", vehicles.empty() ? "*" : vehicles}});
  Recorder recorder(participant, args, &writer);
  dds::WaitSet waitset(participant);
  recorder.Attach(waitset);
  waitset.Attach(stop);

  if (!args.quiet) {
    std::fprintf(stderr, "record: %zu topics, vehicles %s, tag '%s': recording into %s (SIGINT or SIGTERM ends it)\n",
                 recorder.topic_count(), vehicles.empty() ? "*" : vehicles.c_str(), domain_options.tag.c_str(),
                 args.out.c_str());
  }
  Progress progress("record " + std::filesystem::path(args.out).filename().string(), 0, !args.quiet);
  const Clock::time_point start = Clock::now();
  const Clock::time_point end = args.duration_s > 0.0
                                    ? start + std::chrono::duration_cast<Clock::duration>(
                                                  std::chrono::duration<double>(args.duration_s))
                                    : Clock::time_point::max();
  std::string stopped_by = "duration";
  for (;;) {
    const Clock::time_point now = Clock::now();
    if (StopSignal::signal() != 0) {
      stopped_by = StopSignal::signal() == SIGINT ? "SIGINT" : "SIGTERM";
      break;
    }
    if (now >= end) break;
    // Wakes for data, for the stop signal or at the end; at least once a second for the progress.
    waitset.Wait(std::chrono::duration_cast<std::chrono::nanoseconds>(
        std::min<Clock::duration>(end - now, std::chrono::seconds(1))));
    recorder.Drain();
    progress.Update(recorder.messages());
  }
  recorder.Drain();
  writer.Close();
  progress.Finish();
  nlohmann::json doc = recorder.Summary();
  doc["out"] = args.out;
  doc["bytes"] = std::filesystem::file_size(args.out);
  doc["seconds"] = std::chrono::duration<double>(Clock::now() - start).count();
  doc["stopped_by"] = stopped_by;
  PrintJson(doc);
}

}  // namespace

void RegisterRecordCommands(CLI::App& app) {
  auto args = std::make_shared<RecordArgs>();
  CLI::App* cmd = app.add_subcommand(
      "record", "Record the mesh's live topics as raw CDR into MCAP (ends on SIGINT/SIGTERM or --duration); prints "
                "the messages per topic as JSON");
  cmd->add_option("--out", args->out, "The recording (MCAP)")->required();
  cmd->add_option("--topic", args->topics, "A DDS topic of the mesh to record (repeatable; default: every topic)");
  cmd->add_option("--vehicle", args->vehicles,
                  "Record the per-vehicle topics of this vehicle only (repeatable; default: every vehicle)");
  cmd->add_option("--duration", args->duration_s, "Stop after this many seconds (0: at SIGINT or SIGTERM)")
      ->capture_default_str();
  cmd->add_option("--compression", args->compression, "Chunk compression: zstd, lz4 or none")->capture_default_str();
  cmd->add_flag("--quiet", args->quiet, "No progress on stderr");
  AddMeshOptions(cmd, &args->mesh);
  cmd->callback([args] { Run(*args); });
}

}  // namespace perennial::cli
