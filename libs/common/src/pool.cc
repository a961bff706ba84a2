#include "perennial/common/pool.h"

namespace perennial {

uint64_t RendezvousWeight(std::string_view member, std::string_view key) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a 64
  const auto mix = [&h](std::string_view text) {
    for (const char c : text) {
      h ^= static_cast<unsigned char>(c);
      h *= 1099511628211ull;
    }
  };
  mix(member);
  mix(std::string_view("\0", 1));
  mix(key);
  // splitmix64's finalizer: FNV alone keeps too much of the last bytes' order.
  h ^= h >> 30;
  h *= 0xbf58476d1ce4e5b9ull;
  h ^= h >> 27;
  h *= 0x94d049bb133111ebull;
  h ^= h >> 31;
  return h;
}

void Pool::Announce(const std::string& peer, bool serving, int64_t now_ns) {
  if (peer == self_) return;
  if (serving) {
    peers_[peer] = now_ns;
  } else {
    peers_.erase(peer);
  }
}

std::vector<std::string> Pool::Live(int64_t now_ns) const {
  std::vector<std::string> live;
  if (self_serving_) live.push_back(self_);
  for (const auto& [peer, seen_ns] : peers_) {
    if (now_ns - seen_ns <= lease_ns_) live.push_back(peer);
  }
  return live;
}

std::string Pool::Owner(std::string_view key, int64_t now_ns) const {
  std::vector<std::string> candidates = Live(now_ns);
  if (candidates.empty()) candidates.push_back(self_);  // nobody serves: this one answers why
  const std::string* best = nullptr;
  uint64_t best_weight = 0;
  for (const std::string& m : candidates) {
    const uint64_t w = RendezvousWeight(m, key);
    if (best == nullptr || w > best_weight || (w == best_weight && m < *best)) {
      best = &m;
      best_weight = w;
    }
  }
  return *best;
}

}  // namespace perennial
