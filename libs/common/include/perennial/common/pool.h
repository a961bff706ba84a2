#pragma once
// A pool of service instances that share keys (vehicles) by rendezvous hashing: each key goes to
// the live member with the highest hash of (member, key). Every member computes the same owner
// from the same membership, with no coordinator, and a member that joins or leaves moves only the
// keys it wins or held (1/N of them), not everyone's.
//
// Membership is what each member announces (its status): a peer is live while its announcements
// keep coming, within `lease_ns` of the last one, and it says it can serve (a selector that holds
// a map). A peer that says it stops, or can no longer serve, leaves at once. The member itself is
// live while it can serve. With no live member at all, every member owns every key: somebody
// still answers, and says why it cannot serve.
//
// DDS-free: a service feeds it what its status reader took, and the clock (the landmark
// selector's `pool` option).
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace perennial {

// The rendezvous weight of `key` for `member` (FNV-1a of both, finalized by splitmix64).
uint64_t RendezvousWeight(std::string_view member, std::string_view key);

class Pool {
 public:
  Pool(std::string self, int64_t lease_ns) : self_(std::move(self)), lease_ns_(lease_ns) {}

  // Whether this member can serve now (it holds what serving needs).
  void SetSelfServing(bool serving) { self_serving_ = serving; }
  // A peer's announcement, taken at `now_ns` (the local clock): `serving` false, or a peer that
  // stops, removes it.
  void Announce(const std::string& peer, bool serving, int64_t now_ns);
  void Leave(const std::string& peer) { peers_.erase(peer); }

  // The member that serves `key` at `now_ns`.
  std::string Owner(std::string_view key, int64_t now_ns) const;
  bool Serves(std::string_view key, int64_t now_ns) const { return Owner(key, now_ns) == self_; }
  // The live members (this one first when it serves), for a status.
  std::vector<std::string> Live(int64_t now_ns) const;

  const std::string& self() const { return self_; }

 private:
  std::string self_;
  int64_t lease_ns_;
  bool self_serving_ = false;
  std::map<std::string, int64_t> peers_;  // serving peers: the local time of their last announcement
};

}  // namespace perennial
