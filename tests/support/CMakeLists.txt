# perennial::testing: the helpers of tests/support/include and the main of every test executable
# (src/main.cc: gtest's, except that in CI, CI=true, a skipped test fails the run).
perennial_add_library(testing SOURCES src/main.cc
  PUBLIC_LINK perennial::common GTest::gtest nlohmann_json::nlohmann_json)
