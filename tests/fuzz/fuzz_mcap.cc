// fuzz_mcap: the MCAP reader (index, summary fallback, chunk decompression, metadata), the typed
// reading of recordings (io::ReadTopic) and the sortie reader on top of it. The input is the
// file: the reader reads only from a path, so each input is written to a scratch file first.
#include <cstdint>
#include <string>

#include "fuzz_util.h"
#include "perennial/common/error.h"
#include "perennial/io/mcap_reader.h"
#include "perennial/io/recording.h"
#include "perennial/io/sortie.h"

namespace {

using perennial::InputError;
namespace io = perennial::io;

// Reads every byte of each message, so that ASan sees a span that reaches outside its buffer.
uint64_t Checksum(const io::McapMessageView& view) {
  uint64_t sum = static_cast<uint64_t>(view.log_time_ns) + view.sequence;
  for (const uint8_t b : view.data) sum = sum * 31 + b;
  if (view.channel != nullptr) sum += view.channel->topic.size();
  if (view.schema != nullptr) sum += view.schema->data.size();
  return sum;
}

void ReadEverything(const std::filesystem::path& path) {
  io::McapReader reader = io::McapReader::Open(path);
  try {
    for (const auto& metadata : reader.ReadMetadata()) (void)metadata.name.size();
  } catch (const InputError&) {
  }
  volatile uint64_t sink = 0;
  io::McapReadOptions lenient;
  lenient.skip_damaged_chunks = true;
  reader.ReadMessages(lenient, [&](const io::McapMessageView& view) {
    sink = sink + Checksum(view);
    return true;
  });
  // A topic and a time window take the index's selective paths; the strict mode throws at the
  // first damaged chunk.
  if (!reader.channels().empty()) {
    io::McapReadOptions some;
    some.topics.push_back(reader.channels().begin()->second.topic);
    if (!reader.chunks().empty()) {
      some.start_ns = reader.chunks().front().message_start_ns;
      some.end_ns = reader.chunks().front().message_end_ns;
    }
    try {
      reader.ReadMessages(some, [&](const io::McapMessageView& view) {
        sink = sink + Checksum(view);
        return true;
      });
    } catch (const InputError&) {
    }
  }
  try {
    (void)io::ReadTopic<perennial::msg::PoseStamped>(reader, io::topics::kGroundTruthPose);
  } catch (const InputError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path path = perennial::fuzz::ScratchDir("fuzz_mcap") / "input.mcap";
  perennial::fuzz::WriteFile(path, perennial::fuzz::AsText(data, size));
  try {
    ReadEverything(path);
  } catch (const InputError&) {
  }
  try {
    (void)io::ReadSortie(path, io::FrameSlice{});
  } catch (const InputError&) {
  }
  return 0;
}
