#include "perennial/msg/messages_upload.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "message_checks.h"
#include "perennial/common/error.h"
#include "perennial/msg/messages_testing.h"

namespace perennial::msg::testing {
namespace {

UploadStatus Committed() {
  UploadStatus m = ExampleUploadStatus();
  m.state = UploadState::kCommitted;
  m.chunks_received = m.chunk_count;
  m.missing.clear();
  m.result_json = R"({"session_id":4,"kind":"observation"})";
  return m;
}

TEST(UploadMessages, RoundTrip) {
  ExpectRoundTrip(ExampleSortieChunk(0));
  ExpectRoundTrip(ExampleSortieChunk(2));
  ExpectRoundTrip(ExampleUploadStatus());
  ExpectRoundTrip(Committed());
  UploadStatus failed = ExampleUploadStatus();
  failed.state = UploadState::kFailed;
  failed.error = "sortie_03.mcap: no rig description on /rig";
  ExpectRoundTrip(failed);
}

TEST(UploadMessages, EveryTruncatedPrefixIsRejected) {
  ExpectEveryTruncationRejected(ExampleSortieChunk(1));
  ExpectEveryTruncationRejected(Committed());
}

TEST(UploadMessages, EncodeRefusesStatusesThatDoNotAddUp) {
  UploadStatus m = ExampleUploadStatus();
  m.missing.pop_back();
  ExpectEncodeRejects(m, "UploadStatus: missing lists 2 chunks, 3 are missing");
  m = ExampleUploadStatus();
  m.missing = {2, 9, 5};
  ExpectEncodeRejects(m, "missing[2] = 5 is not an increasing chunk index below 10");
  m = ExampleUploadStatus();
  m.missing = {2, 5, 10};
  ExpectEncodeRejects(m, "missing[2] = 10 is not an increasing chunk index below 10");
  m = ExampleUploadStatus();
  m.chunks_received = 11;
  ExpectEncodeRejects(m, "chunks_received 11 exceeds chunk_count 10");
  m = ExampleUploadStatus();
  m.state = UploadState::kFailed;
  ExpectEncodeRejects(m, "UploadStatus: failed without an error");
  m = ExampleUploadStatus();
  m.error = "x";
  ExpectEncodeRejects(m, "UploadStatus: error 'x' in state receiving");
  m = ExampleUploadStatus();
  m.state = UploadState::kIngesting;
  ExpectEncodeRejects(m, "state ingesting with 7 of 10 chunks");
  m = Committed();
  m.result_json = "[1]";
  ExpectEncodeRejects(m, "UploadStatus: result_json is not a JSON object");
  m = ExampleUploadStatus();
  m.result_json = "{}";
  ExpectEncodeRejects(m, "result_json in state receiving");
  m = ExampleUploadStatus();
  m.state = static_cast<UploadState>(4);
  ExpectEncodeRejects(m, "UploadStatus: state 4");

  // More than 256 missing: the first 256 are listed.
  m = ExampleUploadStatus();
  m.chunk_count = 1000;
  m.chunks_received = 0;
  m.missing.clear();
  for (std::uint32_t i = 0; i < 256; ++i) m.missing.push_back(i);
  EXPECT_NO_THROW(Encode(m));
  m.missing.push_back(256);
  ExpectEncodeRejects(m, "missing lists 257 chunks, 1000 are missing (the first 256 are listed)");
}

TEST(UploadMessages, EncodeRefusesABadChunkOrEmptyKeys) {
  SortieChunk m = ExampleSortieChunk(2);
  m.chunk.data.push_back(0);
  ExpectEncodeRejects(m, "SortieChunk.chunk: chunk 2 of 3 holds bytes [2000, 2501)");
  m = ExampleSortieChunk();
  m.upload_id.clear();
  ExpectEncodeRejects(m, "SortieChunk: upload_id is empty");
  m = ExampleSortieChunk();
  m.sortie_name.clear();
  ExpectEncodeRejects(m, "SortieChunk: sortie_name is empty");
}

TEST(UploadMessages, DecodeRejectsInvalidValuesOnTheWire) {
  const SortieChunk chunk = ExampleSortieChunk(1);
  Bytes bytes = Encode(chunk);
  Patch<std::uint64_t>(&bytes, chunk.chunk.total_bytes, 1500);
  ExpectDecodeRejects<SortieChunk>(bytes, "SortieChunk.chunk: chunk 1 of 3 holds bytes");
  bytes = Encode(ExampleUploadStatus());
  Patch<std::uint32_t>(&bytes, 7, 8);  // chunks_received
  ExpectDecodeRejects<UploadStatus>(bytes, "missing lists 3 chunks, 2 are missing");
}

TEST(UploadMessages, StateNames) {
  EXPECT_EQ(UploadStateName(UploadState::kReceiving), "receiving");
  EXPECT_EQ(UploadStateName(UploadState::kIngesting), "ingesting");
  EXPECT_EQ(UploadStateName(UploadState::kCommitted), "committed");
  EXPECT_EQ(UploadStateName(UploadState::kFailed), "failed");
}

}  // namespace
}  // namespace perennial::msg::testing
