// bench_malformed: a recording of malformed samples for every topic of a recorded mesh run, at
// the run's own rate, for bench/malformed/run.sh (issue 12: every service survives a stream of
// malformed samples on its topics, published at its full rate, without a crash, a leak or a
// missed valid sample).
//
// Reads a recording of `perennial record` and writes one with the same channels (topic, schema,
// DDS metadata), where every message is replaced by a mutant of itself at the same log and
// publish time, pass after pass until --minutes of the recording's clock are filled (each pass
// draws new mutants), so `perennial replay --topic ...` publishes them on each topic at the rate
// the real run published it. A mutant is a truncation, bit flips, a 4-byte window set to 0xff (a
// length or count that the bytes cannot hold), a double set to NaN or infinity, or random bytes
// behind a valid encapsulation header; it is kept only when msg::DecodeAs refuses it (a mutant
// that still decodes and validates is a well-formed sample, not a malformed one), so every
// sample of the output must be refused by the services, and only when Cyclone DDS takes it:
// Cyclone checks the CDR against the IDL type when a sample is written and when it is received,
// so bytes it refuses never reach a service (a peer that sends them is stopped by the receiving
// Cyclone); what reaches the services is CDR of the right shape that our decoders must refuse
// (non-finite numbers, counts that disagree, ids and enums out of range, blobs that do not parse). Files of --corpus (fuzz_cdr's corpus:
// a first byte selecting the type in the order of msg::AllMessageTypes, then the bytes) that
// decode to no valid sample are interleaved on their types' channels. Prints what it wrote as
// JSON.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/dds/domain.h"
#include "perennial/dds/serialized.h"
#include "perennial/dds/topic.h"
#include "perennial/dds/topics.h"
#include "perennial/io/mcap_reader.h"
#include "perennial/io/mcap_writer.h"
#include "perennial/msg/any_message.h"

namespace perennial {
namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<uint8_t>;

// The channel metadata `perennial record` writes (services/perennial/mesh_recording.h).
constexpr const char* kDdsType = "dds.type";
constexpr const char* kDdsTopic = "dds.topic";

// Whether the services must refuse `bytes` as a `type`.
bool Refused(const std::string& type, const Bytes& bytes) {
  try {
    msg::DecodeAs(type, bytes);
    return false;
  } catch (const InputError&) {
    return true;
  }
}

// What a service would make of a sample's bytes, found the way a service reads them: written on
// a private domain (its own discovery tag, so no other process sees it) through the writer replay
// uses, and taken back by a typed reader of the topic (Cyclone's check of the CDR, then the
// conversion and validation of dds::Reader<T>). Cyclone refuses bytes that do not fit the IDL
// type when they are written (and a receiving Cyclone when they arrive), so those never reach a
// service; the reader accepts some bytes that msg::Decode refuses (it ignores bytes past the
// sample's last member, which a mutated sequence count leaves), and those are a well-formed,
// different sample, not a malformed one.
enum class Verdict { kNotCdr, kAccepted, kRefused };

class ServicePath {
 public:
  ServicePath() : domain_(Options()), participant_(domain_) {}

  Verdict Check(const std::string& dds_topic, const Bytes& bytes) {
    std::optional<Verdict> verdict;
    std::apply([&](const auto&... spec) { (TryTopic(spec, dds_topic, bytes, &verdict), ...); },
               dds::topics::kAllTopicSpecs);
    if (!verdict) throw InputError("'" + dds_topic + "' is not a topic of the mesh");
    return *verdict;
  }

 private:
  struct Endpoints {
    std::unique_ptr<dds::AnyTopic> any;
    std::unique_ptr<dds::SerializedWriter> writer;
    std::shared_ptr<void> topic;   // dds::Topic<T>
    std::shared_ptr<void> reader;  // dds::Reader<T>
  };

  template <typename T>
  void TryTopic(const dds::TopicSpec<T>& spec, const std::string& name, const Bytes& bytes,
                std::optional<Verdict>* verdict) {
    if (verdict->has_value() || spec.name != name) return;
    const dds::Partitions partitions = spec.per_vehicle ? dds::VehiclePartition("check") : dds::Partitions{};
    auto it = endpoints_.find(name);
    if (it == endpoints_.end()) {
      Endpoints e;
      auto topic = std::make_shared<dds::Topic<T>>(participant_, spec);
      e.reader = std::make_shared<dds::Reader<T>>(participant_, *topic, partitions);
      e.topic = topic;
      e.any = std::make_unique<dds::AnyTopic>(participant_, *dds::FindTopic(name));
      e.writer = std::make_unique<dds::SerializedWriter>(participant_, *e.any, partitions);
      it = endpoints_.emplace(name, std::move(e)).first;
    }
    auto& reader = *static_cast<dds::Reader<T>*>(it->second.reader.get());
    try {
      it->second.writer->Write(bytes);
    } catch (const InputError&) {
      *verdict = Verdict::kNotCdr;
      return;
    }
    // A local reader gets the sample at once; wait a little in case delivery is not immediate.
    dds::TakeStats stats;
    std::vector<T> taken = reader.Take(64, &stats);
    for (int i = 0; i < 50 && taken.empty() && stats.rejected == 0; ++i) {
      reader.WaitForData(std::chrono::milliseconds(2));
      taken = reader.Take(64, &stats);
    }
    *verdict = !taken.empty() ? Verdict::kAccepted : Verdict::kRefused;
  }

