#pragma once
// A suite's shared set-up (SetUpTestSuite) whose failure fails every test of the suite.
//
// Why not let gtest handle it: gtest 1.12 reports an exception or a failed assertion in
// SetUpTestSuite as a failure of the suite alone and marks each of its tests "[  SKIPPED ]"
// without running it. ctest runs one test per process (gtest_discover_tests) and sets
// SKIP_REGULAR_EXPRESSION on that text, so it counted every such test as skipped, not failed: a
// regression that made `perennial simulate` fail in a suite's set-up left CI green. Here the
// set-up's exceptions and assertion failures are kept instead, and each test fails with them.
//
//   static void SetUpTestSuite() { set_up_.Run([] { ...; ASSERT_EQ(...); ... }); }
//   void SetUp() override { set_up_.Check(); }
//   static testing::SuiteSetUp set_up_;
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <exception>
#include <string>

namespace perennial::testing {

class SuiteSetUp {
 public:
  // Runs the set-up `body` and keeps what went wrong in it: an exception, or its gtest assertion
  // failures (and skips), which are intercepted so that gtest does not skip the suite for them.
  template <typename Body>
  void Run(Body&& body) {
    error_.clear();
    skip_.clear();
    ::testing::TestPartResultArray results;
    {
      const ::testing::ScopedFakeTestPartResultReporter intercept(
          ::testing::ScopedFakeTestPartResultReporter::INTERCEPT_ALL_THREADS, &results);
      try {
        body();
      } catch (const std::exception& e) {
        error_ = std::string("exception: ") + e.what();
      } catch (...) {
        error_ = "an exception that is not a std::exception";
      }
    }
    for (int i = 0; i < results.size(); ++i) {
      const ::testing::TestPartResult& r = results.GetTestPartResult(i);
      if (r.type() == ::testing::TestPartResult::kSuccess) continue;  // SUCCEED()
      std::string& into = r.skipped() ? skip_ : error_;
      if (!into.empty()) into += "\n";
      into += std::string(r.file_name() != nullptr ? r.file_name() : "unknown file") + ":" +
              std::to_string(r.line_number()) + ": " + r.message();
    }
  }

  // For the fixture's SetUp(): fails the current test, fatally so that its body does not run, when
  // the set-up failed; skips it when the set-up skipped (a missing tool or data set). A SetUp()
  // that does more after it returns first when HasFatalFailure() || IsSkipped().
  void Check() const {
    if (!error_.empty()) FAIL() << "the suite's set-up (SetUpTestSuite) failed: " << error_;
    if (!skip_.empty()) GTEST_SKIP() << "the suite's set-up skipped: " << skip_;
  }

 private:
  std::string error_;  // empty: the set-up did not fail
  std::string skip_;
};

}  // namespace perennial::testing
