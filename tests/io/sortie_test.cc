// io::ReadSortie on a small recording (a rig, feature frames, ground truth): the intact file reads
// whole; cut short anywhere (inside a chunk, before the DataEnd, between the data and the summary,
// inside the Header, to nothing), left unfinished by its writer or with a chunk corrupted, it is an
// InputError naming the file and the damage, never a shorter sortie.
#include "perennial/io/sortie.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/io/mcap_reader.h"
#include "perennial/io/recording.h"
#include "perennial/msg/messages_testing.h"
#include "perennial/testing/data.h"

namespace perennial::io {
namespace {

namespace fs = std::filesystem;

constexpr size_t kFrames = 60;
// MCAP framing (the specification's): every record is opcode (1) + length (8) + body; the
// DataEnd body is one CRC (4); the Footer (opcode 0x02, body of 20) precedes the closing magic (8).
constexpr uint8_t kDataEndOpcode = 0x0F;
constexpr uint8_t kFooterOpcode = 0x02;
constexpr uint64_t kDataEndRecord = 9 + 4;
constexpr uint64_t kFooterAndMagic = 9 + 20 + 8;

std::string FileBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Writes the sortie; without `close`, the writer is destroyed unfinished and leaves `path.tmp`.
void WriteSortie(const fs::path& path, bool close) {
  McapWriterOptions options;
  options.chunk_size = 4096;  // a few frames per chunk: many chunks, so that a cut can fall inside one
  options.sync_on_close = false;
  RecordingWriter writer = RecordingWriter::Open(path, options);
  writer.Write(topics::kRig, msg::testing::ExampleRig("vehicle-7"), "state");
  for (size_t i = 0; i < kFrames; ++i) {
    const int64_t stamp_ns = 1'000'000'000 + static_cast<int64_t>(i) * 50'000'000;
    msg::FeatureFrame frame = msg::testing::ExampleFeatureFrame(20, i);
    frame.header.stamp_ns = stamp_ns;
    writer.Write(topics::kFeatures, frame);
    msg::PoseStamped pose = msg::testing::ExamplePoseStamped();
    pose.header.stamp_ns = stamp_ns;
    pose.pose.position.x() = 0.5 * static_cast<double>(i);
    writer.Write(topics::kGroundTruthPose, pose);
  }
  if (close) writer.Close();
}

class ReadSortieTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::TempDir("io_sortie");
    intact_ = dir_ / "sortie.mcap";
    WriteSortie(intact_, true);
    bytes_ = FileBytes(intact_);
    chunks_ = McapReader::Open(intact_).chunks();
    ASSERT_GE(chunks_.size(), 3u) << "the recording should span several chunks";
    ASSERT_GT(bytes_.size(), kFooterAndMagic);
    const uint64_t footer_at = bytes_.size() - kFooterAndMagic;
    ASSERT_EQ(static_cast<uint8_t>(bytes_[footer_at]), kFooterOpcode);
    std::memcpy(&summary_start_, bytes_.data() + footer_at + 9, sizeof(summary_start_));
    ASSERT_GT(summary_start_, kDataEndRecord);
    ASSERT_LT(summary_start_, footer_at);
    data_end_ = summary_start_ - kDataEndRecord;
    ASSERT_EQ(static_cast<uint8_t>(bytes_[data_end_]), kDataEndOpcode) << "no DataEnd before the summary";
  }
  void TearDown() override { fs::remove_all(dir_); }

  // The intact recording's first `size` bytes, as a file of its own.
  fs::path Cut(uint64_t size) {
    const fs::path path = dir_ / ("cut_at_" + std::to_string(size) + ".mcap");
    std::ofstream(path, std::ios::binary) << bytes_.substr(0, size);
    return path;
  }

