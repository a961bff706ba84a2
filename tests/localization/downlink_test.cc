// The downlink's landmark cache (localization/downlink.h): a stream of updates replayed through the
// message conversions gives the vehicle exactly the set the selector meant, and a lost update, a
// late one, a restart of either end and a map version change all recover.
#include "perennial/localization/downlink.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <random>

#include "perennial/common/error.h"
#include "perennial/localization/landmark_selector.h"
#include "perennial/localization/messages.h"
#include "perennial/msg/messages_localization.h"

namespace perennial::localization {
namespace {

constexpr uint32_t kDescriptorBytes = 64;
constexpr int64_t kFrameNs = 80'000'000;  // 12.5 Hz

// A map of `n` landmarks along a line (ids 5000.., random descriptors), of `version`.
map::MapData Landmarks(size_t n, uint64_t seed = 7) {
  std::mt19937_64 rng(seed);
  map::MapData data;
  for (size_t i = 0; i < n; ++i) {
    map::Landmark l;
    l.id = map::LandmarkId(5000 + static_cast<int64_t>(i));
    // Positions that are not exact in float32: the cache must hold the float32 ones.
    l.position_in_map = Eigen::Vector3d(0.1 * static_cast<double>(i) + 1e-9, 3.3, 1.7);
    l.descriptors.resize(kDescriptorBytes);
    for (uint8_t& b : l.descriptors) b = static_cast<uint8_t>(rng());
    l.descriptor_count = 1;
    data.landmarks.push_back(l);
  }
  return data;
}

std::vector<map::LandmarkId> IdsOf(const map::Map& m, const std::vector<uint32_t>& indices) {
  std::vector<map::LandmarkId> ids;
  for (const uint32_t i : indices) ids.push_back(m.landmarks()[i].id);
  std::sort(ids.begin(), ids.end());
  return ids;
}

// A window of `width` landmarks starting at `start`, ranked in a shuffled order.
std::vector<uint32_t> Window(uint32_t start, uint32_t width, std::mt19937_64* rng) {
  std::vector<uint32_t> ranked(width);
  for (uint32_t k = 0; k < width; ++k) ranked[k] = start + k;
  std::shuffle(ranked.begin(), ranked.end(), *rng);
  return ranked;
}

// The vehicle's end of one iteration: the request as sent, the update through its message.
struct Link {
  DownlinkEncoder encoder;
  DownlinkReceiver receiver;
  uint64_t next_request = 1;

  explicit Link(const DownlinkOptions& o, uint32_t vehicle_budget = 0) : encoder(o), receiver(vehicle_budget) {}

