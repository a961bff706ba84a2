#pragma once
// Whether the tests run in CI, where every test must run.
//
// A user's clone may lack the shared data or a tool, and its tests skip, saying why; CI has all of
// them, so there a skip means a test that did not run, and it fails the run (tests/support/src/
// main.cc, deploy/ctest.sh). Otherwise a regression that makes a test skip would leave CI green.
#include <cstdlib>
#include <string_view>

namespace perennial::testing {

// CI=true, as CI services set it (and .ci/run); deploy/ctest.sh tests the same value.
inline bool InCi() {
  const char* ci = std::getenv("CI");
  return ci != nullptr && std::string_view(ci) == "true";
}

}  // namespace perennial::testing
