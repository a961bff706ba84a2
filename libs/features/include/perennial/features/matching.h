#pragma once
// Binary descriptor matching: Hamming distance, brute force, and an approximate nearest-neighbour
// index for binary descriptors (FLANN's locality-sensitive hashing with the Hamming distance).
//
// Descriptors are rows of `descriptor_bytes` bytes, back to back, as in msg::CameraFeatures and in
// the map's landmark blobs. Throughout, the "train" side is the indexed set (landmarks) and the
// "query" side the set looked up in it (keypoints of a frame).
//
// Every function throws InputError when a descriptor buffer is not a whole number of rows, or when
// two sides have different descriptor sizes (naming both sizes): a map of 512-bit descriptors
// cannot be matched against 256-bit keypoints.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace perennial::features {

// Number of differing bits between two descriptors of `bytes` bytes.
std::uint32_t HammingDistance(const std::uint8_t* a, const std::uint8_t* b, std::size_t bytes);

struct Match {
  std::uint32_t query = 0;     // row of the query descriptors (keypoint)
  std::uint32_t train = 0;     // row of the train descriptors (landmark)
  std::uint32_t distance = 0;  // Hamming distance in bits
  friend bool operator==(const Match&, const Match&) = default;
};

struct Neighbor {
  static constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  std::uint32_t train = kNone;  // kNone when fewer than k neighbours were found
  std::uint32_t distance = kNone;
};

struct MatchOptions {
  // Lowe's ratio test on distances: keep the best neighbour only when best < ratio * second best.
  // 1 disables it. When the second neighbour is absent (a single train row, or LSH found only one
  // candidate) the test passes.
  double ratio = 0.8;
  // Reject matches farther than this fraction of the descriptor's bits (0.25 of 512 = 128 bits).
  double max_distance_fraction = 0.25;
  // Keep at most one match per train row (the closest; ties to the lower query row), so that no
  // landmark is claimed by two keypoints.
  bool unique_train = true;

  // False, with the reason, when ratio is not in (0, 1] or max_distance_fraction not in (0, 1].
  bool Check(std::string* why) const;
};

// Exact: every query against every train row. Results sorted by query row.
std::vector<Match> MatchBruteForce(std::span<const std::uint8_t> queries,
                                   std::span<const std::uint8_t> train,
                                   std::uint32_t descriptor_bytes, const MatchOptions& options = {});

// The k nearest train rows of every query by exhaustive search: out[q * k + j], closest first.
std::vector<Neighbor> KnnBruteForce(std::span<const std::uint8_t> queries,
                                    std::span<const std::uint8_t> train,
                                    std::uint32_t descriptor_bytes, int k);

// Parameters of the LSH index (FLANN's multi-probe LSH). More tables and probes find more true
// nearest neighbours at more cost; longer keys make buckets smaller (faster, fewer candidates).
// Defaults measured on real ORB+BRISK descriptors at the localization scale (2000 KITTI keypoints
// against 1800 landmarks, bench_features_matching): 8 tables of 12-bit keys without multi-probing
// reproduce 96.5 % of the brute-force matches in 3 ms, 4 times faster than brute force (13 ms);
// multi-probe level 1 reaches 99.6 % but costs 10 ms, level 2 (FLANN's usual ORB setting) 100 % at
// 27 ms, slower than brute force at this size.
struct IndexOptions {
  int tables = 8;
  int key_bits = 12;
  int multi_probe_level = 0;

  // False, with the reason, for tables outside [1, 64], key_bits outside [1, 32] or a probe level
  // outside [0, 4].
  bool Check(std::string* why) const;
};

// An approximate nearest-neighbour index over binary descriptors. It copies the descriptors (the
// caller's buffer may go away). Queries are const and may run from several threads at once.
class DescriptorIndex {
 public:
  // Throws InputError for a buffer that is not a whole number of rows, zero descriptor_bytes, or
  // options that do not Check. An empty buffer makes an empty index (every query finds nothing).
  DescriptorIndex(std::span<const std::uint8_t> descriptors, std::uint32_t descriptor_bytes,
                  const IndexOptions& options = {});
  ~DescriptorIndex();
  DescriptorIndex(DescriptorIndex&&) noexcept;
  DescriptorIndex& operator=(DescriptorIndex&&) noexcept;

  std::size_t size() const;
  std::uint32_t descriptor_bytes() const;

  // The (approximately) k nearest rows of every query: out[q * k + j], closest first, Neighbor
  // with train == kNone where fewer were found.
  std::vector<Neighbor> Knn(std::span<const std::uint8_t> queries, std::uint32_t descriptor_bytes,
                            int k) const;

  // 2-NN search, ratio test, distance bound and uniqueness as in MatchOptions; sorted by query.
  std::vector<Match> FindMatches(std::span<const std::uint8_t> queries,
                                 std::uint32_t descriptor_bytes,
                                 const MatchOptions& options = {}) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The ratio test, distance bound and uniqueness of MatchOptions applied to 2-NN results
// (neighbors[q * 2 + {0, 1}]); what MatchBruteForce and DescriptorIndex::Match share.
std::vector<Match> SelectMatches(std::span<const Neighbor> neighbors,
                                 std::uint32_t descriptor_bytes, const MatchOptions& options);

// Descriptor aliasing as a matcher meets it: of the queries whose nearest train row is within
// options.max_distance_fraction and is their true counterpart (`is_true(query, train)`: the same
// landmark, or a match the geometry confirms), the ones that options.ratio refuses because a
// second train row is nearly as close (best >= ratio * second). Repeated structure (windows of
// a facade, lane dashes, cars of one model) is what puts that second row there; unrelated
// binary descriptors lie half their bits apart.
struct RatioTestAmbiguity {
  std::size_t true_matches = 0;  // queries whose nearest row is within the bound and true
  std::size_t ambiguous = 0;     // of those, refused by the ratio test
  double share() const { return true_matches == 0 ? 0.0 : static_cast<double>(ambiguous) / true_matches; }
  RatioTestAmbiguity& operator+=(const RatioTestAmbiguity& o) {
    true_matches += o.true_matches;
    ambiguous += o.ambiguous;
    return *this;
  }
};
RatioTestAmbiguity MeasureRatioTestAmbiguity(std::span<const std::uint8_t> queries,
                                             std::span<const std::uint8_t> train,
                                             std::uint32_t descriptor_bytes,
                                             const std::function<bool(std::uint32_t, std::uint32_t)>& is_true,
                                             const MatchOptions& options = {});

}  // namespace perennial::features
