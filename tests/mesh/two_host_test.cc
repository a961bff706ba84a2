// The two-host deployment as a user tries it (deploy/two-host.sh): the cloud services and a
// vehicle in two network namespaces joined by a veth pair shaped to 1 Mbit/s down and 256 kbit/s
// up, Cyclone on unicast peers. A City sortie played across it localizes every frame that
// `perennial localize` localizes on this host (the loopback mesh is tested equal to localize in
// mesh_test.cc), at the same RMS within 5 %. Needs root for the namespaces and the shaper: it says
// so and skips without it (and a skip fails in CI, which runs as root).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "perennial/testing/command.h"
#include "perennial/testing/data.h"

namespace perennial::testing {
namespace {

nlohmann::json ReadJson(const std::filesystem::path& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path << " is missing";
  return nlohmann::json::parse(in, nullptr, false);
}

std::set<int> LocalizedFrames(const nlohmann::json& doc) {
  std::set<int> frames;
  for (const auto& r : doc.at("records")) {
    if (r.at("localized").get<bool>()) frames.insert(r.at("frame").get<int>());
  }
  return frames;
}

TEST(TwoHost, ASortieLocalizesThroughAShapedLinkAsOnLoopback) {
  if (geteuid() != 0) {
    GTEST_SKIP() << "needs root (ip netns, veth, tc tbf) to put the vehicle and the cloud in two network "
                    "namespaces; running as uid "
                 << geteuid();
  }
  const std::filesystem::path script = SourceDir() / "deploy" / "two-host.sh";
  ASSERT_TRUE(std::filesystem::exists(script)) << script << " not found (set PERENNIAL_SOURCE_DIR)";
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("perennial-two-host-" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  const std::filesystem::path report_file = dir / "report.json";
  const CommandResult run = RunCommand("PERENNIAL_BIN_DIR=" + ShellQuote(PerennialBin().parent_path().string()) + " " +
                                       ShellQuote(script.string()) + " --out " + ShellQuote(dir.string()) +
                                       " --json " + ShellQuote(report_file.string()));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json report = ReadJson(report_file);
  std::printf("two-host report:\n%s\n", report.dump(1).c_str());

  // Every frame the loopback run localizes is localized across the link.
  const nlohmann::json across = ReadJson(dir / "play.json");
  const nlohmann::json loopback = ReadJson(dir / "localize.json");
  const std::set<int> linked = LocalizedFrames(across), reference = LocalizedFrames(loopback);
  ASSERT_GT(reference.size(), 150u) << "the reference localizes too little of the sortie to compare with";
  for (const int frame : reference) EXPECT_TRUE(linked.contains(frame)) << "frame " << frame << " lost across the link";
  EXPECT_EQ(across.at("false_localized").get<int>(), 0) << "a pose reported localized more than 0.5 m off";

  // At the same RMS within 5 % (the bound: the link may delay answers, never change them).
  const double rms = across.at("rms_gt_m").get<double>(), reference_rms = loopback.at("rms_gt_m").get<double>();
  EXPECT_LE(std::abs(rms - reference_rms), 0.05 * reference_rms) << rms << " m across the link, " << reference_rms
                                                                   << " m on loopback";

  // The traffic did cross the shaped pair: each direction's shaper passed at least the payload
  // of the cache updates (down) and of the requests (up), and so did the veth's counters (read a
  // moment before the shapers', so the two are not compared with each other).
  const nlohmann::json& sortie = report.at("sortie");
  const nlohmann::json& shaped = report.at("shaper_bytes").at("sortie");
  EXPECT_GE(shaped.at("downlink").get<double>(), sortie.at("cache_update_payload_bytes").get<double>());
  EXPECT_GE(shaped.at("uplink").get<double>(), sortie.at("request_payload_bytes").get<double>());
  EXPECT_GE(sortie.at("downlink_bytes").get<double>(), sortie.at("cache_update_payload_bytes").get<double>());
  EXPECT_GE(sortie.at("uplink_bytes").get<double>(), sortie.at("request_payload_bytes").get<double>());
  // Discovery crossed it too, and was measured.
  EXPECT_GT(report.at("discovery").at("downlink_bytes").get<double>(), 0.0);
  EXPECT_GT(report.at("discovery").at("uplink_bytes").get<double>(), 0.0);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace perennial::testing