  // Encodes `ranked` for the next request; returns the selection as it arrives (not applied).
  Selection Send(const map::Map& m, const std::vector<uint32_t>& ranked, std::vector<uint32_t>* kept,
                 int64_t stamp_ns, const std::vector<uint32_t>* fill = nullptr) {
    SelectionRequest request;
    request.request_id = next_request++;
    receiver.Prepare(&request);
    Selection s;
    s.request_id = request.request_id;
    s.map_version = m.version();
    s.candidates = ranked.size();
    *kept = encoder.Encode(m, request.request_id, request.cache_request_id, stamp_ns, request.downlink_budget, ranked,
                           fill, &s.update);
    // Through the message, as over DDS.
    const msg::LandmarkSelection message = ToMessage(s, "car-1", stamp_ns);
    EXPECT_LE(msg::Encode(message).size(), s.update.CostBytes()) << "the budget's cost is a bound of the payload";
    return FromMessage(message);
  }
};

void ExpectHolds(const map::Map& m, const Selection& received, const std::vector<uint32_t>& kept) {
  ASSERT_TRUE(received.ok()) << received.status;
  ASSERT_EQ(received.landmarks.ids, IdsOf(m, kept));
  for (size_t i = 0; i < received.landmarks.size(); ++i) {
    const map::Landmark& l = m.landmarks()[m.LandmarkIndex(received.landmarks.ids[i])];
    EXPECT_EQ(received.landmarks.positions[i], DownlinkPosition(l.position_in_map));
    EXPECT_TRUE(std::equal(l.descriptors.begin(), l.descriptors.end(),
                           received.landmarks.descriptors.begin() + static_cast<std::ptrdiff_t>(i * kDescriptorBytes)));
  }
}

TEST(Downlink, AReplayedStreamOfUpdatesGivesExactlyTheSetTheSelectorMeant) {
  const map::Map m(Landmarks(3000));
  DownlinkOptions o;
  o.cache_capacity = 600;  // the window drives through 3000 landmarks: evictions happen
  Link link(o);
  std::mt19937_64 rng(3);
  size_t records = 0;
  for (uint32_t k = 0; k < 400; ++k) {
    // A window sliding forward, 200 of its 300 landmarks selected each iteration.
    std::vector<uint32_t> ranked = Window(std::min<uint32_t>(k * 6, 2700), 300, &rng);
    ranked.resize(200);
    std::vector<uint32_t> kept;
    const Selection received = link.receiver.Receive(link.Send(m, ranked, &kept, k * kFrameNs));
    ASSERT_EQ(kept.size(), ranked.size()) << "no budget: nothing is deferred";
    ASSERT_NO_FATAL_FAILURE(ExpectHolds(m, received, kept)) << "iteration " << k;
    ASSERT_LE(link.receiver.cache().size(), o.cache_capacity);
    records += received.update.records.size();
  }
  EXPECT_GT(link.encoder.stats().evicted, 0u);
  // Each landmark of the 2900 the window passes is sent about once, not 200 times a frame.
  EXPECT_LT(records, 2 * 2900u);
  EXPECT_EQ(link.receiver.updates_rejected(), 0u);
}

TEST(Downlink, ALostUpdateIsNeverAppliedAndTheNextOneComesAgainstTheLastAcknowledged) {
  const map::Map m(Landmarks(500));
  Link link(DownlinkOptions{});
  std::mt19937_64 rng(4);
  std::vector<uint32_t> kept;
  ExpectHolds(m, link.receiver.Receive(link.Send(m, Window(0, 100, &rng), &kept, 0)), kept);
  const uint64_t acknowledged = link.receiver.cache().request_id();
  // Lost on the link: the vehicle never sees it.
  const Selection lost = link.Send(m, Window(50, 100, &rng), &kept, kFrameNs);
  ASSERT_FALSE(lost.update.records.empty());
  // The next request still names the first update; its answer carries what the lost one did.
  const Selection next = link.Send(m, Window(60, 100, &rng), &kept, 2 * kFrameNs);
  EXPECT_EQ(next.update.base_request_id, acknowledged);
  const Selection applied = link.receiver.Receive(next);
  ASSERT_NO_FATAL_FAILURE(ExpectHolds(m, applied, kept));
  // The lost update arriving late no longer fits the cache (its request is older than the one
  // applied) and is refused without a change. The pose solver does not even pass it on: it
  // answers no open request.
  LandmarkCache copy = link.receiver.cache();
  EXPECT_THROW(copy.Apply(lost.request_id, lost.update), InputError);
  EXPECT_EQ(copy.request_id(), link.receiver.cache().request_id()) << "a refused update changes nothing";
  EXPECT_EQ(copy.selection(), link.receiver.cache().selection());
}

TEST(Downlink, ALateAnswerUpdatesTheCacheOnlyWhenItFitsTheCacheAsItIs) {
  const map::Map m(Landmarks(500));
  Link link(DownlinkOptions{});
  std::mt19937_64 rng(10);
  std::vector<uint32_t> kept;
  link.receiver.Receive(link.Send(m, Window(0, 100, &rng), &kept, 0));
  // Its frame was solved on the cache meanwhile (the pose solver's fallback): it still fits.
  const Selection late = link.Send(m, Window(40, 100, &rng), &kept, kFrameNs);
  const Selection later = link.Send(m, Window(50, 100, &rng), &kept, 2 * kFrameNs);
  EXPECT_TRUE(link.receiver.Absorb(late));
  EXPECT_EQ(link.receiver.cache().selection(), IdsOf(m, Window(40, 100, &rng)));
  // `later` was made against the cache before `late` was absorbed: refused, nothing changes.
  const LandmarkCache before = link.receiver.cache();
  EXPECT_FALSE(link.receiver.Absorb(later));
  EXPECT_EQ(link.receiver.cache().request_id(), before.request_id());
  EXPECT_EQ(link.receiver.cache().selection(), before.selection());
  // The next request names the absorbed update, and the selector answers against it.
  const Selection next = link.Send(m, Window(60, 100, &rng), &kept, 3 * kFrameNs);
  EXPECT_EQ(next.update.base_request_id, late.request_id);
  ExpectHolds(m, link.receiver.Receive(next), kept);
}

TEST(Downlink, ARestartedVehicleOrSelectorStartsFromAnEmptyCache) {
  const map::Map m(Landmarks(500));
  Link link(DownlinkOptions{});
  std::mt19937_64 rng(5);
  std::vector<uint32_t> kept;
  for (int k = 0; k < 5; ++k) link.receiver.Receive(link.Send(m, Window(10 * k, 100, &rng), &kept, k * kFrameNs));
  // The vehicle restarts: it asks with 0, and gets every record of its selection.
  link.receiver.Clear();
  Selection s = link.Send(m, Window(60, 100, &rng), &kept, 5 * kFrameNs);
  EXPECT_EQ(s.update.base_request_id, 0u);
  EXPECT_EQ(s.update.records.size(), kept.size());
  ExpectHolds(m, link.receiver.Receive(s), kept);
  EXPECT_EQ(link.encoder.stats().resets, 0u) << "the vehicle asked for it";
  // The selector restarts (a fresh encoder) while the vehicle holds a cache it does not know.
  link.encoder = DownlinkEncoder(DownlinkOptions{});
  s = link.Send(m, Window(70, 100, &rng), &kept, 6 * kFrameNs);
  EXPECT_EQ(s.update.base_request_id, 0u);
  EXPECT_EQ(link.encoder.stats().resets, 1u);
  ExpectHolds(m, link.receiver.Receive(s), kept);
  // A tracker made anew (request ids from 1 again) beside a kept cache: the cache cannot be
  // named by a request older than its updates, and starts again empty.
  SelectionRequest restarted;
  restarted.request_id = 1;
  link.receiver.Prepare(&restarted);
  EXPECT_EQ(restarted.cache_request_id, 0u);
  EXPECT_EQ(link.receiver.cache().size(), 0u);
}

TEST(Downlink, AMapVersionChangeInvalidatesExactlyWhatChanged) {
  map::MapData data = Landmarks(400);
  const map::Map v1(data, 1);
  Link link(DownlinkOptions{});
  std::vector<uint32_t> all(300);
  for (uint32_t i = 0; i < all.size(); ++i) all[i] = i;
  std::vector<uint32_t> kept;
  link.receiver.Receive(link.Send(v1, all, &kept, 0));
  ASSERT_EQ(link.receiver.cache().size(), 300u);
  // Version 2: landmark 5010 moved, 5020 got another descriptor, 5030 and 5031 were summarized
  // away (the indices after them shift by two), the rest is unchanged.
  data.landmarks[10].position_in_map.x() += 0.25;
  data.landmarks[20].descriptors[0] ^= 0xff;
  data.landmarks.erase(data.landmarks.begin() + 30, data.landmarks.begin() + 32);
  const map::Map v2(data, 2);
  std::vector<uint32_t> same(298);
  for (uint32_t i = 0; i < same.size(); ++i) same[i] = i;
  const Selection s = link.Send(v2, same, &kept, kFrameNs);
  EXPECT_EQ(s.update.evicted, (std::vector<map::LandmarkId>{map::LandmarkId(5030), map::LandmarkId(5031)}));
  EXPECT_EQ(s.update.records.ids, (std::vector<map::LandmarkId>{map::LandmarkId(5010), map::LandmarkId(5020)}));
  EXPECT_EQ(s.update.removed, (std::vector<map::LandmarkId>{map::LandmarkId(5030), map::LandmarkId(5031)}));
  EXPECT_TRUE(s.update.added.empty());
  ExpectHolds(v2, link.receiver.Receive(s), kept);
}

TEST(Downlink, TheBudgetIsKeptByDeferringTheLowestRankedRecords) {
  const map::Map m(Landmarks(6000));
  DownlinkOptions o;
  o.budget_bytes_per_s = 20'000;
  o.burst_s = 1.0;
  Link link(o, /*vehicle_budget=*/25'000);  // the lower of the two is kept
  std::mt19937_64 rng(6);
  std::vector<uint32_t> kept;
  size_t bytes = 0, deferred = 0;
  const int iterations = 250;  // 20 s at 12.5 Hz
  for (int k = 0; k < iterations; ++k) {
    // 10 new landmarks a frame enter a 400-landmark window.
    const std::vector<uint32_t> ranked = Window(10u * k, 400, &rng);
    const Selection received = link.receiver.Receive(link.Send(m, ranked, &kept, k * kFrameNs));
    ASSERT_NO_FATAL_FAILURE(ExpectHolds(m, received, kept));
    // Best ranked first: once one record was deferred, no lower-ranked record was sent.
    const std::vector<map::LandmarkId>& sent = received.update.records.ids;
    const std::vector<map::LandmarkId> held = IdsOf(m, kept);
    bool deferred_one = false;
    for (const uint32_t i : ranked) {
      const map::LandmarkId id = m.landmarks()[i].id;
      if (!std::binary_search(held.begin(), held.end(), id)) deferred_one = true;
      if (std::binary_search(sent.begin(), sent.end(), id)) {
        ASSERT_FALSE(deferred_one) << "iteration " << k;
      }
    }
    bytes += received.update.CostBytes();
    deferred += received.update.deferred;
    // Never over the bucket: what was sent up to now fits in the budget's rate plus the burst.
    const double allowed = o.budget_bytes_per_s * (o.burst_s + k * kFrameNs * 1e-9);
    ASSERT_LE(static_cast<double>(bytes), allowed) << "iteration " << k;
  }
  EXPECT_DOUBLE_EQ(link.encoder.budget_bytes_per_s(), 20'000.0);
  // 20 kB/s is 1600 B a frame at 12.5 Hz: after the 160-byte header about 18 records of 79 B
  // (64-byte descriptor, 3 floats, ~3 bytes of id). The first frame can spend the 1 s burst (~250
  // records) of the 400 it wants; then 10 enter a frame and ~8 deferred ones catch up.
  EXPECT_GT(deferred, 0u);
  EXPECT_EQ(link.encoder.stats().over_budget, 0u);
  EXPECT_EQ(kept.size(), 400u) << "the deferred records came later";
}

TEST(Downlink, DeferredPlacesGoToCandidatesTheVehicleHolds) {
  const map::Map m(Landmarks(1000));
  Link link(DownlinkOptions{});
  std::vector<uint32_t> kept;
  // C_k: the same 600 landmarks throughout; S_k: the 300 a per-landmark score ranks first.
  std::vector<uint32_t> candidates(600);
  for (uint32_t i = 0; i < candidates.size(); ++i) candidates[i] = i;
  const auto ranking = [&](uint32_t multiplier) {
    std::vector<uint32_t> c = candidates;
    const auto score = [&](uint32_t i) { return (i * multiplier) % 1009u; };
    std::stable_sort(c.begin(), c.end(), [&](uint32_t a, uint32_t b) { return score(a) < score(b); });
    c.resize(300);
    return c;
  };
  // No budget: the vehicle comes to hold the first ranking's 300.
  const std::vector<uint32_t> first = ranking(2654435761u);
  for (uint32_t k = 0; k < 5; ++k) link.receiver.Receive(link.Send(m, first, &kept, k * kFrameNs, &candidates));
  ASSERT_EQ(link.receiver.cache().size(), 300u);
  // Then 10 kB/s (~9 records a frame) and a ranking that prefers other landmarks: what the
  // budget defers, landmarks the vehicle holds replace, so S_k keeps its size, and the records
  // of the new ranking come in over the following frames.
  link.receiver.set_budget_bytes_per_s(10'000);
  const std::vector<uint32_t> second = ranking(40503u);
  size_t filled = 0;
  for (uint32_t k = 5; k < 100; ++k) {
    const uint64_t filled_before = link.encoder.stats().filled;
    const Selection received = link.receiver.Receive(link.Send(m, second, &kept, k * kFrameNs, &candidates));
    ASSERT_NO_FATAL_FAILURE(ExpectHolds(m, received, kept));
    const CacheUpdate& u = received.update;  // as the vehicle got it (the fill count stays behind)
    const size_t now_filled = link.encoder.stats().filled - filled_before;
    ASSERT_LE(now_filled, u.deferred);
    // Fillers are candidates outside the ranked part, and cached: no record is sent for them.
    for (auto it = kept.end() - static_cast<std::ptrdiff_t>(now_filled); it != kept.end(); ++it) {
      EXPECT_EQ(std::find(second.begin(), second.end(), *it), second.end());
      EXPECT_FALSE(std::binary_search(u.records.ids.begin(), u.records.ids.end(), m.landmarks()[*it].id));
    }
    EXPECT_EQ(kept.size(), second.size()) << "iteration " << k;
    filled += now_filled;
  }
  EXPECT_GT(filled, 0u);
  EXPECT_EQ(link.encoder.stats().over_budget, 0u);
  // By the end the second ranking's records have all come: nothing is deferred any more.
  EXPECT_EQ(IdsOf(m, kept), IdsOf(m, second));
}

TEST(Downlink, TheCacheRefusesAnUpdateThatDoesNotFitAndStaysAsItWas) {
  const map::Map m(Landmarks(100));
  Link link(DownlinkOptions{});
  std::mt19937_64 rng(8);
  std::vector<uint32_t> kept;
  link.receiver.Receive(link.Send(m, Window(0, 50, &rng), &kept, 0));
  const LandmarkCache before = link.receiver.cache();
  const Selection good = link.Send(m, Window(10, 50, &rng), &kept, kFrameNs);
  const auto refused = [&](CacheUpdate u) {
    LandmarkCache c = before;
    EXPECT_THROW(c.Apply(good.request_id, u), InputError);
    EXPECT_EQ(c.request_id(), before.request_id());
    EXPECT_EQ(c.selection(), before.selection());
    EXPECT_EQ(c.size(), before.size());
  };
  CacheUpdate u = good.update;
  u.base_request_id += 1;
  refused(u);
  u = good.update;
  u.evicted.push_back(map::LandmarkId(5099));  // never cached
  refused(u);
  u = good.update;
  u.selected += 1;
  refused(u);
  u = good.update;
  ASSERT_FALSE(u.added.empty());
  u.removed.push_back(u.added.front());  // removes one the base does not hold
  std::sort(u.removed.begin(), u.removed.end());
  refused(u);
  u = good.update;
  u.records = {};  // selects landmarks it never sent
  refused(u);
  // The good one applies.
  LandmarkCache c = before;
  c.Apply(good.request_id, good.update);
  EXPECT_EQ(c.selection(), IdsOf(m, kept));
}

// The selector's shared record hashes (RecordHashes, one per map version) are the records' own:
// two encoders fed the same requests, one with them and one hashing every record, send the same
// updates, also across a map version that moves and changes records.
TEST(Downlink, SharedRecordHashesGiveTheUpdatesOfHashingEachRecord) {
  map::MapData data = Landmarks(2000);
  auto m = std::make_unique<map::Map>(data, 1);
  auto hashes = std::make_unique<RecordHashes>(*m);
  for (uint32_t i = 0; i < 2000; ++i) {
    const map::Landmark& l = m->landmarks()[i];
    ASSERT_EQ(hashes->Of(i), RecordHash(DownlinkPosition(l.position_in_map), l.descriptors)) << i;
  }
  DownlinkOptions o;
  o.cache_capacity = 500;
  DownlinkEncoder shared(o), own(o);
  std::mt19937_64 rng(11);
  for (uint32_t k = 0; k < 200; ++k) {
    if (k == 100) {  // a new version: every tenth landmark moved, every seventh its descriptor changed
      for (size_t i = 0; i < data.landmarks.size(); i += 10) data.landmarks[i].position_in_map.x() += 0.05;
      for (size_t i = 0; i < data.landmarks.size(); i += 7) data.landmarks[i].descriptors[0] ^= 0xff;
      m = std::make_unique<map::Map>(data, 2);
      hashes = std::make_unique<RecordHashes>(*m);
    }
    std::vector<uint32_t> ranked = Window(std::min<uint32_t>(k * 8, 1700), 300, &rng);
    ranked.resize(200);
    CacheUpdate a, b;
    // Each acknowledges its previous answer, as a vehicle that applied it would.
    const std::vector<uint32_t> kept_a = shared.Encode(*m, k + 1, k, k * kFrameNs, 0, ranked, nullptr, &a, hashes.get());
    const std::vector<uint32_t> kept_b = own.Encode(*m, k + 1, k, k * kFrameNs, 0, ranked, nullptr, &b);
    ASSERT_EQ(kept_a, kept_b) << "iteration " << k;
    ASSERT_EQ(a.records.ids, b.records.ids) << "iteration " << k;
    ASSERT_EQ(a.evicted, b.evicted) << "iteration " << k;
    ASSERT_EQ(a.added, b.added) << "iteration " << k;
    ASSERT_EQ(a.removed, b.removed) << "iteration " << k;
    if (k == 100) {
      EXPECT_GT(a.records.size(), 20u) << "the changed records are sent again";
    }
  }
}

}  // namespace
}  // namespace perennial::localization