  // ReadSortie must throw InputError naming `path` and containing every one of `words`.
  static void ExpectRefused(const fs::path& path, const std::vector<std::string>& words) {
    SCOPED_TRACE(path.filename().string());
    try {
      const Sortie sortie = ReadSortie(path, {});
      ADD_FAILURE() << "read as a sortie of " << sortie.frame_count << " frames";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(path.string()), std::string::npos) << what;
      for (const std::string& word : words) EXPECT_NE(what.find(word), std::string::npos) << word << " in: " << what;
    }
  }

  fs::path dir_;
  fs::path intact_;
  std::string bytes_;
  std::vector<McapChunkInfo> chunks_;
  uint64_t summary_start_ = 0;
  uint64_t data_end_ = 0;
};

TEST_F(ReadSortieTest, AnIntactRecordingReadsWhole) {
  const Sortie sortie = ReadSortie(intact_, {});
  EXPECT_TRUE(sortie.has_features);
  EXPECT_EQ(sortie.frame_count, kFrames);
  ASSERT_EQ(sortie.frames.size(), kFrames);
  EXPECT_EQ(sortie.frames.back().features.frame_index, kFrames - 1);
  EXPECT_EQ(sortie.ground_truth.poses.size(), kFrames);
  EXPECT_EQ(sortie.rig.size(), msg::testing::ExampleRig("vehicle-7").cameras.size());
}

TEST_F(ReadSortieTest, ACutInsideAChunkIsRefusedAtThatChunk) {
  for (const McapChunkInfo& chunk : {chunks_.at(1), chunks_.at(chunks_.size() / 2), chunks_.back()}) {
    // In the chunk's record prefix, inside its (compressed) messages, and one byte short of its end.
    for (const uint64_t at : {chunk.offset + 5, chunk.offset + chunk.length / 2, chunk.offset + chunk.length - 1}) {
      ExpectRefused(Cut(at), {"truncated", "offset " + std::to_string(chunk.offset)});
    }
  }
}

TEST_F(ReadSortieTest, ACutAfterTheDataIsRefused) {
  // Every chunk whole, but no DataEnd record.
  ExpectRefused(Cut(data_end_), {"truncated", "without a DataEnd", "offset " + std::to_string(data_end_)});
  // The data section complete, the summary missing, then half there, then all but the last byte.
  const uint64_t footer_at = bytes_.size() - kFooterAndMagic;
  for (const uint64_t at : {summary_start_, summary_start_ + (footer_at - summary_start_) / 2,
                            static_cast<uint64_t>(bytes_.size() - 1)}) {
    ExpectRefused(Cut(at), {"truncated", "offset " + std::to_string(at)});
  }
}

TEST_F(ReadSortieTest, ACutInsideTheHeaderOrToNothingIsRefused) {
  // The Header record follows the 8-byte magic; 0 and 3 bytes do not even hold the magic.
  ExpectRefused(Cut(12), {"truncated Header record", "offset 8"});
  ExpectRefused(Cut(20), {"Header record", "truncated", "offset 8"});
  ExpectRefused(Cut(3), {"truncated"});
  ExpectRefused(Cut(0), {"truncated"});
}

TEST_F(ReadSortieTest, AnUnfinishedRecordingIsRefused) {
  // A logger that died: its writer flushed the open chunk but wrote neither DataEnd nor summary.
  const fs::path unfinished = dir_ / "unfinished.mcap";
  WriteSortie(unfinished, false);
  const fs::path tmp = unfinished.string() + ".tmp";
  ASSERT_TRUE(fs::exists(tmp));
  ExpectRefused(tmp, {"truncated"});
}

TEST_F(ReadSortieTest, ACorruptChunkIsRefused) {
  // Summary and footer intact (index-based access), one chunk's payload altered: its CRC fails
  // when the frames are read.
  const McapChunkInfo& chunk = chunks_.at(chunks_.size() / 2);
  std::string bytes = bytes_;
  bytes[chunk.offset + chunk.length - 10] ^= 0x5A;
  const fs::path corrupt = dir_ / "corrupt.mcap";
  std::ofstream(corrupt, std::ios::binary) << bytes;
  ExpectRefused(corrupt, {"damaged", "offset " + std::to_string(chunk.offset)});
}

}  // namespace
}  // namespace perennial::io
