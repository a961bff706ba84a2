// Pool: members that share keys by rendezvous hashing agree on one owner per key with no
// coordinator, and a member that joins or leaves moves only the keys it wins or held.
#include "perennial/common/pool.h"

#include <gtest/gtest.h>

#include <map>
#include <string>
#include <vector>

namespace perennial {
namespace {

constexpr int64_t kLease = 3'000'000'000;  // 3 s

std::vector<std::string> Keys(int n) {
  std::vector<std::string> keys;
  for (int i = 0; i < n; ++i) keys.push_back("car-" + std::to_string(i));
  return keys;
}

// Members that all heard each other at t = 0.
std::vector<Pool> Members(const std::vector<std::string>& names) {
  std::vector<Pool> pools;
  for (const std::string& n : names) {
    pools.emplace_back(n, kLease);
    pools.back().SetSelfServing(true);
    for (const std::string& peer : names) pools.back().Announce(peer, true, 0);
  }
  return pools;
}

TEST(Pool, EveryMemberNamesTheSameSingleOwnerOfEachKey) {
  const std::vector<Pool> pools = Members({"selector-a", "selector-b", "selector-c"});
  std::map<std::string, int> owned;
  for (const std::string& key : Keys(3000)) {
    const std::string owner = pools[0].Owner(key, 1);
    int serving = 0;
    for (const Pool& p : pools) {
      EXPECT_EQ(p.Owner(key, 1), owner) << key;
      serving += p.Serves(key, 1) ? 1 : 0;
    }
    EXPECT_EQ(serving, 1) << key;
    ++owned[owner];
  }
  // About a third each: the binomial spread of 3000 keys at 1/3 is 26 keys; 200 is ~8 of it.
  for (const auto& [member, n] : owned) EXPECT_NEAR(n, 1000, 200) << member;
}

TEST(Pool, AMemberThatLeavesMovesOnlyItsOwnKeys) {
  std::vector<Pool> pools = Members({"selector-a", "selector-b", "selector-c"});
  const std::vector<std::string> keys = Keys(1000);
  std::map<std::string, std::string> before;
  for (const std::string& key : keys) before[key] = pools[0].Owner(key, 1);
  pools[0].Leave("selector-c");
  size_t moved = 0;
  for (const std::string& key : keys) {
    const std::string after = pools[0].Owner(key, 1);
    if (before[key] == "selector-c") {
      EXPECT_NE(after, "selector-c");
      ++moved;
    } else {
      EXPECT_EQ(after, before[key]) << key << " moved though its owner stayed";
    }
  }
  EXPECT_GT(moved, 0u);
}

TEST(Pool, APeerIsDroppedWhenItsLeaseRunsOutOrItStopsServing) {
  Pool a("selector-a", kLease);
  a.SetSelfServing(true);
  a.Announce("selector-b", true, 0);
  EXPECT_EQ(a.Live(kLease).size(), 2u);       // within the lease
  EXPECT_EQ(a.Live(kLease + 1).size(), 1u);   // its announcements stopped (it died)
  a.Announce("selector-b", true, 10 * kLease);
  EXPECT_EQ(a.Live(10 * kLease).size(), 2u);  // it came back
  a.Announce("selector-b", false, 10 * kLease + 1);
  EXPECT_EQ(a.Live(10 * kLease + 1), std::vector<std::string>{"selector-a"});  // no map: out at once
  for (const std::string& key : Keys(50)) EXPECT_TRUE(a.Serves(key, 10 * kLease + 1));
}

TEST(Pool, AMemberThatCannotServeLeavesItsKeysToThoseThatCan) {
  Pool a("selector-a", kLease);
  a.Announce("selector-b", true, 0);
  for (const std::string& key : Keys(50)) EXPECT_EQ(a.Owner(key, 1), "selector-b");
  // Nobody can serve: the member answers all (and says why it cannot).
  a.Leave("selector-b");
  for (const std::string& key : Keys(50)) EXPECT_TRUE(a.Serves(key, 1));
  EXPECT_TRUE(a.Live(1).empty());
}

TEST(Pool, WeightsDependOnBothMemberAndKey) {
  EXPECT_EQ(RendezvousWeight("a", "car-1"), RendezvousWeight("a", "car-1"));
  EXPECT_NE(RendezvousWeight("a", "car-1"), RendezvousWeight("b", "car-1"));
  EXPECT_NE(RendezvousWeight("a", "car-1"), RendezvousWeight("a", "car-2"));
  EXPECT_NE(RendezvousWeight("ab", "c"), RendezvousWeight("a", "bc"));  // the separator counts
}

}  // namespace
}  // namespace perennial
