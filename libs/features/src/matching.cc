#include "perennial/features/matching.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/flann.hpp>
#include <opencv2/flann/lsh_index.h>

#include "hamming_kernel.h"
#include "perennial/common/error.h"

namespace perennial::features {

std::uint32_t HammingDistance(const std::uint8_t* a, const std::uint8_t* b, std::size_t bytes) {
  return internal::Hamming(a, b, bytes);
}

bool MatchOptions::Check(std::string* why) const {
  if (!(ratio > 0.0 && ratio <= 1.0)) {
    if (why != nullptr) *why = "MatchOptions: ratio must be in (0, 1]";
    return false;
  }
  if (!(max_distance_fraction > 0.0 && max_distance_fraction <= 1.0)) {
    if (why != nullptr) *why = "MatchOptions: max_distance_fraction must be in (0, 1]";
    return false;
  }
  return true;
}

bool IndexOptions::Check(std::string* why) const {
  auto fail = [why](const char* reason) {
    if (why != nullptr) *why = std::string("IndexOptions: ") + reason;
    return false;
  };
  if (tables < 1 || tables > 64) return fail("tables must be in [1, 64]");
  if (key_bits < 1 || key_bits > 32) return fail("key_bits must be in [1, 32]");
  if (multi_probe_level < 0 || multi_probe_level > 4) {
    return fail("multi_probe_level must be in [0, 4]");
  }
  return true;
}

namespace internal {

std::size_t RowCount(std::span<const std::uint8_t> descriptors, std::uint32_t descriptor_bytes,
                     const char* what) {
  if (descriptor_bytes == 0) {
    throw InputError(std::string(what) + ": descriptor size is 0 bytes");
  }
  if (descriptors.size() % descriptor_bytes != 0) {
    throw InputError(std::string(what) + ": " + std::to_string(descriptors.size()) +
                     " bytes is not a whole number of " + std::to_string(descriptor_bytes) +
                     "-byte descriptors");
  }
  return descriptors.size() / descriptor_bytes;
}

void RequireSameSize(std::uint32_t expected, std::uint32_t got, const char* what) {
  if (expected != got) {
    throw InputError(std::string(what) + ": descriptors of " + std::to_string(got) +
                     " bytes cannot be matched against descriptors of " +
                     std::to_string(expected) + " bytes");
  }
}

}  // namespace internal

std::vector<Neighbor> KnnBruteForce(std::span<const std::uint8_t> queries,
                                    std::span<const std::uint8_t> train,
                                    std::uint32_t descriptor_bytes, int k) {
  const std::size_t nq = internal::RowCount(queries, descriptor_bytes, "KnnBruteForce queries");
  const std::size_t nt = internal::RowCount(train, descriptor_bytes, "KnnBruteForce train");
  if (k < 1) throw InputError("KnnBruteForce: k must be at least 1");
  std::vector<Neighbor> out(nq * static_cast<std::size_t>(k));
  internal::KnnRows(queries.data(), nq, train.data(), nt, descriptor_bytes, k, out.data());
  return out;
}

std::vector<Match> SelectMatches(std::span<const Neighbor> neighbors,
                                 std::uint32_t descriptor_bytes, const MatchOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError(why);
  if (neighbors.size() % 2 != 0) {
    throw InputError("SelectMatches: expects 2 neighbours per query, got an odd count");
  }
  const auto max_distance = static_cast<std::uint32_t>(
      std::floor(options.max_distance_fraction * 8.0 * descriptor_bytes));
  std::vector<Match> matches;
  const std::size_t nq = neighbors.size() / 2;
  for (std::size_t q = 0; q < nq; ++q) {
    const Neighbor& best = neighbors[2 * q];
    const Neighbor& second = neighbors[2 * q + 1];
    if (best.train == Neighbor::kNone || best.distance > max_distance) continue;
    if (options.ratio < 1.0 && second.train != Neighbor::kNone &&
        !(best.distance < options.ratio * second.distance)) {
      continue;
    }
    matches.push_back({static_cast<std::uint32_t>(q), best.train, best.distance});
  }
  if (options.unique_train && !matches.empty()) {
    // Closest first, ties to the lower query row; then the first of each train row wins.
    std::vector<Match> by_train = matches;
    std::sort(by_train.begin(), by_train.end(), [](const Match& a, const Match& b) {
      if (a.train != b.train) return a.train < b.train;
      if (a.distance != b.distance) return a.distance < b.distance;
      return a.query < b.query;
    });
    matches.clear();
    for (std::size_t i = 0; i < by_train.size(); ++i) {
      if (i == 0 || by_train[i].train != by_train[i - 1].train) matches.push_back(by_train[i]);
    }
    std::sort(matches.begin(), matches.end(),
              [](const Match& a, const Match& b) { return a.query < b.query; });
  }
  return matches;
}

std::vector<Match> MatchBruteForce(std::span<const std::uint8_t> queries,
                                   std::span<const std::uint8_t> train,
                                   std::uint32_t descriptor_bytes, const MatchOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError(why);
  return SelectMatches(KnnBruteForce(queries, train, descriptor_bytes, 2), descriptor_bytes,
                       options);
}

RatioTestAmbiguity MeasureRatioTestAmbiguity(std::span<const std::uint8_t> queries,
                                             std::span<const std::uint8_t> train,
                                             std::uint32_t descriptor_bytes,
                                             const std::function<bool(std::uint32_t, std::uint32_t)>& is_true,
                                             const MatchOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError(why);
  const auto max_distance = static_cast<std::uint32_t>(std::floor(options.max_distance_fraction * 8.0 * descriptor_bytes));
  const std::vector<Neighbor> neighbors = KnnBruteForce(queries, train, descriptor_bytes, 2);
  RatioTestAmbiguity out;
  for (std::size_t q = 0; q < neighbors.size() / 2; ++q) {
    const Neighbor& best = neighbors[2 * q];
    const Neighbor& second = neighbors[2 * q + 1];
    if (best.train == Neighbor::kNone || best.distance > max_distance) continue;
    if (!is_true(static_cast<std::uint32_t>(q), best.train)) continue;
    ++out.true_matches;
    if (second.train != Neighbor::kNone && !(best.distance < options.ratio * second.distance)) ++out.ambiguous;
  }
  return out;
}

// ---- DescriptorIndex ---------------------------------------------------------------------------

namespace {

using LshIndex = cvflann::LshIndex<cvflann::Hamming<unsigned char>>;

// FLANN's LSH reads descriptors as whole machine words, so rows are stored padded with zero bytes
// to a multiple of 8 (which changes no Hamming distance) in 8-byte-aligned storage.
constexpr std::size_t kWord = sizeof(std::uint64_t);
std::size_t PaddedBytes(std::uint32_t descriptor_bytes) {
  return (descriptor_bytes + kWord - 1) / kWord * kWord;
}

std::vector<std::uint64_t> PadRows(std::span<const std::uint8_t> rows, std::size_t count,
                                   std::uint32_t bytes) {
  const std::size_t padded = PaddedBytes(bytes);
  std::vector<std::uint64_t> out(count * padded / kWord, 0);
  auto* dst = reinterpret_cast<std::uint8_t*>(out.data());
  for (std::size_t i = 0; i < count; ++i) {
    std::memcpy(dst + i * padded, rows.data() + i * bytes, bytes);
  }
  return out;
}

// FLANN draws its hash functions from OpenCV's thread-local generator; a fixed seed, restored
// afterwards, makes an index (and so its results) the same on every run.
constexpr std::uint64_t kHashSeed = 0x5eed'1a4e'2018'0001ULL;

}  // namespace

struct DescriptorIndex::Impl {
  std::uint32_t bytes = 0;
  std::size_t count = 0;
  std::vector<std::uint64_t> data;
  std::unique_ptr<LshIndex> index;
};

DescriptorIndex::DescriptorIndex(std::span<const std::uint8_t> descriptors,
                                 std::uint32_t descriptor_bytes, const IndexOptions& options)
    : impl_(new Impl) {
  std::string why;
  if (!options.Check(&why)) throw InputError(why);
  impl_->bytes = descriptor_bytes;
  impl_->count = internal::RowCount(descriptors, descriptor_bytes, "DescriptorIndex");
  if (impl_->count == 0) return;
  impl_->data = PadRows(descriptors, impl_->count, descriptor_bytes);
  const cvflann::Matrix<unsigned char> matrix(reinterpret_cast<unsigned char*>(impl_->data.data()),
                                              impl_->count, PaddedBytes(descriptor_bytes));
  cv::RNG& rng = cv::theRNG();
  const std::uint64_t saved_state = rng.state;
  rng.state = kHashSeed;
  try {
    impl_->index = std::make_unique<LshIndex>(
        matrix, cvflann::LshIndexParams(options.tables, options.key_bits,
                                        options.multi_probe_level));
    impl_->index->buildIndex();
  } catch (const cv::Exception& e) {
    rng.state = saved_state;
    throw InvariantError(std::string("DescriptorIndex: FLANN failed to build the index: ") +
                         e.what());
  }
  rng.state = saved_state;
}

DescriptorIndex::~DescriptorIndex() = default;
DescriptorIndex::DescriptorIndex(DescriptorIndex&&) noexcept = default;
DescriptorIndex& DescriptorIndex::operator=(DescriptorIndex&&) noexcept = default;

std::size_t DescriptorIndex::size() const { return impl_->count; }
std::uint32_t DescriptorIndex::descriptor_bytes() const { return impl_->bytes; }

std::vector<Neighbor> DescriptorIndex::Knn(std::span<const std::uint8_t> queries,
                                           std::uint32_t descriptor_bytes, int k) const {
  internal::RequireSameSize(impl_->bytes, descriptor_bytes, "DescriptorIndex");
  const std::size_t nq = internal::RowCount(queries, descriptor_bytes, "DescriptorIndex queries");
  if (k < 1) throw InputError("DescriptorIndex::Knn: k must be at least 1");
  std::vector<Neighbor> out(nq * static_cast<std::size_t>(k));
  if (nq == 0 || impl_->count == 0) return out;
  std::vector<std::uint64_t> padded = PadRows(queries, nq, descriptor_bytes);
  const cvflann::Matrix<unsigned char> query_matrix(reinterpret_cast<unsigned char*>(padded.data()),
                                                    nq, PaddedBytes(descriptor_bytes));
  std::vector<int> indices(nq * static_cast<std::size_t>(k), -1);
  std::vector<int> distances(nq * static_cast<std::size_t>(k), -1);
  cvflann::Matrix<int> index_matrix(indices.data(), nq, static_cast<std::size_t>(k));
  cvflann::Matrix<int> distance_matrix(distances.data(), nq, static_cast<std::size_t>(k));
  impl_->index->knnSearch(query_matrix, index_matrix, distance_matrix, k,
                          cvflann::SearchParams());
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (indices[i] < 0 || static_cast<std::size_t>(indices[i]) >= impl_->count) continue;
    out[i].train = static_cast<std::uint32_t>(indices[i]);
    out[i].distance = static_cast<std::uint32_t>(distances[i]);
  }
  return out;
}

std::vector<Match> DescriptorIndex::FindMatches(std::span<const std::uint8_t> queries,
                                          std::uint32_t descriptor_bytes,
                                          const MatchOptions& options) const {
  std::string why;
  if (!options.Check(&why)) throw InputError(why);
  return SelectMatches(Knn(queries, descriptor_bytes, 2), descriptor_bytes, options);
}

}  // namespace perennial::features
