#include "perennial/summarization/problem.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "perennial/common/error.h"

namespace perennial::summarization {

bool ProblemOptions::Check(std::string* why) const {
  const auto fail = [why](const std::string& message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (budget < 1) return fail("budget must be at least 1 landmark");
  if (min_landmarks_per_vertex < 1) return fail("min_landmarks_per_vertex (b) must be >= 1");
  if (!std::isfinite(session_weight) || session_weight < 0.0) {
    return fail("session_weight must be finite and >= 0");
  }
  if (!std::isfinite(observation_weight) || observation_weight < 0.0) {
    return fail("observation_weight must be finite and >= 0");
  }
  if (session_weight + observation_weight <= 0.0) {
    return fail("session_weight and observation_weight must not both be 0");
  }
  if (!std::isfinite(slack_cost) || slack_cost <= 0.0) return fail("slack_cost must be > 0");
  return true;
}

SummarizationProblem BuildProblem(const map::Map& map, const ProblemOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError("summarization options: " + why);
  SummarizationProblem p;
  p.budget = options.budget;
  p.slack_cost = options.slack_cost;
  const auto num_landmarks = static_cast<uint32_t>(map.landmarks().size());

  uint64_t max_observations = 0;
  for (uint32_t i = 0; i < num_landmarks; ++i) {
    max_observations = std::max(max_observations, map.TotalObservationCount(i));
  }
  // n_i: sessions from the landmark's creator on (a creator the map lacks counts as the first).
  std::vector<int64_t> session_ids;
  for (const map::Session& s : map.sessions()) session_ids.push_back(s.id.value());
  std::sort(session_ids.begin(), session_ids.end());
  p.cost.resize(num_landmarks);
  const double o_scale =
      max_observations > 0 ? options.observation_weight / static_cast<double>(max_observations) : 0.0;
  for (uint32_t i = 0; i < num_landmarks; ++i) {
    const int64_t created_by = map.landmarks()[i].created_by.value();
    auto since = std::lower_bound(session_ids.begin(), session_ids.end(), created_by);
    if (since == session_ids.end()) since = session_ids.begin();
    const auto n = static_cast<double>(session_ids.end() - since);
    const auto z = static_cast<double>(map.SessionsObserving(i).size());
    p.cost[i] = -(options.session_weight * (z + 1.0) / (n + 2.0) +
                  o_scale * static_cast<double>(map.TotalObservationCount(i)));
  }

  p.row_begin.push_back(0);
  std::vector<uint32_t> column_count(num_landmarks, 0);
  for (uint32_t v = 0; v < map.vertices().size(); ++v) {
    const std::span<const uint32_t> seen = map.LandmarksObservedFrom(v);
    if (seen.empty()) continue;
    p.row_vertex.push_back(v);
    p.rhs.push_back(std::min<uint32_t>(options.min_landmarks_per_vertex,
                                       static_cast<uint32_t>(seen.size())));
    p.row_columns.insert(p.row_columns.end(), seen.begin(), seen.end());
    p.row_begin.push_back(p.row_columns.size());
    for (const uint32_t i : seen) ++column_count[i];
  }
  p.col_begin.assign(num_landmarks + 1, 0);
  for (uint32_t i = 0; i < num_landmarks; ++i) p.col_begin[i + 1] = p.col_begin[i] + column_count[i];
  p.col_rows.resize(p.row_columns.size());
  std::vector<uint64_t> next(p.col_begin.begin(), p.col_begin.end() - 1);
  for (uint32_t j = 0; j < p.num_rows(); ++j) {
    for (const uint32_t i : p.Row(j)) p.col_rows[next[i]++] = j;
  }
  return p;
}

Evaluation Evaluate(const SummarizationProblem& problem, std::span<const uint8_t> keep) {
  Check(keep.size() == problem.num_columns(),
        "Evaluate: selection of " + std::to_string(keep.size()) + " entries for " +
            std::to_string(problem.num_columns()) + " landmarks");
  Evaluation e;
  for (uint32_t i = 0; i < problem.num_columns(); ++i) {
    if (keep[i] == 0) continue;
    ++e.kept;
    e.score += problem.cost[i];
  }
  for (uint32_t j = 0; j < problem.num_rows(); ++j) {
    uint32_t covered = 0;
    for (const uint32_t i : problem.Row(j)) covered += keep[i] != 0 ? 1 : 0;
    if (covered < problem.rhs[j]) {
      e.total_slack += problem.rhs[j] - covered;
      ++e.rows_short;
    }
  }
  e.objective = e.score + problem.slack_cost * static_cast<double>(e.total_slack);
  return e;
}

double LagrangianBound(const SummarizationProblem& problem, std::span<const double> multipliers) {
  Check(problem.budget <= problem.num_columns(), "LagrangianBound: budget exceeds the landmarks");
  Check(multipliers.empty() || multipliers.size() == problem.num_rows(),
        "LagrangianBound: " + std::to_string(multipliers.size()) + " multipliers for " +
            std::to_string(problem.num_rows()) + " rows");
  std::vector<double> reduced(problem.cost);
  double constant = 0.0;
  if (!multipliers.empty()) {
    for (uint32_t j = 0; j < problem.num_rows(); ++j) {
      const double pi = std::clamp(multipliers[j], 0.0, problem.slack_cost);
      if (pi == 0.0) continue;
      constant += pi * problem.rhs[j];
      for (const uint32_t i : problem.Row(j)) reduced[i] -= pi;
    }
  }
  const auto n = static_cast<ptrdiff_t>(problem.budget);
  if (n < static_cast<ptrdiff_t>(reduced.size())) {
    std::nth_element(reduced.begin(), reduced.begin() + n, reduced.end());
  }
  return constant + std::accumulate(reduced.begin(), reduced.begin() + n, 0.0);
}

namespace {

// The state of a selection under repair: which columns are kept and how many kept landmarks each
// row holds.
class Selection {
 public:
  explicit Selection(const SummarizationProblem& p) : p_(p), keep_(p.num_columns(), 0), cover_(p.num_rows(), 0) {}

  bool kept(uint32_t i) const { return keep_[i] != 0; }
  void Add(uint32_t i) {
    keep_[i] = 1;
    for (const uint32_t j : p_.Column(i)) ++cover_[j];
  }
  void Drop(uint32_t i) {
    keep_[i] = 0;
    for (const uint32_t j : p_.Column(i)) --cover_[j];
  }
  bool Short(uint32_t j) const { return cover_[j] < p_.rhs[j]; }
  uint32_t cover(uint32_t j) const { return cover_[j]; }
  // Dropping kept landmark i leaves every one of its rows at or above r_j.
  bool Removable(uint32_t i) const {
    for (const uint32_t j : p_.Column(i)) {
      if (cover_[j] <= p_.rhs[j]) return false;
    }
    return true;
  }
  uint32_t ShortRowsOf(uint32_t i) const {
    uint32_t n = 0;
    for (const uint32_t j : p_.Column(i)) n += Short(j) ? 1 : 0;
    return n;
  }
  std::vector<uint8_t> Release() { return std::move(keep_); }

 private:
  const SummarizationProblem& p_;
  std::vector<uint8_t> keep_;
  std::vector<uint32_t> cover_;
};

}  // namespace

std::vector<uint8_t> RoundAndRepair(const SummarizationProblem& problem,
                                    std::span<const double> priority, RepairStats* stats) {
  const uint32_t n_cols = problem.num_columns();
  Check(problem.budget <= n_cols, "RoundAndRepair: budget exceeds the landmarks");
  Check(priority.size() == n_cols, "RoundAndRepair: " + std::to_string(priority.size()) +
                                       " priorities for " + std::to_string(n_cols) + " landmarks");
  RepairStats local;
  RepairStats& st = stats != nullptr ? *stats : local;
  st = {};
  const std::vector<double>& q = problem.cost;

  std::vector<uint32_t> order(n_cols);
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
    if (priority[a] != priority[b]) return priority[a] > priority[b];
    if (q[a] != q[b]) return q[a] < q[b];
    return a < b;
  });
  Selection sel(problem);
  for (uint64_t k = 0; k < problem.budget; ++k) sel.Add(order[k]);

