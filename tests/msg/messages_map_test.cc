#include "perennial/msg/messages_map.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <string>

#include "message_checks.h"
#include "perennial/common/error.h"
#include "perennial/msg/messages_testing.h"

namespace perennial::msg::testing {
namespace {

TEST(MapMessages, RoundTrip) {
  ExpectRoundTrip(ExampleCommitRequest(0));
  ExpectRoundTrip(ExampleCommitRequest(2));
  ExpectRoundTrip(ExampleCommitResult(true));
  ExpectRoundTrip(ExampleCommitResult(false));
  ExpectRoundTrip(ExampleMapRequest());
  ExpectRoundTrip(ExampleMapChunk(true));
  ExpectRoundTrip(ExampleMapChunk(false));
  ExpectRoundTrip(ExampleSummarizeRequest());
  ExpectRoundTrip(ExampleSummarizeResult(true));
  ExpectRoundTrip(ExampleSummarizeResult(false));
}

TEST(MapMessages, EveryTruncatedPrefixIsRejected) {
  ExpectEveryTruncationRejected(ExampleCommitRequest(1));
  ExpectEveryTruncationRejected(ExampleCommitResult(false));
  ExpectEveryTruncationRejected(ExampleMapRequest());
  ExpectEveryTruncationRejected(ExampleMapChunk(true));
  ExpectEveryTruncationRejected(ExampleSummarizeRequest());
  ExpectEveryTruncationRejected(ExampleSummarizeResult(true));
}

TEST(MapMessages, EncodeRefusesInconsistentMessages) {
  CommitRequest commit = ExampleCommitRequest();
  commit.commit_id.clear();
  ExpectEncodeRejects(commit, "CommitRequest: commit_id is empty");
  commit = ExampleCommitRequest();
  commit.kind = static_cast<CommitKind>(3);
  ExpectEncodeRejects(
      commit, "CommitRequest: kind 3 is not one of observation-session, rich-session, removal");
  commit = ExampleCommitRequest(1);
  commit.payload.offset = 2000;
  ExpectEncodeRejects(commit, "CommitRequest.payload: chunk 1 of 3 holds bytes [2000, 3024)");

  CommitResult result = ExampleCommitResult(true);
  result.stale = true;
  ExpectEncodeRejects(result, "CommitResult: accepted and stale at once");
  result = ExampleCommitResult(false);
  result.reason.clear();
  ExpectEncodeRejects(result, "CommitResult: refused without a reason");

  MapRequest request = ExampleMapRequest();
  request.map_id.clear();
  ExpectEncodeRejects(request, "MapRequest: map_id is empty");

  MapChunk chunk = ExampleMapChunk(true);
  chunk.base_version = chunk.version;
  ExpectEncodeRejects(chunk, "MapChunk: a delta from base_version 12 to version 12");
  chunk = ExampleMapChunk(false);
  chunk.base_version = 3;
  ExpectEncodeRejects(chunk, "MapChunk: a snapshot with base_version 3");
  chunk = ExampleMapChunk(true);
  chunk.data.count = 0;
  ExpectEncodeRejects(chunk, "MapChunk.data: count is 0");

  SummarizeRequest summarize = ExampleSummarizeRequest();
  summarize.budget = 0;
  ExpectEncodeRejects(summarize, "SummarizeRequest: budget is 0");
  summarize = ExampleSummarizeRequest();
  summarize.time_limit_s = std::numeric_limits<double>::infinity();
  ExpectEncodeRejects(summarize, "SummarizeRequest: time_limit_s inf");
  summarize = ExampleSummarizeRequest();
  summarize.solver = static_cast<SummarizationSolver>(2);
  ExpectEncodeRejects(summarize, "SummarizeRequest: solver 2");

  SummarizeResult done = ExampleSummarizeResult(true);
  done.error = "x";
  ExpectEncodeRejects(done, "SummarizeResult: ok with an error");
  done = ExampleSummarizeResult(true);
  done.result_json = "kept 3";
  ExpectEncodeRejects(done, "SummarizeResult: result_json is not a JSON object");
  done = ExampleSummarizeResult(false);
  done.result_json = "{}";
  ExpectEncodeRejects(done, "SummarizeResult: failed with a result_json");
}

TEST(MapMessages, DecodeRejectsInvalidValuesOnTheWire) {
  Bytes bytes = Encode(ExampleSummarizeRequest());
  Patch<double>(&bytes, 60.0, -60.0);
  ExpectDecodeRejects<SummarizeRequest>(bytes, "SummarizeRequest: time_limit_s -60");

  const MapChunk chunk = ExampleMapChunk(true);
  bytes = Encode(chunk);
  Patch<std::uint64_t>(&bytes, chunk.base_version, 0);
  ExpectDecodeRejects<MapChunk>(bytes, "MapChunk: a delta from base_version 0");

  // A boolean byte that is neither 0 nor 1 is corruption, not "true".
  Bytes result = Encode(ExampleCommitResult(true));
  const std::string id = "ingest-1/12";
  const auto at = std::search(result.begin(), result.end(), id.begin(), id.end());
  ASSERT_NE(at, result.end());
  const auto accepted = at + static_cast<std::ptrdiff_t>(id.size()) + 1;  // after the NUL
  ASSERT_EQ(*accepted, 1u);
  *accepted = 2;
  ExpectDecodeRejects<CommitResult>(result, "CommitResult.accepted");
}

TEST(MapMessages, NamesAndSolverParsing) {
  EXPECT_EQ(CommitKindName(CommitKind::kObservationSession), "observation-session");
  EXPECT_EQ(CommitKindName(CommitKind::kRichSession), "rich-session");
  EXPECT_EQ(CommitKindName(CommitKind::kRemoval), "removal");
  for (SummarizationSolver s : {SummarizationSolver::kCbc, SummarizationSolver::kIpopt}) {
    EXPECT_EQ(ParseSummarizationSolver(SummarizationSolverName(s)), s);
  }
  EXPECT_THROW(ParseSummarizationSolver("lpsolve"), InputError);
}

}  // namespace
}  // namespace perennial::msg::testing
