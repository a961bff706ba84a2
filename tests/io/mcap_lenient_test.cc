// Files whose summary lacks the Schema or Channel records of the data section. The spec forbids
// them (the summary must repeat every schema and channel) but writers in the wild produce them,
// with the definitions inside the chunks: McapReader::Open must still give every channel with its
// schema, say what it worked around (status().warnings), and `perennial mcap info` must report
// the right channels, schemas and counts, as `perennial mcap cat` reads them.
//
// The files are assembled here record by record (https://mcap.dev/spec), since McapWriter always
// writes a complete summary and puts definitions outside chunks.
#include <gtest/gtest.h>

#include <array>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "perennial/io/mcap_reader.h"
#include "perennial/testing/command.h"
#include "perennial/testing/data.h"

namespace perennial::io {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

uint32_t Crc32(std::string_view bytes) {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  uint32_t crc = 0xFFFFFFFFu;
  for (const char ch : bytes) crc = table[(crc ^ static_cast<uint8_t>(ch)) & 0xFF] ^ (crc >> 8);
  return crc ^ 0xFFFFFFFFu;
}

// Little-endian MCAP fields.
struct Out {
  std::string b;
  void Raw(const void* p, size_t n) { b.append(static_cast<const char*>(p), n); }
  void U8(uint8_t v) { Raw(&v, 1); }
  void U16(uint16_t v) { Raw(&v, 2); }
  void U32(uint32_t v) { Raw(&v, 4); }
  void U64(uint64_t v) { Raw(&v, 8); }
  void Str(std::string_view s) {
    U32(static_cast<uint32_t>(s.size()));
    b.append(s);
  }
  void Bytes32(std::string_view s) { Str(s); }  // u32 length + bytes, as a string
  void Record(uint8_t opcode, const Out& body) {
    U8(opcode);
    U64(body.b.size());
    b += body.b;
  }
};

constexpr char kMagic[] = "\x89MCAP0\r\n";

void PutSchema(Out& out, const McapSchema& s) {
  Out body;
  body.U16(s.id);
  body.Str(s.name);
  body.Str(s.encoding);
  body.Bytes32(s.data);
  out.Record(0x03, body);
}

void PutChannel(Out& out, const McapChannel& c) {
  Out body;
  body.U16(c.id);
  body.U16(c.schema_id);
  body.Str(c.topic);
  body.Str(c.message_encoding);
  Out map;
  for (const auto& [k, v] : c.metadata) {
    map.Str(k);
    map.Str(v);
  }
  body.Str(map.b);
  out.Record(0x04, body);
}

struct Message {
  uint16_t channel;
  uint32_t sequence;
  int64_t log_ns;
  std::string data;
};

// A chunk and the definitions that come with it.
struct Chunk {
  std::vector<McapSchema> schemas;
  std::vector<McapChannel> channels;
  std::vector<Message> messages;
};

struct Layout {
  bool summary_schemas = true;          // the summary repeats every schema
  std::set<uint16_t> summary_channels;  // the channels the summary repeats
  bool definitions_in_chunks = true;    // else each in the data section, ahead of its chunk
  std::map<uint16_t, uint64_t> extra_counts;  // added to the statistics' channel_message_counts
};

// Magic, Header, per chunk its (uncompressed, CRC'd) Chunk record and Message Index records,
// DataEnd, a summary (schemas and channels as `layout` says, Statistics, Chunk Indexes), the
// Summary Offset section, the Footer (with the summary CRC) and the magic.
std::string Assemble(const std::vector<Chunk>& chunks, const Layout& layout) {
  Out out;
  out.Raw(kMagic, 8);
  Out header;
  header.Str("");
  header.Str("handmade writer");
  out.Record(0x01, header);

  std::map<uint16_t, McapSchema> schemas;
  std::map<uint16_t, McapChannel> channels;
  std::map<uint16_t, uint64_t> counts;
  uint64_t message_count = 0;
  int64_t start_ns = 0;
  int64_t end_ns = 0;
  std::vector<std::string> chunk_indexes;
  for (const Chunk& chunk : chunks) {
    Out records;
    Out& defs = layout.definitions_in_chunks ? records : out;
    for (const McapSchema& s : chunk.schemas) PutSchema(defs, s), schemas.try_emplace(s.id, s);
    for (const McapChannel& c : chunk.channels) PutChannel(defs, c), channels.try_emplace(c.id, c);
    std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> index;  // time, offset
    int64_t lo = chunk.messages.front().log_ns;
    int64_t hi = lo;
    for (const Message& m : chunk.messages) {
      index[m.channel].emplace_back(m.log_ns, records.b.size());
      Out body;
      body.U16(m.channel);
      body.U32(m.sequence);
      body.U64(m.log_ns);
      body.U64(m.log_ns);
      body.b += m.data;
      records.Record(0x05, body);
      lo = std::min(lo, m.log_ns);
      hi = std::max(hi, m.log_ns);
      start_ns = message_count == 0 ? m.log_ns : std::min(start_ns, m.log_ns);
      end_ns = message_count == 0 ? m.log_ns : std::max(end_ns, m.log_ns);
      ++message_count;
      ++counts[m.channel];
    }
    Out body;
    body.U64(lo);
    body.U64(hi);
    body.U64(records.b.size());
    body.U32(Crc32(records.b));
    body.Str("");
    body.U64(records.b.size());
    body.b += records.b;
    const uint64_t chunk_start = out.b.size();
    out.Record(0x06, body);
    const uint64_t chunk_length = out.b.size() - chunk_start;
    const uint64_t indexes_start = out.b.size();
    Out offsets;
    for (const auto& [channel, entries] : index) {
      offsets.U16(channel);
      offsets.U64(out.b.size());
      Out mi;
      mi.U16(channel);
      Out list;
      for (const auto& [t, o] : entries) list.U64(t), list.U64(o);
      mi.Str(list.b);
      out.Record(0x07, mi);
    }
    Out ci;
    ci.U64(lo);
    ci.U64(hi);
    ci.U64(chunk_start);
    ci.U64(chunk_length);
    ci.Str(offsets.b);
    ci.U64(out.b.size() - indexes_start);
    ci.Str("");
    ci.U64(records.b.size());
    ci.U64(records.b.size());
    chunk_indexes.push_back(ci.b);
  }
  Out data_end;
  data_end.U32(0);  // no data section CRC
  out.Record(0x0F, data_end);

  const uint64_t summary_start = out.b.size();
  std::vector<std::array<uint64_t, 3>> groups;  // opcode, start, length
  auto group = [&](uint8_t opcode, uint64_t begin) {
    if (out.b.size() > begin) groups.push_back({opcode, begin, out.b.size() - begin});
  };
  uint64_t begin = out.b.size();
  if (layout.summary_schemas) {
    for (const auto& [id, s] : schemas) PutSchema(out, s);
  }
  group(0x03, begin);
  begin = out.b.size();
  for (const auto& [id, c] : channels) {
    if (layout.summary_channels.contains(id)) PutChannel(out, c);
  }
  group(0x04, begin);
  begin = out.b.size();
  Out stats;
  stats.U64(message_count);
  stats.U16(static_cast<uint16_t>(schemas.size()));
  stats.U32(static_cast<uint32_t>(channels.size()));
  stats.U32(0);  // attachments
  stats.U32(0);  // metadata
  stats.U32(static_cast<uint32_t>(chunks.size()));
  stats.U64(start_ns);
  stats.U64(end_ns);
  Out count_map;
  std::map<uint16_t, uint64_t> all_counts = counts;
  for (const auto& [id, n] : layout.extra_counts) all_counts[id] += n;
  for (const auto& [id, n] : all_counts) count_map.U16(id), count_map.U64(n);
  stats.Str(count_map.b);
  out.Record(0x0B, stats);
  group(0x0B, begin);
  begin = out.b.size();
  for (const std::string& ci : chunk_indexes) {
    Out body;
    body.b = ci;
    out.Record(0x08, body);
  }
  group(0x08, begin);
  const uint64_t summary_offset_start = out.b.size();
  for (const auto& [opcode, start, length] : groups) {
    Out so;
    so.U8(static_cast<uint8_t>(opcode));
    so.U64(start);
    so.U64(length);
    out.Record(0x0E, so);
  }
  out.U8(0x02);
  out.U64(8 + 8 + 4);
  out.U64(summary_start);
  out.U64(summary_offset_start);
  out.U32(Crc32(std::string_view(out.b).substr(summary_start)));
  out.Raw(kMagic, 8);
  return out.b;
}

// Two schemas, four channels (one without a schema, one first defined in the second chunk); each
// chunk repeats the definitions it uses, as the mcap library's writers do.
const McapSchema kPose{1, "geometry_msgs/msg/Pose", "ros2msg", "float64 x\nfloat64 y\n"};
const McapSchema kImu{2, "sensor_msgs/msg/Imu", "ros2msg", "float64[3] accel\nfloat64[3] gyro\n"};
const McapChannel kPoseChannel{1, 1, "/pose", "cdr", {{"offered_qos_profiles", "reliable"}}};
const McapChannel kImuChannel{2, 2, "/imu", "cdr", {}};
const McapChannel kLogChannel{3, 0, "/log", "json", {}};
const McapChannel kLateChannel{4, 2, "/late", "cdr", {}};

std::vector<Chunk> Recording() {
  Chunk a{{kPose, kImu}, {kPoseChannel, kImuChannel, kLogChannel}, {}};
  for (uint32_t i = 0; i < 10; ++i) {
    a.messages.push_back({static_cast<uint16_t>(1 + i % 3), i, 100 + int64_t{i} * 10, std::string(5 + i, 'a')});
  }
  Chunk b{{kPose, kImu}, {kPoseChannel, kLateChannel}, {}};
  for (uint32_t i = 0; i < 6; ++i) {
    b.messages.push_back({static_cast<uint16_t>(i % 2 ? 4 : 1), 10 + i, 200 + int64_t{i} * 10, std::string(20 + i, 'b')});
  }
  return {a, b};
}

// Per topic: 7 /pose (4 + 3), 3 /imu, 3 /log, 3 /late.
const std::map<std::string, uint64_t> kCounts = {{"/pose", 7}, {"/imu", 3}, {"/log", 3}, {"/late", 3}};

fs::path Write(const fs::path& dir, const std::string& name, const Layout& layout) {
  const fs::path file = dir / name;
  std::ofstream(file, std::ios::binary) << Assemble(Recording(), layout);
  return file;
}

void ExpectCompleteDefinitions(const McapReader& reader) {
  EXPECT_TRUE(reader.status().indexed) << reader.status().message;
  EXPECT_FALSE(reader.status().damaged) << reader.status().message;
  const std::map<uint16_t, McapChannel> want_channels = {
      {1, kPoseChannel}, {2, kImuChannel}, {3, kLogChannel}, {4, kLateChannel}};
  ASSERT_EQ(reader.channels().size(), want_channels.size());
  for (const auto& [id, want] : want_channels) {
    ASSERT_TRUE(reader.channels().contains(id)) << "channel " << id;
    const McapChannel& got = reader.channels().at(id);
    EXPECT_EQ(got.topic, want.topic);
    EXPECT_EQ(got.schema_id, want.schema_id) << want.topic;
    EXPECT_EQ(got.message_encoding, want.message_encoding) << want.topic;
    EXPECT_EQ(got.metadata, want.metadata) << want.topic;
  }
  ASSERT_EQ(reader.schemas().size(), 2u);
  for (const McapSchema& want : {kPose, kImu}) {
    ASSERT_TRUE(reader.schemas().contains(want.id)) << want.name;
    const McapSchema& got = reader.schemas().at(want.id);
    EXPECT_EQ(got.name, want.name);
    EXPECT_EQ(got.encoding, want.encoding);
    EXPECT_EQ(got.data, want.data) << want.name;
  }
}

// `perennial mcap info` must report every channel with its schema and count, and the warnings.
void ExpectInfo(const fs::path& file, const std::vector<std::string>& warnings) {
  const fs::path bin = testing::PerennialBin();
  if (!fs::exists(bin)) GTEST_SKIP() << bin << " is not built (cmake --build ... --target perennial)";
  const testing::CommandResult c =
      testing::RunCommand(testing::ShellQuote(bin.string()) + " mcap info " + testing::ShellQuote(file.string()));
  ASSERT_EQ(c.exit_code, 0) << c.err;
  const json doc = json::parse(c.out);
  EXPECT_EQ(doc["indexed"], true);
  EXPECT_FALSE(doc.contains("damage")) << doc.dump(2);
  EXPECT_EQ(doc["messages"], 16);
  EXPECT_EQ(doc["start_ns"], 100);
  EXPECT_EQ(doc["end_ns"], 250);
  EXPECT_EQ(doc["chunks"], 2);
  ASSERT_EQ(doc["channels"].size(), 4u) << doc.dump(2);
  const std::vector<std::array<std::string, 4>> want = {
      {"/pose", "geometry_msgs/msg/Pose", "ros2msg", "cdr"},
      {"/imu", "sensor_msgs/msg/Imu", "ros2msg", "cdr"},
      {"/log", "", "", "json"},
      {"/late", "sensor_msgs/msg/Imu", "ros2msg", "cdr"}};
  for (size_t i = 0; i < want.size(); ++i) {
    const json& ch = doc["channels"][i];
    EXPECT_EQ(ch["id"], i + 1);
    EXPECT_EQ(ch["topic"], want[i][0]);
    EXPECT_EQ(ch["schema"], want[i][1]) << want[i][0];
    EXPECT_EQ(ch["schema_encoding"], want[i][2]) << want[i][0];
    EXPECT_EQ(ch["message_encoding"], want[i][3]) << want[i][0];
    EXPECT_EQ(ch["count"], kCounts.at(want[i][0])) << want[i][0];
  }
  if (warnings.empty()) {
    EXPECT_FALSE(doc.contains("warnings")) << doc.dump(2);
    EXPECT_EQ(c.err, "");
  } else {
    EXPECT_EQ(doc["warnings"], json(warnings));
    for (const std::string& w : warnings) {
      const std::string line = "perennial: warning: " + file.string() + ": " + w + "\n";
      EXPECT_NE(c.err.find(line), std::string::npos) << c.err;
    }
  }
}

// `perennial mcap cat` must deliver every message, in log-time order, with the counts of info.
void ExpectCat(const fs::path& file) {
  const fs::path bin = testing::PerennialBin();
  if (!fs::exists(bin)) GTEST_SKIP() << bin << " is not built (cmake --build ... --target perennial)";
  std::vector<json> want;
  for (const Chunk& chunk : Recording()) {
    for (const Message& m : chunk.messages) {
      const char* topics[] = {"", "/pose", "/imu", "/log", "/late"};
      want.push_back({{"topic", topics[m.channel]},
                      {"sequence", m.sequence},
                      {"log_time_ns", m.log_ns},
                      {"publish_time_ns", m.log_ns},
                      {"size", m.data.size()}});
    }
  }
  auto run = [&](const std::string& args) {
    const testing::CommandResult c = testing::RunCommand(testing::ShellQuote(bin.string()) + " mcap cat " +
                                                         testing::ShellQuote(file.string()) + args);
    EXPECT_EQ(c.exit_code, 0) << c.err;
    std::vector<json> got;
    std::istringstream lines(c.out);
    std::string line;
    while (std::getline(lines, line)) got.push_back(json::parse(line));
    return got;
  };
  EXPECT_EQ(run(""), want);
  std::vector<json> late;
  for (const json& m : want) {
    if (m["topic"] == "/late") late.push_back(m);
  }
  EXPECT_EQ(run(" --topic /late"), late);
}

// The reader, `mcap info` and `mcap cat` all give the whole file, and say `warning` about it;
// `more` checks the opened reader further.
void ExpectReadDespiteTheSummary(const fs::path& file, const std::string& warning,
                                 const std::function<void(McapReader&)>& more = {}) {
  {
    McapReader reader = McapReader::Open(file);
    ExpectCompleteDefinitions(reader);
    EXPECT_EQ(reader.status().warnings, std::vector<std::string>{warning});
    if (more) more(reader);
  }
  ExpectInfo(file, {warning});
  ExpectCat(file);
}

TEST(McapLenient, SummaryWithoutChannelRecords) {
  const fs::path dir = testing::TempDir("mcap_lenient");
  Layout layout;  // schemas in the summary, no channel
  const fs::path file = Write(dir, "no_channels.mcap", layout);
  const std::string warning =
      "the summary lacks the Channel records of channels 1 (/pose), 2 (/imu), 3 (/log), 4 (/late); "
      "read them from the chunks";
  ExpectReadDespiteTheSummary(file, warning, [](McapReader& reader) { EXPECT_EQ(reader.ReadAll().size(), 16u); });
  if (!HasFailure()) fs::remove_all(dir);
}

TEST(McapLenient, SummaryWithoutSchemaRecords) {
  const fs::path dir = testing::TempDir("mcap_lenient");
  Layout layout;
  layout.summary_schemas = false;
  layout.summary_channels = {1, 2, 3, 4};
  const fs::path file = Write(dir, "no_schemas.mcap", layout);
  const std::string warning =
      "the summary lacks the Schema records of schemas 1 (geometry_msgs/msg/Pose), 2 "
      "(sensor_msgs/msg/Imu); read them from the chunks";
  ExpectReadDespiteTheSummary(file, warning, [](McapReader& reader) {
    // Messages come with their schema.
    std::map<std::string, std::string> schema_of;
    reader.ReadMessages({}, [&](const McapMessageView& m) {
      schema_of[m.channel->topic] = m.schema ? m.schema->name : "(none)";
      return true;
    });
    EXPECT_EQ(schema_of, (std::map<std::string, std::string>{{"/pose", "geometry_msgs/msg/Pose"},
                                                             {"/imu", "sensor_msgs/msg/Imu"},
                                                             {"/log", "(none)"},
                                                             {"/late", "sensor_msgs/msg/Imu"}}));
  });
  if (!HasFailure()) fs::remove_all(dir);
}

TEST(McapLenient, SummaryWithSomeChannelRecords) {
  const fs::path dir = testing::TempDir("mcap_lenient");
  Layout layout;
  layout.summary_channels = {1, 2};  // /log and /late (first defined in the second chunk) missing
  const fs::path file = Write(dir, "some_channels.mcap", layout);
  const std::string warning =
      "the summary lacks the Channel records of channels 3 (/log), 4 (/late); read them from the chunks";
  ExpectReadDespiteTheSummary(file, warning);
  if (!HasFailure()) fs::remove_all(dir);
}

TEST(McapLenient, SummaryWithoutDefinitionsKeptOutsideChunks) {
  const fs::path dir = testing::TempDir("mcap_lenient");
  Layout layout;
  layout.summary_schemas = false;
  layout.definitions_in_chunks = false;  // as McapWriter places them
  const fs::path file = Write(dir, "outside.mcap", layout);
  const std::string warning =
      "the summary lacks the Channel records of channels 1 (/pose), 2 (/imu), 3 (/log), 4 (/late) "
      "and the Schema records of schemas 1 (geometry_msgs/msg/Pose), 2 (sensor_msgs/msg/Imu); read "
      "them from the data section";
  ExpectReadDespiteTheSummary(file, warning);
  if (!HasFailure()) fs::remove_all(dir);
}

TEST(McapLenient, ChannelDefinedNowhereIsNamed) {
  const fs::path dir = testing::TempDir("mcap_lenient");
  Layout layout;
  layout.summary_channels = {1, 2, 3, 4};
  layout.extra_counts = {{9, 5}};  // the statistics count messages of a channel nothing defines
  const fs::path file = Write(dir, "ghost.mcap", layout);
  McapReader reader = McapReader::Open(file);
  ExpectCompleteDefinitions(reader);
  EXPECT_EQ(reader.status().warnings,
            std::vector<std::string>{"the summary counts messages of channel 9 but no Channel record "
                                     "in the file defines it; they cannot be read"});
  EXPECT_EQ(reader.ReadAll().size(), 16u);
  if (!HasFailure()) fs::remove_all(dir);
}

TEST(McapLenient, CompleteSummaryHasNoWarnings) {
  const fs::path dir = testing::TempDir("mcap_lenient");
  Layout layout;
  layout.summary_channels = {1, 2, 3, 4};
  const fs::path file = Write(dir, "complete.mcap", layout);
  {
    McapReader reader = McapReader::Open(file);
    ExpectCompleteDefinitions(reader);
    EXPECT_TRUE(reader.status().warnings.empty());
  }
  ExpectInfo(file, {});
  ExpectCat(file);
  if (!HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace perennial::io
