#include "perennial/localization/ranking.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <unordered_map>
#include <utility>

#include "perennial/common/error.h"

namespace perennial::localization {
namespace {

constexpr uint32_t kNone = std::numeric_limits<uint32_t>::max();

uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

uint64_t HashSessions(std::span<const map::SessionId> z) {
  uint64_t h = SplitMix64(z.size());
  for (const map::SessionId s : z) h = SplitMix64(h ^ static_cast<uint64_t>(s.value()));
  return h;
}

}  // namespace

std::string_view RankingFunctionName(RankingFunction function) {
  switch (function) {
    case RankingFunction::kF0:
      return "f0";
    case RankingFunction::kRandom:
      return "frand";
    case RankingFunction::kOriginal:
      return "forig";
    case RankingFunction::kRank:
      return "frank";
  }
  return "unknown";
}

RankingFunction ParseRankingFunction(std::string_view name) {
  for (const RankingFunction f : {RankingFunction::kF0, RankingFunction::kRandom,
                                  RankingFunction::kOriginal, RankingFunction::kRank}) {
    if (name == RankingFunctionName(f)) return f;
  }
  throw InputError("unknown ranking function '" + std::string(name) +
                   "' (expected f0, frand, forig or frank)");
}

std::string_view FirstChanceName(FirstChance policy) {
  switch (policy) {
    case FirstChance::kNone:
      return "none";
    case FirstChance::kExplorationQuota:
      return "quota";
    case FirstChance::kOptimisticPrior:
      return "prior";
  }
  return "unknown";
}

FirstChance ParseFirstChance(std::string_view name) {
  for (const FirstChance p :
       {FirstChance::kNone, FirstChance::kExplorationQuota, FirstChance::kOptimisticPrior}) {
    if (name == FirstChanceName(p)) return p;
  }
  throw InputError("unknown first-chance policy '" + std::string(name) +
                   "' (expected none, quota or prior)");
}

// ---- AppearanceClasses -------------------------------------------------------------------------

AppearanceClasses::AppearanceClasses(const map::Map& map, bool observation_sessions) {
  const size_t n = map.landmarks().size();
  num_sessions_ = map.sessions().size();
  class_of_.resize(n);
  landmark_id_.resize(n);
  z_begin_.push_back(0);
  zi_begin_.push_back(0);
  std::unordered_map<uint64_t, uint32_t> head;  // hash -> newest class with that hash
  std::vector<uint32_t> next;                   // older class with the same hash
  std::vector<map::SessionId> rich;             // Z_l without the observation sessions
  auto is_rich = [&map](map::SessionId s) {
    const uint32_t index = map.SessionIndex(s);
    return index != map::Map::kNoIndex && map.sessions()[index].kind == map::SessionKind::kRich;
  };
  for (uint32_t l = 0; l < n; ++l) {
    landmark_id_[l] = map.landmarks()[l].id.value();
    std::span<const map::SessionId> z = map.SessionsObserving(l);
    if (!observation_sessions) {
      rich.clear();
      std::copy_if(z.begin(), z.end(), std::back_inserter(rich), is_rich);
      z = rich;
    }
    auto [it, inserted] = head.try_emplace(HashSessions(z), kNone);
    uint32_t found = kNone;
    for (uint32_t c = it->second; c != kNone; c = next[c]) {
      const std::span<const map::SessionId> zc = Sessions(c);
      if (std::equal(zc.begin(), zc.end(), z.begin(), z.end())) {
        found = c;
        break;
      }
    }
    if (found == kNone) {
      found = static_cast<uint32_t>(class_size_.size());
      next.push_back(it->second);
      it->second = found;
      class_size_.push_back(0);
      for (const map::SessionId s : z) {
        z_ids_.push_back(s);
        const uint32_t index = map.SessionIndex(s);
        if (index != map::Map::kNoIndex) z_indices_.push_back(index);
      }
      z_begin_.push_back(static_cast<uint32_t>(z_ids_.size()));
      zi_begin_.push_back(static_cast<uint32_t>(z_indices_.size()));
    }
    class_of_[l] = found;
    ++class_size_[found];
  }
}

uint32_t AppearanceClasses::ClassOf(uint32_t landmark_index) const {
  if (landmark_index >= class_of_.size()) {
    throw InputError("landmark index " + std::to_string(landmark_index) + " is outside the map (" +
                     std::to_string(class_of_.size()) + " landmarks)");
  }
  return class_of_[landmark_index];
}

std::span<const map::SessionId> AppearanceClasses::Sessions(uint32_t class_id) const {
  Check(class_id + 1 < z_begin_.size(), "appearance class id out of range");
  return {z_ids_.data() + z_begin_[class_id], z_ids_.data() + z_begin_[class_id + 1]};
}

std::span<const uint32_t> AppearanceClasses::SessionIndices(uint32_t class_id) const {
  Check(class_id + 1 < zi_begin_.size(), "appearance class id out of range");
  return {z_indices_.data() + zi_begin_[class_id], z_indices_.data() + zi_begin_[class_id + 1]};
}

uint32_t AppearanceClasses::ClassSize(uint32_t class_id) const {
  Check(class_id < class_size_.size(), "appearance class id out of range");
  return class_size_[class_id];
}

// ---- RankerOptions -----------------------------------------------------------------------------

bool RankerOptions::Check(std::string* why) const {
  const auto fail = [why](const std::string& message) {
    if (why != nullptr) *why = message;
    return false;
  };
  std::string selection_why;
  if (!selection.Check(&selection_why)) return fail(selection_why);
  if (rank_window == 0) return fail("rank_window must be at least 1 iteration");
  if (orig_window == 0) return fail("orig_window must be at least 1 iteration");
  if (!(exploration_fraction >= 0.0 && exploration_fraction < 1.0)) {
    return fail("exploration_fraction must be in [0, 1), got " +
                std::to_string(exploration_fraction));
  }
  if (!(prior_score >= 0.0 && prior_score <= 1.0)) {
    return fail("prior_score must be in [0, 1], got " + std::to_string(prior_score));
  }
  if (!(prior_weight > 0.0 && std::isfinite(prior_weight))) {
    return fail("prior_weight must be positive and finite, got " + std::to_string(prior_weight));
  }
  return true;
}

// ---- Ranker ------------------------------------------------------------------------------------

Ranker::Ranker(std::shared_ptr<const AppearanceClasses> classes, const RankerOptions& options)
    : classes_(std::move(classes)), options_(options) {
  if (classes_ == nullptr) throw InputError("Ranker needs appearance classes, got none");
  std::string why;
  if (!options_.Check(&why)) throw InputError("ranker options: " + why);
  tie_seed_ = SplitMix64(options_.seed ^ 0x5eedull);
  const size_t num_classes = classes_->num_classes();
  class_epoch_.assign(num_classes, 0);
  class_score_.assign(num_classes, 0.0);
  class_count_.assign(num_classes, 0);
  class_alloc_.assign(num_classes, 0);
  class_stamp_.assign(num_classes, 0);
  landmark_stamp_.assign(classes_->num_landmarks(), 0);
  tie_key_.resize(classes_->num_landmarks());
  for (uint32_t l = 0; l < tie_key_.size(); ++l) {
    tie_key_[l] = static_cast<uint32_t>(
        SplitMix64(static_cast<uint64_t>(classes_->LandmarkIdValue(l)) ^ tie_seed_) >> 32);
  }
  Reset();
}

Ranker::Ranker(const map::Map& map, const RankerOptions& options)
    : Ranker(std::make_shared<const AppearanceClasses>(map), options) {}

void Ranker::Reset() {
  draws_ = 0;
  fed_back_ = 0;
  rank_history_.clear();
  orig_history_.clear();
  window_selected_.assign(classes_->num_classes(), 0);
  window_observed_.assign(classes_->num_classes(), 0);
  if (options_.function == RankingFunction::kOriginal) {
    v_refcount_.assign(classes_->num_landmarks(), 0);
    v_per_session_.assign(classes_->num_sessions(), 0);
  }
}

Ranker::ClassCounts Ranker::WindowCounts(uint32_t class_id) const {
  Check(class_id < window_selected_.size(), "appearance class id out of range");
  return {window_selected_[class_id], window_observed_[class_id]};
}

void Ranker::CheckIndices(std::span<const uint32_t> indices, const char* what) const {
  const size_t n = classes_->num_landmarks();
  for (const uint32_t l : indices) {
    if (l >= n) {
      throw InputError(std::string(what) + " holds landmark index " + std::to_string(l) +
                       ", outside the map (" + std::to_string(n) + " landmarks)");
    }
  }
}

uint32_t Ranker::TieKey(uint32_t landmark_index) const { return tie_key_[landmark_index]; }

double Ranker::ClassScore(uint32_t class_id) const {
  if (class_epoch_[class_id] == class_epoch_now_) return class_score_[class_id];
  double score = 0.0;
  if (options_.function == RankingFunction::kRank) {
    const double s = static_cast<double>(window_selected_[class_id]);
    const double o = static_cast<double>(window_observed_[class_id]);
    if (options_.first_chance == FirstChance::kOptimisticPrior) {
      score = (o + options_.prior_weight * options_.prior_score) / (s + options_.prior_weight);
    } else {
      score = s > 0.0 ? o / s : 0.0;
    }
  } else if (options_.function == RankingFunction::kOriginal) {
    const std::span<const map::SessionId> z = classes_->Sessions(class_id);
    if (!z.empty()) {
      uint64_t sum = 0;
      for (const uint32_t s : classes_->SessionIndices(class_id)) sum += v_per_session_[s];
      score = static_cast<double>(sum) / static_cast<double>(z.size());
    }
  }
  class_epoch_[class_id] = class_epoch_now_;
  class_score_[class_id] = score;
  return score;
}

uint32_t Ranker::NextEpoch(std::vector<uint32_t>* stamps, uint32_t* epoch, uint32_t step) const {
  if (*epoch > std::numeric_limits<uint32_t>::max() - step - 1) {
    std::fill(stamps->begin(), stamps->end(), 0);
    *epoch = 0;
  }
  *epoch += step;
  return *epoch;
}

void Ranker::FillKeys(std::span<const uint32_t> candidates,
                      std::vector<ScoredCandidate>* keys) const {
  keys->resize(candidates.size());
  NextEpoch(&class_epoch_, &class_epoch_now_, 1);
  const std::span<const uint32_t> class_of = classes_->class_of();
  const uint64_t draw_seed = SplitMix64(options_.seed ^ SplitMix64(draws_ + 1));
  for (size_t i = 0; i < candidates.size(); ++i) {
    const uint32_t l = candidates[i];
    ScoredCandidate& key = (*keys)[i];
    key.landmark = l;
    key.tie = TieKey(l);
    switch (options_.function) {
      case RankingFunction::kF0:
        key.score = 0.0;
        break;
      case RankingFunction::kRandom:
        // 53 high bits of a per-(draw, landmark) hash: uniform in [0, 1).
        key.score =
            static_cast<double>(
                SplitMix64(static_cast<uint64_t>(classes_->LandmarkIdValue(l)) ^ draw_seed) >> 11) *
            0x1.0p-53;
        break;
      case RankingFunction::kOriginal:
      case RankingFunction::kRank:
        key.score = ClassScore(class_of[l]);
        break;
    }
  }
}

std::vector<double> Ranker::Score(std::span<const uint32_t> candidates) const {
  CheckIndices(candidates, "the candidate set");
  std::vector<ScoredCandidate> keys;
  FillKeys(candidates, &keys);
  std::vector<double> scores(keys.size());
  for (size_t i = 0; i < keys.size(); ++i) scores[i] = keys[i].score;
  return scores;
}

std::vector<uint32_t> Ranker::Explore(const std::vector<ScoredCandidate>& keys, size_t quota,
                                      std::vector<char>* picked) {
  const std::span<const uint32_t> class_of = classes_->class_of();
  const uint32_t stamp = NextEpoch(&class_stamp_, &class_stamp_now_, 1);
  std::vector<uint32_t> unexplored_classes;
  size_t num_unexplored = 0;
  for (const ScoredCandidate& k : keys) {
    const uint32_t c = class_of[k.landmark];
    if (window_selected_[c] != 0) continue;
    if (class_stamp_[c] != stamp) {
      class_stamp_[c] = stamp;
      class_count_[c] = 0;
      unexplored_classes.push_back(c);
    }
    ++class_count_[c];
    ++num_unexplored;
  }
  quota = std::min(quota, num_unexplored);
  if (quota == 0) return {};

  // Water-filling: equal shares, a class smaller than its share passes the rest on. Visiting the
  // classes from the smallest makes each share final when assigned.
  std::sort(unexplored_classes.begin(), unexplored_classes.end(), [&](uint32_t a, uint32_t b) {
    return class_count_[a] != class_count_[b] ? class_count_[a] < class_count_[b] : a < b;
  });
  size_t remaining = quota;
  for (size_t i = 0; i < unexplored_classes.size(); ++i) {
    const uint32_t c = unexplored_classes[i];
    const size_t share =
        std::min<size_t>(class_count_[c], remaining / (unexplored_classes.size() - i));
    class_alloc_[c] = static_cast<uint32_t>(share);
    remaining -= share;
  }
  // What integer division left over goes one each to the largest classes with room.
  while (remaining > 0) {
    for (auto it = unexplored_classes.rbegin(); remaining > 0 && it != unexplored_classes.rend();
         ++it) {
      if (class_alloc_[*it] < class_count_[*it]) {
        ++class_alloc_[*it];
        --remaining;
      }
    }
  }

  // Bucket the unexplored candidates by class (counting sort), then take each class's share by
  // tie key: a seeded pseudo-random sample of the class.
  std::vector<uint32_t> offset(unexplored_classes.size() + 1, 0);
  for (size_t i = 0; i < unexplored_classes.size(); ++i) {
    offset[i + 1] = offset[i] + class_count_[unexplored_classes[i]];
    class_count_[unexplored_classes[i]] = static_cast<uint32_t>(i);  // now: bucket number
  }
  std::vector<uint32_t> fill(offset.begin(), offset.end() - 1);
  std::vector<uint32_t> bucketed(num_unexplored);  // positions in keys
  for (uint32_t i = 0; i < keys.size(); ++i) {
    const uint32_t c = class_of[keys[i].landmark];
    if (window_selected_[c] == 0) bucketed[fill[class_count_[c]]++] = i;
  }
  const auto by_tie = [&keys](uint32_t a, uint32_t b) { return RanksBefore(keys[a], keys[b]); };
  std::vector<uint32_t> out;
  out.reserve(quota);
  for (size_t b = 0; b < unexplored_classes.size(); ++b) {
    const auto first = bucketed.begin() + offset[b];
    const auto last = bucketed.begin() + offset[b + 1];
    const auto middle = first + class_alloc_[unexplored_classes[b]];
    std::nth_element(first, middle, last, by_tie);
    std::sort(first, middle, by_tie);
    for (auto it = first; it != middle; ++it) {
      (*picked)[*it] = 1;
      out.push_back(keys[*it].landmark);
    }
  }
  return out;
}

RankedSelection Ranker::Select(std::span<const uint32_t> candidates) {
  CheckIndices(candidates, "the candidate set");
  RankedSelection result;
  result.num_candidates = candidates.size();
  const size_t n = SelectionSize(candidates.size(), options_.selection);
  if (n == candidates.size()) {
    result.selected.assign(candidates.begin(), candidates.end());
    ++draws_;
    return result;
  }
  std::vector<ScoredCandidate> keys;
  FillKeys(candidates, &keys);
  ++draws_;

  std::vector<uint32_t> explored;
  if (options_.function == RankingFunction::kRank &&
      options_.first_chance == FirstChance::kExplorationQuota) {
    const auto quota = static_cast<size_t>(
        std::floor(options_.exploration_fraction * static_cast<double>(n) + 1e-9));
    if (quota > 0) {
      std::vector<char> picked(keys.size(), 0);
      explored = Explore(keys, quota, &picked);
      if (!explored.empty()) {
        size_t kept = 0;
        for (size_t i = 0; i < keys.size(); ++i) {
          if (!picked[i]) keys[kept++] = keys[i];
        }
        keys.resize(kept);
      }
    }
  }
  result.selected = SelectTop(keys, n - explored.size());
  result.num_exploration = explored.size();
  result.selected.insert(result.selected.end(), explored.begin(), explored.end());
  return result;
}

void Ranker::Feedback(std::span<const uint32_t> selected, std::span<const uint32_t> observed) {
  CheckIndices(selected, "S_k");
  CheckIndices(observed, "O_k");
  // Stamps: e = in S_k, e + 1 = in O_k.
  const uint32_t e = NextEpoch(&landmark_stamp_, &landmark_epoch_, 2) - 1;
  for (const uint32_t l : selected) {
    if (landmark_stamp_[l] == e) {
      throw InputError("S_k holds landmark index " + std::to_string(l) + " twice");
    }
    landmark_stamp_[l] = e;
  }
  for (const uint32_t l : observed) {
    if (landmark_stamp_[l] == e + 1) {
      throw InputError("O_k holds landmark index " + std::to_string(l) + " twice");
    }
    if (landmark_stamp_[l] != e) {
      throw InputError("O_k holds landmark index " + std::to_string(l) +
                       ", which is not in S_k (the observed landmarks must be selected ones)");
    }
    landmark_stamp_[l] = e + 1;
  }
  ++fed_back_;

  const std::span<const uint32_t> class_of = classes_->class_of();
  if (options_.function == RankingFunction::kRank) {
    const uint32_t stamp = NextEpoch(&class_stamp_, &class_stamp_now_, 1);
    std::vector<ClassDelta> delta;
    const auto add = [&](uint32_t l, bool is_observed) {
      const uint32_t c = class_of[l];
      if (class_stamp_[c] != stamp) {
        class_stamp_[c] = stamp;
        class_count_[c] = static_cast<uint32_t>(delta.size());
        delta.push_back({c, 0, 0});
      }
      ClassDelta& d = delta[class_count_[c]];
      if (is_observed) {
        ++d.observed;
      } else {
        ++d.selected;
      }
    };
    for (const uint32_t l : selected) add(l, false);
    for (const uint32_t l : observed) add(l, true);
    for (const ClassDelta& d : delta) {
      window_selected_[d.class_id] += d.selected;
      window_observed_[d.class_id] += d.observed;
    }
    rank_history_.push_back(std::move(delta));
    while (rank_history_.size() > options_.rank_window) {
      for (const ClassDelta& d : rank_history_.front()) {
        window_selected_[d.class_id] -= d.selected;
        window_observed_[d.class_id] -= d.observed;
      }
      rank_history_.pop_front();
    }
  } else if (options_.function == RankingFunction::kOriginal) {
    const auto update = [&](uint32_t l, int direction) {
      for (const uint32_t s : classes_->SessionIndices(class_of[l])) {
        v_per_session_[s] = direction > 0 ? v_per_session_[s] + 1 : v_per_session_[s] - 1;
      }
    };
    for (const uint32_t l : observed) {
      if (v_refcount_[l]++ == 0) update(l, +1);
    }
    orig_history_.emplace_back(observed.begin(), observed.end());
    while (orig_history_.size() > options_.orig_window) {
      for (const uint32_t l : orig_history_.front()) {
        if (--v_refcount_[l] == 0) update(l, -1);
      }
      orig_history_.pop_front();
    }
  }
}

}  // namespace perennial::localization
