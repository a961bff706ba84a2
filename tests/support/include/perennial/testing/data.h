#pragma once
// Test helpers for the shared real data and the built binaries.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "perennial/common/data_dir.h"
#include "perennial/testing/ci.h"

namespace perennial::testing {

#if !defined(PERENNIAL_TEST_BIN_DIR) || !defined(PERENNIAL_TEST_SOURCE_DIR)
#error "perennial/testing/data.h is for targets made by perennial_add_test"
#endif

// The executables of this build (build/bin); PERENNIAL_BIN_DIR overrides it.
inline std::filesystem::path BinDir() {
  const char* dir = std::getenv("PERENNIAL_BIN_DIR");
  return (dir != nullptr && *dir != '\0') ? std::filesystem::path(dir)
                                          : std::filesystem::path(PERENNIAL_TEST_BIN_DIR);
}

// The perennial command-line tool of this build.
inline std::filesystem::path PerennialBin() { return BinDir() / "perennial"; }

// The source tree of this build (for test fixtures kept in the repository).
inline std::filesystem::path SourceDir() {
  const char* dir = std::getenv("PERENNIAL_SOURCE_DIR");
  return (dir != nullptr && *dir != '\0') ? std::filesystem::path(dir)
                                          : std::filesystem::path(PERENNIAL_TEST_SOURCE_DIR);
}

// A fresh empty folder for one test, removed by the caller or left for inspection on failure.
inline std::filesystem::path TempDir(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::filesystem::path p = std::filesystem::temp_directory_path() /
                            ("perennial_" + name + "_" + (info ? info->name() : "x") + "_" +
                             std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

}  // namespace perennial::testing

// Skips the current test, saying why, when a shared data set is absent (a user's clone); in CI
// (CI=true), which has the data, its absence fails the test instead, naming the folder.
#define PERENNIAL_REQUIRE_DATA(var, relative)                                                        \
  const auto var##_opt = ::perennial::FindData(relative);                                            \
  if (!var##_opt) {                                                                                  \
    const std::string var##_absent =                                                                 \
        "shared data " + (::perennial::DataDir() / (relative)).string() + " is absent";              \
    if (::perennial::testing::InCi()) {                                                              \
      FAIL() << var##_absent << ": in CI (CI=true) every test must run; the shared data folder is "  \
             << ::perennial::DataDir().string() << " (PERENNIAL_DATA_DIR sets another)";            \
    }                                                                                                \
    GTEST_SKIP() << var##_absent << ": set PERENNIAL_DATA_DIR to the shared data folder to run this"; \
  }                                                                                                  \
  const std::filesystem::path var = *var##_opt
