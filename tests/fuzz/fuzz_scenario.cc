// fuzz_scenario: the simulator's scenario files (sim::ParseScenario: YAML read strictly through
// YamlFields, dates and times, the world, the vehicle, the sensors and the traversals), and
// sim::ParseDateTimeNs on its own when the input has a NUL (date before it, time after).
#include <cstdint>
#include <string_view>

#include "fuzz_util.h"
#include "perennial/common/error.h"
#include "perennial/sim/scenario.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text = perennial::fuzz::AsText(data, size);
  try {
    const auto parts = perennial::fuzz::SplitParts(text);
    if (parts.size() == 2) {
      (void)perennial::sim::ParseDateTimeNs(parts[0], parts[1], "fuzz");
    } else {
      (void)perennial::sim::ParseScenario(text, "fuzz.yaml");
    }
  } catch (const perennial::InputError&) {
  }
  return 0;
}
