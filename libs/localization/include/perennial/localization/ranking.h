#pragma once
// Ranking functions over the candidate set C_k and the stateful Ranker of the localization loop:
// at iteration k it ranks C_k, applies the selection policy Omega (selection.h) and returns S_k;
// the loop then feeds back S_k and the inliers O_k (S_k's landmarks that were matched), which is
// what the appearance-based functions learn from.
//
//   f_0     every candidate scores 0 (with sr = 1.0 Omega selects all of C_k: the reference).
//   f_rand  a uniform draw per landmark and selection, from a seeded generator: deterministic for
//           a seed and a sequence of calls, independent between iterations.
//   f_orig  IROS 2016 eq. 6: f(l) = (1/|Z_l|) sum_{z in Z_l} |V_z|, V the landmarks observed in the
//           last `orig_window` fed-back iterations (a set: a landmark observed twice counts once),
//           V_z those of V whose Z_l holds z. orig_window = 1 is the paper's V = O_{k-1}.
//   f_rank  IV 2018: f(l) = |O_[l]| / |S_[l]| over the last `rank_window` fed-back iterations
//           (counted with repetition: a landmark selected in 3 iterations counts 3 times in S,
//           so the score is the class's observation rate per selection), 0 when |S_[l]| = 0.
//           [l] = {l' : Z_l' = Z_l}, over rich and observation sessions alike (observation_sessions).
//
// What the paper leaves open, decided here:
// - Window. f_rank: 10 iterations (0.8 s at the paper's 12.5 Hz, ~8 m at city speed): long enough
//   to average over a few hundred selections per class, short enough to follow a change of light
//   within a traversal. f_orig: 1 (as published). bench_localization_ranking measures both.
// - First chance (FirstChance). With the formula as written a class that was not selected in the
//   window scores 0, ties with the classes that failed, and is chosen only when the positive
//   classes cannot fill the quota: a class that becomes relevant mid-sortie (say the dusk session
//   while the day classes still half work) is starved. Default kExplorationQuota: a fraction
//   (default 10 %, rounded down) of n is reserved for landmarks of classes with |S_[l]| = 0 in
//   the window, shared equally between those classes (water-filling, so a small class gives its
//   spare share to the others; when there are more such classes than slots the largest go first
//   and the rest get their turn once those were sampled); the rest of S_k is ranked by f_rank.
//   The cost is bounded (at most that fraction of S_k per iteration) and a class that failed is
//   re-tried once it has left the window. kOptimisticPrior instead scores every class
//   (|O| + w p0) / (|S| + w), so unselected classes rank p0; it explores unboundedly (a large
//   unselected class can take all of S_k). kNone is the formula as written.
//   Measured by bench_localization_ranking on a simulated appearance model (sr = 0.2): window 10
//   with a 10 % quota is within 0.01 of the best setting on every sortie; kNone drops the mean
//   r_obs from 0.91 to 0.29 in the afternoon and from 0.72 to 0.29 when the light changes during
//   the sortie; windows of 1 or 100 iterations lose up to 0.29 and 0.09.
// - Ties: broken by a fixed pseudo-random permutation of the landmark ids (seeded hash), then by
//   landmark index. Deterministic, stable across iterations and map versions, and unbiased in
//   space and session (landmark indices follow session and creation order, so "lowest index
//   first" would prefer the oldest session and one end of the route).
#include <cstdint>
#include <deque>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "perennial/localization/selection.h"
#include "perennial/map/map.h"