  const auto by_cost = [&](uint32_t a, uint32_t b) { return q[a] != q[b] ? q[a] < q[b] : a < b; };
  std::vector<uint32_t> worst_kept;
  std::vector<uint32_t> best_removed;
  for (uint32_t i = 0; i < n_cols; ++i) (sel.kept(i) ? worst_kept : best_removed).push_back(i);
  std::sort(worst_kept.begin(), worst_kept.end(), [&](uint32_t a, uint32_t b) { return by_cost(b, a); });

  // 2. Coverage repair. The landmark to give up is the costlier of two candidates: the next
  // removable one in the cost order (a cursor that only moves forward, so the pass stays near
  // linear), and the costliest removable kept landmark sharing a row with the one just added,
  // since those are the landmarks the addition may have made removable.
  size_t cursor = 0;
  const auto find_removable = [&](uint32_t added) -> int64_t {
    while (cursor < worst_kept.size() &&
           (worst_kept[cursor] == added || !sel.kept(worst_kept[cursor]) ||
            !sel.Removable(worst_kept[cursor]))) {
      ++cursor;
    }
    int64_t best = -1;
    if (cursor < worst_kept.size()) best = worst_kept[cursor];
    for (const uint32_t j : problem.Column(added)) {
      for (const uint32_t c : problem.Row(j)) {
        if (c == added || !sel.kept(c)) continue;
        if (best >= 0 && !by_cost(static_cast<uint32_t>(best), c)) continue;
        if (sel.Removable(c)) best = c;
      }
    }
    return best;
  };
  for (uint32_t j = 0; j < problem.num_rows(); ++j) {
    while (sel.Short(j)) {
      int64_t best = -1;
      uint32_t best_gain = 0;
      for (const uint32_t i : problem.Row(j)) {
        if (sel.kept(i)) continue;
        const uint32_t gain = sel.ShortRowsOf(i);
        if (best < 0 || gain > best_gain ||
            (gain == best_gain && by_cost(i, static_cast<uint32_t>(best)))) {
          best = i;
          best_gain = gain;
        }
      }
      if (best < 0) break;  // every landmark of the row is kept: r_j is met by definition
      const auto a = static_cast<uint32_t>(best);
      sel.Add(a);
      const int64_t c = find_removable(a);
      if (c < 0 || problem.slack_cost * best_gain <= q[a] - q[static_cast<uint32_t>(c)]) {
        sel.Drop(a);  // no swap pays off for this row: its shortage stays as slack
        break;
      }
      sel.Drop(static_cast<uint32_t>(c));
      ++st.coverage_swaps;
    }
  }

  // 3. Score improvement: best removed landmark against costliest kept one. Adding never creates
  // shortage and only removable landmarks are dropped, so the slack cannot grow. A kept landmark
  // that cannot be given up is passed over for good, which keeps the pass linear.
  worst_kept.clear();
  best_removed.clear();
  for (uint32_t i = 0; i < n_cols; ++i) (sel.kept(i) ? worst_kept : best_removed).push_back(i);
  std::sort(worst_kept.begin(), worst_kept.end(), [&](uint32_t a, uint32_t b) { return by_cost(b, a); });
  std::sort(best_removed.begin(), best_removed.end(), by_cost);
  size_t c_pos = 0;
  for (const uint32_t a : best_removed) {
    if (c_pos >= worst_kept.size() || q[worst_kept[c_pos]] <= q[a]) break;
    sel.Add(a);
    bool swapped = false;
    while (c_pos < worst_kept.size() && q[worst_kept[c_pos]] > q[a]) {
      const uint32_t c = worst_kept[c_pos++];
      if (sel.Removable(c)) {
        sel.Drop(c);
        swapped = true;
        ++st.score_swaps;
        break;
      }
    }
    if (!swapped) sel.Drop(a);
  }
  return sel.Release();
}

}  // namespace perennial::summarization
