// The ingest's spool of uploads: chunks on disk as they arrive, kept over a restart (a damaged
// chunk file is asked for again), the sortie put together and checked once whole, and chunks that
// contradict the upload refused without touching what it holds.
#include "upload_spool.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/testing/data.h"

namespace perennial::services {
namespace {

namespace fs = std::filesystem;

class UploadSpoolTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = perennial::testing::TempDir("upload_spool");
    for (size_t i = 0; i < 10000; ++i) sortie_.push_back(static_cast<uint8_t>((i * 7919) >> 3));
    chunks_ = msg::SplitIntoChunks(sortie_, 1000);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }
  msg::SortieChunk Chunk(uint32_t i) const {
    msg::SortieChunk c;
    c.upload_id = "car-1/sortie 7";
    c.vehicle_id = "car-1";
    c.sortie_name = "sortie_7.mcap";
    c.chunk = chunks_.at(i);
    return c;
  }
  static std::vector<uint8_t> Bytes(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  fs::path dir_;
  std::vector<uint8_t> sortie_;
  std::vector<msg::Chunk> chunks_;
};

TEST_F(UploadSpoolTest, ChunksSurviveARestartAndTheWholeSortieIsChecked) {
  const std::string id = "car-1/sortie 7";
  {
    UploadSpool spool(dir_);
    for (const uint32_t i : {0u, 3u, 4u, 9u}) EXPECT_TRUE(spool.Add(Chunk(i)));
    EXPECT_FALSE(spool.Add(Chunk(3)));  // a retransmission
    const msg::UploadStatus s = spool.Status(id);
    EXPECT_EQ(s.state, msg::UploadState::kReceiving);
    EXPECT_EQ(s.chunk_count, 10u);
    EXPECT_EQ(s.chunks_received, 4u);
    EXPECT_EQ(s.missing, (std::vector<uint32_t>{1, 2, 5, 6, 7, 8}));
    msg::Validate(s);
  }
  // Restarted: the chunks are read back; one that a crash left damaged is asked for again.
  const fs::path folder = dir_ / EscapeFileName(id);
  ASSERT_TRUE(fs::is_directory(folder / "chunks"));
  std::ofstream(folder / "chunks" / "4", std::ios::binary | std::ios::trunc) << "PRNLCHK1 cut short";
  UploadSpool spool(dir_);
  ASSERT_EQ(spool.UploadIds(), std::vector<std::string>{id});
  EXPECT_EQ(spool.Status(id).missing, (std::vector<uint32_t>{1, 2, 4, 5, 6, 7, 8}));
  for (const uint32_t i : {1u, 2u, 4u, 5u, 6u, 7u}) EXPECT_TRUE(spool.Add(Chunk(i)));
  EXPECT_TRUE(spool.Ingesting().empty());
  EXPECT_TRUE(spool.Add(Chunk(8)));
  // Whole: the sortie is on disk under its name and the chunks are gone.
  EXPECT_EQ(spool.Ingesting(), std::vector<std::string>{id});
  EXPECT_EQ(spool.SortiePath(id), folder / "sortie_7.mcap");
  EXPECT_EQ(Bytes(spool.SortiePath(id)), sortie_);
  EXPECT_FALSE(fs::exists(folder / "chunks"));
  const msg::UploadStatus s = spool.Status(id);
  EXPECT_EQ(s.state, msg::UploadState::kIngesting);
  EXPECT_EQ(s.chunks_received, 10u);
  EXPECT_TRUE(s.missing.empty());
  msg::Validate(s);
  EXPECT_FALSE(spool.Add(Chunk(2)));  // nothing more to take

  // The state and the commit's session survive a restart too.
  spool.SetSentSession(id, {"sortie_7", 10, 20});
  spool.SetCommitted(id, R"({"kind":"rich"})", false);
  EXPECT_FALSE(fs::exists(folder / "sortie_7.mcap"));
  const UploadSpool again(dir_);
  const SpooledUpload* u = again.Find(id);
  ASSERT_NE(u, nullptr);
  EXPECT_EQ(u->state, msg::UploadState::kCommitted);
  ASSERT_TRUE(u->sent_session.has_value());
  EXPECT_EQ(u->sent_session->name, "sortie_7");
  EXPECT_EQ(u->sent_session->end_ns, 20);
  const msg::UploadStatus committed = again.Status(id);
  EXPECT_EQ(committed.result_json, R"({"kind":"rich"})");
  msg::Validate(committed);
}

TEST_F(UploadSpoolTest, ContradictingChunksAreRefusedAndChangeNothing) {
  UploadSpool spool(dir_);
  ASSERT_TRUE(spool.Add(Chunk(0)));
  msg::SortieChunk other_vehicle = Chunk(1);
  other_vehicle.vehicle_id = "car-2";
  EXPECT_THROW(spool.Add(other_vehicle), InputError);
  msg::SortieChunk damaged = Chunk(1);
  damaged.chunk.data[10] ^= 1;
  EXPECT_THROW(spool.Add(damaged), InputError);
  // Other bytes under an index already held: the good chunk stays, on disk too.
  msg::SortieChunk changed = Chunk(0);
  changed.chunk.data[0] ^= 1;
  changed.chunk.crc32 = msg::Crc32(changed.chunk.data);
  EXPECT_THROW(spool.Add(changed), InputError);
  msg::SortieChunk escape = Chunk(1);
  escape.upload_id = "car-1/other";
  escape.sortie_name = "../../etc/passwd";
  EXPECT_THROW(spool.Add(escape), InputError);
  EXPECT_EQ(spool.Find("car-1/other"), nullptr);
  EXPECT_EQ(spool.Status("car-1/sortie 7").chunks_received, 1u);
  const UploadSpool reopened(dir_);
  EXPECT_EQ(reopened.Status("car-1/sortie 7").chunks_received, 1u);
}

TEST_F(UploadSpoolTest, AFailedUploadStartsAgainWithItsNextChunk) {
  UploadSpool spool(dir_);
  for (uint32_t i = 0; i < 10; ++i) spool.Add(Chunk(i));
  spool.SetFailed("car-1/sortie 7", "the map store did not answer");
  msg::UploadStatus s = spool.Status("car-1/sortie 7");
  EXPECT_EQ(s.state, msg::UploadState::kFailed);
  EXPECT_EQ(s.error, "the map store did not answer");
  msg::Validate(s);
  EXPECT_TRUE(spool.Add(Chunk(5)));
  s = spool.Status("car-1/sortie 7");
  EXPECT_EQ(s.state, msg::UploadState::kReceiving);
  EXPECT_EQ(s.chunks_received, 1u);
  EXPECT_EQ(s.missing.size(), 9u);
  msg::Validate(s);
}

TEST(EscapeFileName, EveryIdGetsAFolderOfItsOwn) {
  EXPECT_EQ(EscapeFileName("car-1/sortie_00.x"), "car-1%2Fsortie_00.x");
  EXPECT_EQ(EscapeFileName(".."), "%2E.");
  EXPECT_NE(EscapeFileName("a/b"), EscapeFileName("a%2Fb"));
}

}  // namespace
}  // namespace perennial::services