namespace perennial::localization {

enum class RankingFunction : int32_t { kF0 = 0, kRandom = 1, kOriginal = 2, kRank = 3 };

// "f0", "frand", "forig", "frank" (the CLI's spelling).
std::string_view RankingFunctionName(RankingFunction function);
// Inverse of RankingFunctionName; throws InputError naming `name` and the accepted names.
RankingFunction ParseRankingFunction(std::string_view name);

enum class FirstChance : int32_t { kNone = 0, kExplorationQuota = 1, kOptimisticPrior = 2 };

// "none", "quota", "prior".
std::string_view FirstChanceName(FirstChance policy);
FirstChance ParseFirstChance(std::string_view name);

// The appearance equivalence classes of one Map, computed once (O(sum |Z_l|)) and shared by every
// Ranker on that map. Class ids are dense, numbered in order of their first landmark index.
// Landmarks with equal Z_l share a class exactly (hash of the sorted Z_l, collisions resolved by
// comparing the sets). Holds no reference to the Map after construction.
class AppearanceClasses {
 public:
  // With `observation_sessions` false, Z_l holds the rich sessions only: the ranking of the
  // paper's "without observation sessions", as if the co-observation statistics had not grown.
  explicit AppearanceClasses(const map::Map& map, bool observation_sessions = true);

  size_t num_landmarks() const { return class_of_.size(); }
  size_t num_classes() const { return class_size_.size(); }
  size_t num_sessions() const { return num_sessions_; }
  // Class of a landmark index of the Map; throws InputError when out of range.
  uint32_t ClassOf(uint32_t landmark_index) const;
  std::span<const uint32_t> class_of() const { return class_of_; }
  // Z of the class (sorted session ids), and the dense session indices of those of them that the
  // Map holds (all of them in a map that passes CheckInvariants).
  std::span<const map::SessionId> Sessions(uint32_t class_id) const;
  std::span<const uint32_t> SessionIndices(uint32_t class_id) const;
  // Number of the map's landmarks in the class.
  uint32_t ClassSize(uint32_t class_id) const;
  // Stable id of a landmark index (for tie-breaking that survives map versions).
  int64_t LandmarkIdValue(uint32_t landmark_index) const { return landmark_id_[landmark_index]; }

 private:
  size_t num_sessions_ = 0;
  std::vector<uint32_t> class_of_;
  std::vector<int64_t> landmark_id_;
  std::vector<uint32_t> class_size_;
  // CSR per class.
  std::vector<uint32_t> z_begin_;
  std::vector<map::SessionId> z_ids_;
  std::vector<uint32_t> zi_begin_;
  std::vector<uint32_t> z_indices_;
};

struct RankerOptions {
  RankingFunction function = RankingFunction::kRank;
  SelectionOptions selection;
  // f_rank: fed-back iterations that make up "recent" (>= 1).
  uint32_t rank_window = 10;
  // f_orig: fed-back iterations whose O make up V (>= 1; 1 is the paper's O_{k-1}).
  uint32_t orig_window = 1;
  // f_rank only; see the header comment.
  FirstChance first_chance = FirstChance::kExplorationQuota;
  // kExplorationQuota: share of n reserved for unselected classes, in [0, 1).
  double exploration_fraction = 0.1;
  // kOptimisticPrior: prior observation rate p0 in [0, 1] and its weight w > 0 in selections.
  double prior_score = 1.0;
  double prior_weight = 1.0;
  // Seeds the f_rand draws and the tie-break permutation.
  uint64_t seed = 1;
  // Z_l over rich and observation sessions (the paper's method); false: rich sessions only (its
  // "without observation sessions", AppearanceClasses). Read where the classes are built
  // (LandmarkSelector).
  bool observation_sessions = true;

  bool Check(std::string* why) const;
};

// S_k of one Select call.
struct RankedSelection {
  // S_k, landmark indices: the score-ranked picks best first, then the exploration picks. When
  // n = |C_k| this is C_k in the given order.
  std::vector<uint32_t> selected;
  size_t num_candidates = 0;
  // How many of the last entries of `selected` came from the exploration quota.
  size_t num_exploration = 0;
};

// The ranking state of one vehicle along one sortie. Not thread-safe; one per vehicle. Costs
// O(|C_k| + n log n) per Select and O(|S_k| + |O_k|) (f_orig: O(sum of |Z_l| over O_k)) per
// Feedback; memory O(landmarks + classes + window).
class Ranker {
 public:
  // Throws InputError when `options` is invalid or `classes` is null.
  Ranker(std::shared_ptr<const AppearanceClasses> classes, const RankerOptions& options);
  // Builds the classes of `map` for this ranker alone.
  Ranker(const map::Map& map, const RankerOptions& options);

