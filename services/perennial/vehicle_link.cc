#include "vehicle_link.h"

#include <algorithm>
#include <cmath>

#include "commands.h"
#include "perennial/common/error.h"

namespace perennial::cli {
namespace {

using Clock = VehicleLink::Clock;

Clock::duration Seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

std::chrono::nanoseconds Nanos(Clock::duration d) { return std::chrono::duration_cast<std::chrono::nanoseconds>(d); }

double Percentile(std::vector<double>& sorted, double p) {
  if (sorted.empty()) return std::nan("");
  const double rank = p * static_cast<double>(sorted.size() - 1);
  const auto lo = static_cast<size_t>(rank);
  const size_t hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (rank - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

// The downlink's topic keeps the newest selection per vehicle (a superseded one is never worth
// sending); the vehicle's side, which counts every selection, reads it with a deeper history so
// that one taken a little late is not overwritten by the next before it is counted.
dds::Qos CountingQos(const dds::Qos& topic_qos) {
  dds::Qos qos = topic_qos;
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, 256);
  return qos;
}

}  // namespace

nlohmann::json PercentilesJson(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return {{"p50", FiniteOrNull(Percentile(values, 0.5))},
          {"p90", FiniteOrNull(Percentile(values, 0.9))},
          {"p99", FiniteOrNull(Percentile(values, 0.99))},
          {"max", FiniteOrNull(Percentile(values, 1.0))}};
}

VehicleLink::VehicleLink(const dds::Participant& p, VehicleLinkOptions options)
    : options_(std::move(options)),
      partition_(dds::VehiclePartition(options_.vehicle)),
      pose_topic_(p, dds::topics::kPoseEstimate),
      selection_topic_(p, dds::topics::kLandmarkSelection),
      status_topic_(p, dds::topics::kServiceStatus),
      version_topic_(p, dds::topics::kMapVersion),
      poses_(p, pose_topic_, partition_),
      status_(p, status_topic_),
      versions_(p, version_topic_) {
  if (options_.tap_downlink) selections_.emplace(p, selection_topic_, partition_, CountingQos(selection_topic_.qos()));
}

void VehicleLink::WaitForMesh(const dds::WriterBase& input, std::string_view listener) {
  const auto deadline = Clock::now() + Seconds(options_.wait_s);
  const auto left = [&] { return Nanos(deadline - Clock::now()); };
  if (!input.WaitForReaders(1, left())) {
    throw InputError("no " + std::string(listener) + " of vehicle " + options_.vehicle +
                     " listens (is the mesh launched, with the same --tag?)");
  }
  if (!poses_.WaitForWriters(1, left())) throw InputError("no pose solver of vehicle " + options_.vehicle + " publishes");
  uint64_t version = 0;
  bool selector = false;
  for (;;) {
    for (const msg::MapVersion& v : versions_.Read()) version = std::max(version, v.version);
    for (const msg::ServiceStatus& s : status_.Read()) {
      if (selector || s.service != "landmark-selector" || s.state != msg::LifecycleState::kActive) continue;
      const auto detail = nlohmann::json::parse(s.detail_json, nullptr, false);
      if (detail.is_discarded()) continue;
      if (version > 0 && detail.value("map_version", uint64_t{0}) == version) {
        CheckRanking(detail);
        selector = true;
      }
    }
    // Seeing the selector is not enough across a link: the pose solver's request writer must
    // have matched a selector's reader (else the first request waits for discovery, and its
    // frame's selection timeout runs out meanwhile). The selector
    // makes a vehicle's selection writer at its first request; the selection topic's durability
    // hands the answer to a reader that matches after it was written.
    const nlohmann::json solver = PoseSolverDetail();
    if (selector && solver.value("requests_matched", 0) > 0) return;
    if (left().count() <= 0) {
      if (selector) {
        throw InputError("the pose solver of " + options_.vehicle + " has not matched a landmark selector within " +
                         std::to_string(options_.wait_s) + " s");
      }
      throw InputError("no landmark selector holds the map's version " + std::to_string(version) + " within " +
                       std::to_string(options_.wait_s) + " s");
    }
    status_.WaitForData(std::min<std::chrono::nanoseconds>(left(), std::chrono::milliseconds(200)));
  }
}

std::uint64_t VehicleLink::FixesTaken() {
  const auto deadline = Clock::now() + Seconds(options_.wait_s);
  for (;;) {
    const nlohmann::json detail = PoseSolverDetail();
    if (detail.contains("fixes")) return detail.value("fixes", std::uint64_t{0});
    if (Clock::now() >= deadline) throw InputError("no status of the pose solver of " + options_.vehicle);
    status_.WaitForData(std::chrono::milliseconds(100));
  }
}

void VehicleLink::WaitForFix(int64_t stamp_ns, std::uint64_t fixes_before) {
  const auto deadline = Clock::now() + Seconds(options_.wait_s);
  for (;;) {
    const nlohmann::json detail = PoseSolverDetail();
    if (detail.value("fixes", std::uint64_t{0}) > fixes_before && detail.value("fix_stamp_ns", int64_t{0}) == stamp_ns) {
      at_fix_ = detail;
      return;
    }
    if (Clock::now() >= deadline) throw InputError("the pose solver of " + options_.vehicle + " did not take the fix");
    status_.WaitForData(std::chrono::milliseconds(100));
  }
}

void VehicleLink::WaitForBudget(std::uint32_t budget) {
  const auto deadline = Clock::now() + Seconds(options_.wait_s);
  for (;;) {
    const nlohmann::json detail = PoseSolverDetail();
    if (detail.value("downlink_budget_announced", false) && detail.value("downlink_budget", int64_t{-1}) == budget) {
      return;
    }
    if (Clock::now() >= deadline) {
      throw InputError("the pose solver of " + options_.vehicle + " did not take the downlink budget " +
                       std::to_string(budget));
    }
    status_.WaitForData(std::chrono::milliseconds(100));
  }
}

void VehicleLink::SettleDownlink(std::uint64_t iterations) {
  if (options_.tap_downlink) return;
  const auto count = [](const nlohmann::json& d, const char* key) { return d.value(key, std::uint64_t{0}); };
  const std::uint64_t due = count(at_fix_, "iterations") + iterations;
  const auto deadline = Clock::now() + Seconds(options_.timeout_s);
  for (;;) {
    const nlohmann::json detail = PoseSolverDetail();
    if (count(detail, "iterations") >= due) {
      selections_received_ = count(detail, "selections") - count(at_fix_, "selections");
      downlink_bytes_ = count(detail, "downlink_payload_bytes") - count(at_fix_, "downlink_payload_bytes");
      downlink_wire_bytes_ = count(detail, "downlink_wire_bytes") - count(at_fix_, "downlink_wire_bytes");
      return;
    }
    if (Clock::now() >= deadline) {
      throw InputError("the pose solver of " + options_.vehicle + " did not report the sortie's " +
                       std::to_string(iterations) + " iterations within " + std::to_string(options_.timeout_s) +
                       " s (its downlink counts are the play's)");
    }
    status_.WaitForData(std::chrono::milliseconds(100));
  }
}

void VehicleLink::FramePublished(int64_t stamp_ns) { published_[stamp_ns] = Clock::now(); }

void VehicleLink::WaitForEstimate(int64_t stamp_ns, std::string_view frame) {
  const auto deadline = Clock::now() + Seconds(options_.timeout_s);
  while (!estimates_.contains(stamp_ns)) {
    if (Clock::now() >= deadline) {
      throw InputError("no pose estimate for " + std::string(frame) + " within " + std::to_string(options_.timeout_s) +
                       " s");
    }
    Collect(deadline - Clock::now());
  }
}

void VehicleLink::CollectUntil(Clock::time_point due) {
  while (Clock::now() < due) Collect(due - Clock::now());
}

void VehicleLink::CollectRemaining(size_t count, Clock::duration bound) {
  const auto deadline = Clock::now() + bound;
  while (estimates_.size() < count && Clock::now() < deadline) Collect(deadline - Clock::now());
}

nlohmann::json VehicleLink::PoseSolverDetail() {
  for (const msg::ServiceStatus& s : status_.Read()) {
    if (s.service != "pose-solver") continue;
    auto detail = nlohmann::json::parse(s.detail_json, nullptr, false);
    if (!detail.is_discarded() && detail.value("vehicle", std::string()) == options_.vehicle) {
      pose_solver_status_ = detail;
    }
  }
  return pose_solver_status_;
}

// The selector runs with its own options; a play that asks for others is refused rather than
// reported under the wrong name.
void VehicleLink::CheckRanking(const nlohmann::json& detail) const {
  if (!options_.ranking.empty() && detail.value("ranking", std::string()) != options_.ranking) {
    throw InputError("the landmark selector ranks with " + detail.value("ranking", std::string("?")) + ", not " +
                     options_.ranking + " (set it in the selector's options)");
  }
  if (options_.sr > 0.0 && std::abs(detail.value("sr", 0.0) - options_.sr) > 1e-12) {
    throw InputError("the landmark selector selects sr = " + std::to_string(detail.value("sr", 0.0)) + ", not " +
                     std::to_string(options_.sr) + " (set it in the selector's options)");
  }
}

void VehicleLink::Collect(Clock::duration timeout) {
  poses_.WaitForData(Nanos(std::min<Clock::duration>(timeout, std::chrono::milliseconds(50))));
  const Clock::time_point now = Clock::now();
  for (msg::PoseEstimate& e : poses_.Take()) {
    if (e.vehicle_id != options_.vehicle) continue;
    const auto sent = published_.find(e.header.stamp_ns);
    if (sent == published_.end()) {
      // Not of a frame this player sent (yet): a previous play's late estimate of the same
      // stamp (an iteration the new sortie's fix abandoned), which would let a step run go on
      // before its own frame was solved.
      ++foreign_estimates_;
      continue;
    }
    estimates_[e.header.stamp_ns] = {std::move(e), std::chrono::duration<double, std::milli>(now - sent->second).count()};
  }
  if (!selections_) return;
  for (const msg::LandmarkSelection& s : selections_->Take()) {
    if (s.vehicle_id != options_.vehicle) continue;
    const size_t payload = msg::Encode(s).size();
    ++selections_received_;
    downlink_bytes_ += payload;
    downlink_wire_bytes_ += dds::WireBytesEstimate(payload);
  }
}

}  // namespace perennial::cli
