// perennial mcap info|cat: what a recording holds, and its messages.
#include <algorithm>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "commands.h"
#include "perennial/common/error.h"
#include "perennial/io/mcap_reader.h"

namespace perennial::cli {
namespace {

// Opens `file`; a damaged file is an error unless `recover`, then a warning on stderr. What the
// reader worked around (status().warnings) is a warning on stderr too.
io::McapReader OpenRecording(const std::string& file, bool recover) {
  io::McapReader reader = io::McapReader::Open(file);
  const io::McapReadStatus& status = reader.status();
  if (status.damaged) {
    if (!recover) {
      throw InputError(file + ": damaged at offset " + std::to_string(status.damage_offset) + ": " +
                       status.message + " (use --recover to read what precedes the damage)");
    }
    std::cerr << "perennial: warning: " << file << ": " << status.message << "\n";
  }
  for (const std::string& warning : status.warnings) {
    std::cerr << "perennial: warning: " << file << ": " << warning << "\n";
  }
  return reader;
}

nlohmann::json Info(io::McapReader& reader) {
  std::map<uint16_t, uint64_t> counts;
  uint64_t messages = 0;
  int64_t start_ns = 0;
  int64_t end_ns = 0;
  const auto& stats = reader.statistics();
  if (stats && (stats->message_count == 0 || !stats->channel_message_counts.empty())) {
    counts = stats->channel_message_counts;
    messages = stats->message_count;
    start_ns = stats->message_start_ns;
    end_ns = stats->message_end_ns;
  } else {
    // No usable statistics: count by reading (another writer's file).
    io::McapReadOptions all;
    all.skip_damaged_chunks = reader.status().damaged;
    reader.ReadMessages(all, [&](const io::McapMessageView& m) {
      start_ns = messages == 0 ? m.log_time_ns : std::min(start_ns, m.log_time_ns);
      end_ns = messages == 0 ? m.log_time_ns : std::max(end_ns, m.log_time_ns);
      ++messages;
      ++counts[m.channel->id];
      return true;
    });
  }
  nlohmann::json channels = nlohmann::json::array();
  for (const auto& [id, channel] : reader.channels()) {
    const auto schema = reader.schemas().find(channel.schema_id);
    const bool has_schema = schema != reader.schemas().end();
    const auto count = counts.find(id);
    channels.push_back({{"id", id},
                        {"topic", channel.topic},
                        {"schema", has_schema ? schema->second.name : ""},
                        {"schema_encoding", has_schema ? schema->second.encoding : ""},
                        {"message_encoding", channel.message_encoding},
                        {"count", count == counts.end() ? 0 : count->second}});
  }
  std::set<std::string> compressions;
  for (const auto& chunk : reader.chunks()) compressions.insert(chunk.compression.empty() ? "none" : chunk.compression);
  nlohmann::json doc = {{"file", reader.path().string()},
                        {"profile", reader.profile()},
                        {"library", reader.library()},
                        {"indexed", reader.status().indexed},
                        {"messages", messages},
                        {"start_ns", start_ns},
                        {"end_ns", end_ns},
                        {"chunks", reader.chunks().size()},
                        {"compressions", compressions},
                        {"channels", channels}};
  if (!reader.status().warnings.empty()) doc["warnings"] = reader.status().warnings;
  if (reader.status().damaged) {
    doc["damage"] = {{"offset", reader.status().damage_offset}, {"what", reader.status().message}};
  }
  return doc;
}

}  // namespace

void RegisterMcapCommands(CLI::App& app) {
  CLI::App* mcap = app.add_subcommand("mcap", "Inspect MCAP recordings");
  mcap->require_subcommand(1);

  struct InfoArgs {
    std::string file;
    bool recover = false;
  };
  auto info_args = std::make_shared<InfoArgs>();
  CLI::App* info = mcap->add_subcommand("info", "Print what a recording holds, as JSON");
  info->add_option("file", info_args->file, "MCAP file")->required();
  info->add_flag("--recover", info_args->recover,
                 "Report what is readable from a damaged file instead of failing");
  info->callback([info_args] {
    io::McapReader reader = OpenRecording(info_args->file, info_args->recover);
    PrintJson(Info(reader));
  });

  struct CatArgs {
    std::string file;
    std::vector<std::string> topics;
    uint64_t limit = 0;
    int64_t start_ns = 0;
    int64_t end_ns = std::numeric_limits<int64_t>::max();
    bool recover = false;
  };
  auto cat_args = std::make_shared<CatArgs>();
  CLI::App* cat = mcap->add_subcommand(
      "cat", "Print messages in log-time order, one JSON object per line (topic, times, size)");
  cat->add_option("file", cat_args->file, "MCAP file")->required();
  cat->add_option("--topic", cat_args->topics, "Only these topics (repeatable)");
  cat->add_option("--limit", cat_args->limit, "Stop after N messages (0: all)");
  cat->add_option("--start-ns", cat_args->start_ns, "First log time, inclusive");
  cat->add_option("--end-ns", cat_args->end_ns, "Last log time, exclusive");
  cat->add_flag("--recover", cat_args->recover, "Skip damaged chunks instead of failing");
  cat->callback([cat_args] {
    io::McapReader reader = OpenRecording(cat_args->file, cat_args->recover);
    io::McapReadOptions options;
    options.topics = cat_args->topics;
    options.start_ns = cat_args->start_ns;
    options.end_ns = cat_args->end_ns;
    options.skip_damaged_chunks = cat_args->recover;
    uint64_t printed = 0;
    const io::McapReadResult result = reader.ReadMessages(options, [&](const io::McapMessageView& m) {
      const nlohmann::json line = {{"topic", m.channel->topic},
                                   {"sequence", m.sequence},
                                   {"log_time_ns", m.log_time_ns},
                                   {"publish_time_ns", m.publish_time_ns},
                                   {"size", m.data.size()}};
      std::cout << line.dump() << '\n';
      return cat_args->limit == 0 || ++printed < cat_args->limit;
    });
    for (const std::string& skipped : result.skipped) std::cerr << "perennial: warning: skipped " << skipped << "\n";
    std::cout.flush();
  });
}

}  // namespace perennial::cli