  const RankerOptions& options() const { return options_; }
  const AppearanceClasses& classes() const { return *classes_; }

  // f(l) for each candidate, in order, as the next Select would rank them (f_rand: the draws of
  // the next Select). Throws InputError on an index outside the map.
  std::vector<double> Score(std::span<const uint32_t> candidates) const;

  // Omega(f, sr, m) over C_k (landmark indices of the map, no duplicates, e.g. from
  // Map::CandidateLandmarkIndices). Throws InputError on an index outside the map.
  RankedSelection Select(std::span<const uint32_t> candidates);

  // Closes iteration k: S_k as sent to the vehicle (normally Select's result) and O_k, the
  // landmarks of S_k matched as inliers. Call it for every iteration that was solved, with an
  // empty O_k when nothing matched (that is evidence against the selected classes); skip it when
  // the iteration produced no attempt at all (no image), so the window counts real evidence.
  // Throws InputError when an index is outside the map, S_k has duplicates, or O_k is not a
  // subset of S_k (without duplicates); the state is then unchanged.
  void Feedback(std::span<const uint32_t> selected, std::span<const uint32_t> observed);

  // Forgets all feedback and draws (a new sortie).
  void Reset();

  // f_rank's window counts of a class (|S_[l]|, |O_[l]| with repetition).
  struct ClassCounts {
    uint64_t selected = 0;
    uint64_t observed = 0;
  };
  ClassCounts WindowCounts(uint32_t class_id) const;
  uint64_t iterations_fed_back() const { return fed_back_; }

 private:
  struct ClassDelta {
    uint32_t class_id;
    uint32_t selected;
    uint32_t observed;
  };

  void CheckIndices(std::span<const uint32_t> indices, const char* what) const;
  void FillKeys(std::span<const uint32_t> candidates, std::vector<ScoredCandidate>* keys) const;
  double ClassScore(uint32_t class_id) const;
  uint32_t TieKey(uint32_t landmark_index) const;
  // Exploration picks of kExplorationQuota; marks them in `picked` (parallel to keys).
  std::vector<uint32_t> Explore(const std::vector<ScoredCandidate>& keys, size_t quota,
                                std::vector<char>* picked);
  uint32_t NextEpoch(std::vector<uint32_t>* stamps, uint32_t* epoch, uint32_t step) const;

  std::shared_ptr<const AppearanceClasses> classes_;
  RankerOptions options_;
  uint64_t tie_seed_ = 0;
  std::vector<uint32_t> tie_key_;  // per landmark: the tie-break permutation
  uint64_t draws_ = 0;             // Select calls, for f_rand
  uint64_t fed_back_ = 0;

  // f_rank window.
  std::deque<std::vector<ClassDelta>> rank_history_;
  std::vector<uint64_t> window_selected_;  // per class
  std::vector<uint64_t> window_observed_;
  // f_orig window: V as a multiset of iterations, a set of landmarks.
  std::deque<std::vector<uint32_t>> orig_history_;
  std::vector<uint32_t> v_refcount_;     // per landmark
  std::vector<uint64_t> v_per_session_;  // |V_z| per session index

  // Scratch, reused between calls (epoch stamps avoid clearing).
  mutable std::vector<uint32_t> class_epoch_;
  mutable std::vector<double> class_score_;
  mutable uint32_t class_epoch_now_ = 0;
  std::vector<uint32_t> landmark_stamp_;
  uint32_t landmark_epoch_ = 0;
  std::vector<uint32_t> class_count_;
  std::vector<uint32_t> class_alloc_;
  std::vector<uint32_t> class_stamp_;
  uint32_t class_stamp_now_ = 0;
};

}  // namespace perennial::localization
