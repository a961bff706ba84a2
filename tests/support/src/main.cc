// The main of every test executable (perennial_add_test links it instead of gtest_main).
//
// Outside CI it is gtest's main: a test that cannot run here (no shared data, no tool) skips and
// says why. In CI (CI=true) everything is there, so a skip is a test that did not run: the run
// exits non-zero and names the skipped tests. gtest's printer is wrapped so that it prints such a
// test "[  FAILED  ]", not "[  SKIPPED ]": ctest marks a test whose output holds "[  SKIPPED ]" as
// skipped whatever its exit code (the SKIP_REGULAR_EXPRESSION of gtest_discover_tests), and a
// skipped test does not fail ctest. deploy/ctest.sh checks ctest's own report as well, so that
// neither this nor that check alone can let a skip through.
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "perennial/testing/ci.h"

namespace perennial::testing {
namespace {

std::string Count(int n, const char* what) {
  return std::to_string(n) + " " + what + (n == 1 ? "" : "s");
}

std::string FullName(const ::testing::TestInfo& test) {
  return std::string(test.test_suite_name()) + "." + test.name();
}

// The message of the test's skip (what GTEST_SKIP() was given).
std::string SkipReason(const ::testing::TestInfo& test) {
  const ::testing::TestResult& result = *test.result();
  for (int i = 0; i < result.total_part_count(); ++i) {
    const ::testing::TestPartResult& part = result.GetTestPartResult(i);
    if (part.skipped()) return part.message();
  }
  return {};
}

// gtest's result printer, except that a skipped test is reported as a failure.
class SkipsFailPrinter : public ::testing::TestEventListener {
 public:
  explicit SkipsFailPrinter(::testing::TestEventListener* printer) : printer_(printer) {}

  void OnTestProgramStart(const ::testing::UnitTest& unit) override { printer_->OnTestProgramStart(unit); }
  void OnTestIterationStart(const ::testing::UnitTest& unit, int iteration) override {
    skipped_.clear();
    printer_->OnTestIterationStart(unit, iteration);
  }
  void OnEnvironmentsSetUpStart(const ::testing::UnitTest& unit) override {
    printer_->OnEnvironmentsSetUpStart(unit);
  }
  void OnEnvironmentsSetUpEnd(const ::testing::UnitTest& unit) override {
    printer_->OnEnvironmentsSetUpEnd(unit);
  }
  void OnTestSuiteStart(const ::testing::TestSuite& suite) override { printer_->OnTestSuiteStart(suite); }
#ifndef GTEST_REMOVE_LEGACY_TEST_CASEAPI_
  // gtest calls both the suite and the legacy case events; its printer implements the latter.
  void OnTestCaseStart(const ::testing::TestCase& suite) override { printer_->OnTestCaseStart(suite); }
  void OnTestCaseEnd(const ::testing::TestCase& suite) override { printer_->OnTestCaseEnd(suite); }
#endif
  void OnTestStart(const ::testing::TestInfo& test) override { printer_->OnTestStart(test); }
  void OnTestDisabled(const ::testing::TestInfo& test) override { printer_->OnTestDisabled(test); }
  void OnTestPartResult(const ::testing::TestPartResult& part) override { printer_->OnTestPartResult(part); }
  void OnTestEnd(const ::testing::TestInfo& test) override {
    if (!test.result()->Skipped()) {
      printer_->OnTestEnd(test);
      return;
    }
    skipped_.push_back(FullName(test) + " (skipped: " + SkipReason(test) + ")");
    std::printf("[  FAILED  ] %s (%lld ms): skipped, and in CI (CI=true) every test must run\n",
                FullName(test).c_str(), static_cast<long long>(test.result()->elapsed_time()));
    std::fflush(stdout);
  }
  void OnTestSuiteEnd(const ::testing::TestSuite& suite) override { printer_->OnTestSuiteEnd(suite); }
  void OnEnvironmentsTearDownStart(const ::testing::UnitTest& unit) override {
    printer_->OnEnvironmentsTearDownStart(unit);
  }
  void OnEnvironmentsTearDownEnd(const ::testing::UnitTest& unit) override {
    printer_->OnEnvironmentsTearDownEnd(unit);
  }
  // gtest's summary lists the skipped tests under "[  SKIPPED ]"; with skips, this one lists them
  // among the failures.
  void OnTestIterationEnd(const ::testing::UnitTest& unit, int iteration) override {
    if (skipped_.empty()) {
      printer_->OnTestIterationEnd(unit, iteration);
      return;
    }
    std::vector<std::string> failed;
    std::vector<std::string> failed_suites;
    for (int i = 0; i < unit.total_test_suite_count(); ++i) {
      const ::testing::TestSuite& suite = *unit.GetTestSuite(i);
      if (!suite.should_run()) continue;
      for (int j = 0; j < suite.total_test_count(); ++j) {
        const ::testing::TestInfo& test = *suite.GetTestInfo(j);
        if (test.should_run() && test.result()->Failed()) failed.push_back(FullName(test));
      }
      if (suite.ad_hoc_test_result().Failed()) failed_suites.push_back(suite.name());
    }
    failed.insert(failed.end(), skipped_.begin(), skipped_.end());
    std::printf("[==========] %s from %s ran. (%lld ms total)\n",
                Count(unit.test_to_run_count(), "test").c_str(),
                Count(unit.test_suite_to_run_count(), "test suite").c_str(),
                static_cast<long long>(unit.elapsed_time()));
    std::printf("[  PASSED  ] %s.\n", Count(unit.successful_test_count(), "test").c_str());
    std::printf("[  FAILED  ] %s, listed below:\n", Count(static_cast<int>(failed.size()), "test").c_str());
    for (const std::string& name : failed) std::printf("[  FAILED  ] %s\n", name.c_str());
    for (const std::string& name : failed_suites) {
      std::printf("[  FAILED  ] %s: SetUpTestSuite or TearDownTestSuite\n", name.c_str());
    }
    std::printf("\n %zu FAILED, %zu of them skipped: in CI (CI=true) a skip is a failure\n", failed.size(),
                skipped_.size());
    std::fflush(stdout);
  }
  void OnTestProgramEnd(const ::testing::UnitTest& unit) override { printer_->OnTestProgramEnd(unit); }

 private:
  std::unique_ptr<::testing::TestEventListener> printer_;
  std::vector<std::string> skipped_;  // of this iteration, with their reasons
};

}  // namespace
}  // namespace perennial::testing

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  if (!perennial::testing::InCi()) return RUN_ALL_TESTS();
  ::testing::UnitTest& unit = *::testing::UnitTest::GetInstance();
  ::testing::TestEventListeners& listeners = unit.listeners();
  if (::testing::TestEventListener* printer = listeners.Release(listeners.default_result_printer())) {
    listeners.Append(new perennial::testing::SkipsFailPrinter(printer));  // owned by gtest
  }
  const int status = RUN_ALL_TESTS();
  return status == 0 && unit.skipped_test_count() > 0 ? 1 : status;
}