  static dds::DomainOptions Options() {
    dds::DomainOptions o;
    o.tag = "malformed-check-" + std::to_string(::getpid());
    return o;
  }

  dds::Domain domain_;
  dds::Participant participant_;
  std::map<std::string, Endpoints> endpoints_;
};

// One mutant of `original` (kind chosen by the generator).
Bytes Mutate(const Bytes& original, std::mt19937_64& rng) {
  std::uniform_int_distribution<int> kind(0, 4);
  Bytes m = original;
  const auto at = [&rng](size_t n) { return std::uniform_int_distribution<size_t>(0, n - 1)(rng); };
  switch (kind(rng)) {
    case 0:  // cut short: the header alone at least
      m.resize(m.size() <= 4 ? 0 : 4 + at(m.size() - 4));
      break;
    case 1:  // bit flips past the encapsulation header
      if (m.size() > 4) {
        const int flips = std::uniform_int_distribution<int>(1, 16)(rng);
        for (int i = 0; i < flips; ++i) m[4 + at(m.size() - 4)] ^= static_cast<uint8_t>(1u << at(8));
      }
      break;
    case 2:  // a length or count the bytes cannot hold
      if (m.size() >= 8) {
        const size_t p = 4 + 4 * at((m.size() - 4) / 4);
        for (size_t i = p; i < std::min(p + 4, m.size()); ++i) m[i] = 0xff;
      }
      break;
    case 3: {  // a double that is not finite
      if (m.size() >= 12) {
        const double bad = at(2) == 0 ? std::numeric_limits<double>::quiet_NaN() : std::numeric_limits<double>::infinity();
        const size_t p = 4 + 8 * at((m.size() - 4) / 8);
        if (p + 8 <= m.size()) std::memcpy(m.data() + p, &bad, 8);
      }
      break;
    }
    default: {  // random bytes behind a valid header
      std::uniform_int_distribution<int> byte(0, 255);
      m.assign({0x00, 0x01, 0x00, 0x00});
      const size_t n = at(std::max<size_t>(original.size(), 64));
      for (size_t i = 0; i < n; ++i) m.push_back(static_cast<uint8_t>(byte(rng)));
      break;
    }
  }
  return m;
}

struct Args {
  fs::path recording;
  fs::path out;
  fs::path corpus;
  double minutes = 10.0;
  uint64_t seed = 1;
  int tries = 32;
};

int Main(const Args& a) {
  io::McapReader reader = io::McapReader::Open(a.recording);
  io::McapWriterOptions options;
  options.sync_on_close = false;
  io::McapWriter writer = io::McapWriter::Open(a.out, options);
  std::map<uint16_t, uint16_t> schema_ids;
  for (const auto& [id, s] : reader.schemas()) schema_ids[id] = writer.AddSchema(s.name, s.encoding, s.data);
  struct Channel {
    uint16_t out_id = 0;
    std::string type;
    std::string topic;  // the DDS topic
  };
  std::map<uint16_t, Channel> channels;
  for (const auto& [id, c] : reader.channels()) {
    const auto type = c.metadata.find(kDdsType);
    const auto topic = c.metadata.find(kDdsTopic);
    if (type == c.metadata.end() || topic == c.metadata.end() || !msg::IsMessageType(type->second)) continue;
    channels[id] = {writer.AddChannel(c.topic, c.schema_id == 0 ? 0 : schema_ids.at(c.schema_id), c.message_encoding,
                                      c.metadata),
                    type->second, topic->second};
  }
  if (channels.empty()) throw InputError(a.recording.string() + " holds no channel of perennial record");

  struct Message {
    uint16_t channel;
    int64_t log_ns;
    int64_t publish_ns;
    Bytes data;
  };
  std::vector<Message> messages;
  io::McapReadOptions read;
  reader.ReadMessages(read, [&](const io::McapMessageView& v) {
    if (channels.contains(v.channel->id)) {
      messages.push_back({v.channel->id, v.log_time_ns, v.publish_time_ns, Bytes(v.data.begin(), v.data.end())});
    }
    return true;
  });
  if (messages.empty()) throw InputError(a.recording.string() + " holds no message on its mesh channels");
  std::sort(messages.begin(), messages.end(), [](const Message& x, const Message& y) { return x.log_ns < y.log_ns; });
  const int64_t first = messages.front().log_ns;
  const int64_t span = std::max<int64_t>(messages.back().log_ns - first, 1) + 100'000'000;  // a pause between passes

  // fuzz_cdr's corpus: files whose first byte selects the type, modulo the types and one more
  // selector for packed id lists (tests/fuzz/fuzz_cdr.cc), which carry no topic's sample.
  constexpr size_t kTypes = msg::kAllMessageTypeNames.size();
  std::map<std::string, std::vector<Bytes>> corpus;  // by type, refused ones only
  size_t corpus_files = 0;
  if (!a.corpus.empty()) {
    for (const auto& e : fs::recursive_directory_iterator(a.corpus)) {
      if (!e.is_regular_file()) continue;
      std::ifstream in(e.path(), std::ios::binary);
      const Bytes file((std::istreambuf_iterator<char>(in)), {});
      if (file.empty()) continue;
      ++corpus_files;
      const size_t selector = file[0] % (kTypes + 1);
      if (selector == kTypes) continue;
      const std::string type(msg::kAllMessageTypeNames[selector]);
      const Bytes bytes(file.begin() + 1, file.end());
      if (Refused(type, bytes)) corpus[type].push_back(bytes);
    }
  }

  std::mt19937_64 rng(a.seed);
  struct Count {
    uint64_t samples = 0;
    uint64_t bytes = 0;
  };
  std::map<std::string, Count> by_topic;  // by DDS topic
  std::map<std::string, size_t> corpus_next;
  uint64_t written = 0;
  uint64_t well_formed = 0;  // mutants that still decoded: not written
  uint64_t unmutated = 0;    // messages for which no try gave a refused mutant
  uint64_t not_cdr = 0;         // mutants Cyclone refuses to write: they would reach no service
  uint64_t reader_accepts = 0;  // mutants msg::Decode refuses and a service's reader takes
  ServicePath service_path;
  uint32_t sequence = 0;
  const int64_t total_ns = static_cast<int64_t>(a.minutes * 60e9);
  int passes = 0;
  for (int64_t offset = 0; offset < total_ns; offset += span, ++passes) {
    for (const Message& m : messages) {
      const int64_t t = m.log_ns - first + offset;
      if (t >= total_ns) break;
      const Channel& c = channels.at(m.channel);
      Bytes mutant;
      bool found = false;
      std::vector<Bytes>& from_corpus = corpus[c.type];
      // Kept: bytes that reach a service and that both decoders refuse.
      const auto keep = [&](const Bytes& bytes) {
        if (!Refused(c.type, bytes)) {
          ++well_formed;
          return false;
        }
        switch (service_path.Check(c.topic, bytes)) {
          case Verdict::kNotCdr:
            ++not_cdr;
            return false;
          case Verdict::kAccepted:
            ++reader_accepts;
            return false;
          case Verdict::kRefused:
            return true;
        }
        return false;
      };
      if (!from_corpus.empty() && std::uniform_int_distribution<int>(0, 3)(rng) == 0) {
        mutant = from_corpus[corpus_next[c.type]++ % from_corpus.size()];
        found = keep(mutant);
      }
      for (int i = 0; !found && i < a.tries; ++i) {
        mutant = Mutate(m.data, rng);
        found = keep(mutant);
      }
      if (!found) {
        ++unmutated;
        continue;
      }
      writer.Write(c.out_id, ++sequence, first + t, m.publish_ns - m.log_ns + first + t, mutant);
      Count& count = by_topic[c.topic];
      ++count.samples;
      count.bytes += mutant.size();
      ++written;
    }
    std::fprintf(stderr, "pass %d: %llu malformed samples\n", passes + 1, static_cast<unsigned long long>(written));
  }
  writer.Close();
  nlohmann::json topics = nlohmann::json::object();
  for (const auto& [topic, count] : by_topic) topics[topic] = {{"samples", count.samples}, {"bytes", count.bytes}};
  nlohmann::json out = {{"recording", a.recording.string()},
                        {"out", a.out.string()},
                        {"minutes", a.minutes},
                        {"passes", passes},
                        {"recording_messages", messages.size()},
                        {"written", written},
                        {"well_formed_mutants_dropped", well_formed},
                        {"messages_without_a_malformed_mutant", unmutated},
                        {"mutants_cyclone_refuses", not_cdr},
                        {"mutants_only_msg_decode_refuses", reader_accepts},
                        {"corpus_files", corpus_files},
                        {"by_topic", topics}};
  std::cout << out.dump(2) << "\n";
  return 0;
}

}  // namespace
}  // namespace perennial

int main(int argc, char** argv) {
  CLI::App app{"A recording of malformed samples (refused by the message decoders) on every channel of a recorded mesh "
               "run, at the run's rate, for --minutes; replay it with perennial replay --topic ..."};
  perennial::Args a;
  app.add_option("--recording", a.recording, "recording of perennial record (the valid run)")->required();
  app.add_option("--out", a.out, "the malformed recording (MCAP)")->required();
  app.add_option("--minutes", a.minutes, "length of the output on the recording's clock")->capture_default_str();
  app.add_option("--corpus", a.corpus, "fuzz_cdr's corpus folder (optional)");
  app.add_option("--seed", a.seed, "seed of the mutations")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    if (!(a.minutes > 0.0)) throw perennial::InputError("--minutes must be > 0");
    return perennial::Main(a);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_malformed: error: %s\n", e.what());
    return 2;
  }
}
