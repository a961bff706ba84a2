#include "perennial/mapping/map_update.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <variant>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/features/sortie_features.h"
#include "perennial/io/sortie.h"
#include "perennial/localization/prior.h"
#include "perennial/msg/rig_conversion.h"
#include "session_adjustment.h"

namespace perennial::mapping {

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

nlohmann::json OrNull(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

std::string Fixed(double v, int digits = 3) {
  if (!std::isfinite(v)) return "n/a";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, v);
  return buffer;
}

// map_from_body of every frame of the localized sortie, nullopt for frames that cannot be placed:
// the loop's pose (refined, or dead-reckoned once it had one), and for the frames before its first
// pose (a global relocalization that failed) the first pose moved back by the odometry.
std::vector<std::optional<geometry::Rigid3d>> FramePoses(const localization::SortieLocalization& run,
                                                         const io::Sortie& sortie) {
  std::vector<std::optional<geometry::Rigid3d>> poses(run.iterations.size());
  bool known = false;
  std::optional<size_t> first_known;
  for (size_t k = 0; k < run.iterations.size(); ++k) {
    const localization::IterationResult& r = run.iterations[k].result;
    // A failed relocalization without a pose to start from returns identity, which means unknown.
    known = r.localized || known || (k == 0 && !r.relocalization);
    if (known) {
      poses[k] = r.map_from_body;
      if (!first_known) first_known = k;
    }
  }
  if (first_known && *first_known > 0 && !sortie.odometry.empty()) {
    const localization::OdometryIntegrator odometry(sortie.odometry);
    const size_t f = *first_known;
    const int64_t f_ns = run.iterations[f].result.stamp_ns;
    for (size_t k = 0; k < f; ++k) {
      // Motion(k, f) = body(k)_from_body(f).
      if (const auto motion = odometry.Motion(run.iterations[k].result.stamp_ns, f_ns)) {
        poses[k] = *poses[f] * motion->Inverse();
      }
    }
  }
  return poses;
}

// The longest distance, along the trajectory of the frames' poses (localized or dead-reckoned),
// from a frame to the nearest localized frame; infinite when none localized.
double LongestDeadReckoning(const localization::SortieLocalization& run) {
  const size_t n = run.iterations.size();
  std::vector<double> along(n, 0.0);  // distance travelled up to frame k
  for (size_t k = 1; k < n; ++k) {
    along[k] = along[k - 1] + (run.iterations[k].result.map_from_body.translation -
                               run.iterations[k - 1].result.map_from_body.translation)
                                  .norm();
  }
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<double> nearest(n, kInf);
  double last = -kInf;  // position along the trajectory of the last localized frame so far
  for (size_t k = 0; k < n; ++k) {
    if (run.iterations[k].result.localized) last = along[k];
    nearest[k] = along[k] - last;
  }
  last = kInf;
  double longest = n == 0 ? kInf : 0.0;
  for (size_t k = n; k-- > 0;) {
    if (run.iterations[k].result.localized) last = along[k];
    longest = std::max(longest, std::min(nearest[k], last - along[k]));
  }
  return longest;
}

std::string FormatMetres(double metres) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(1) << metres << " m";
  return out.str();
}

const msg::CameraFeatures* FindCamera(const msg::FeatureFrame& frame, uint32_t camera_index) {
  for (const msg::CameraFeatures& c : frame.cameras) {
    if (c.camera_index == camera_index) return &c;
  }
  return nullptr;
}

void AddRigCondition(const io::Sortie& sortie, map::SessionInfo* info) {
  info->conditions[std::string(msg::kRigCondition)] = msg::RigLayout(sortie.rig_message);
}

// RMS of the vertex positions against the sortie's ground truth; NaN without it.
double VerticesRmsGt(const io::Sortie& sortie, const std::vector<map::NewVertex>& vertices) {
  double sum = 0.0;
  size_t n = 0;
  for (const map::NewVertex& v : vertices) {
    if (const auto gt = sortie.GroundTruthAt(v.stamp_ns)) {
      sum += (gt->translation - v.map_from_body.translation).squaredNorm();
      ++n;
    }
  }
  return n == 0 ? std::numeric_limits<double>::quiet_NaN() : std::sqrt(sum / static_cast<double>(n));
}

std::string SessionName(const std::filesystem::path& sortie, const UpdateOptions& options) {
  return options.session_name.empty() ? sortie.stem().string() : options.session_name;
}

// Whether the sortie's reference trajectory spans every frame (what PosedKeyframes needs).
bool ReferenceSpansFrames(const io::Sortie& sortie) {
  return !sortie.frames.empty() && std::all_of(sortie.frames.begin(), sortie.frames.end(), [&](const io::SortieFrame& f) {
    return sortie.ReferenceAt(f.stamp_ns).has_value();
  });
}

// A rich session posed by given keyframe poses: the first session by its ground truth (the survey
// that defines the map's frame), a sortie the localization cannot tie to the map by its reference
// trajectory (Sortie::ReferenceAt: GNSS/INS, decimetres off). `result->decision` must be final,
// it is stored with the session.
map::RichSessionInput BuildFromPoses(const io::Sortie& sortie, const std::filesystem::path& path,
                                     const UpdateOptions& options, KeyframePoses poses, UpdateResult* result) {
  const auto start = Clock::now();
  const std::string name = SessionName(path, options);
  const std::vector<Keyframe> keyframes = PosedKeyframes(sortie, poses);
  ReportProgress(options.progress, "build session " + name, 0, 0);
  SessionBuild build = BuildSession(sortie.rig, keyframes, name, options.session);
  if (build.input.landmarks.empty()) {
    throw InputError(path.string() + ": no landmark could be triangulated from " + std::to_string(keyframes.size()) +
                     " frames");
  }
  result->placement = Placement::kReference;
  result->build_seconds = Seconds(start);
  result->build = build.stats;
  AddRigCondition(sortie, &build.input.session);
  build.input.session.decision = result->decision.ToJson();
  return std::move(build.input);
}

// The first session: ground-truth poses, nothing to localize against.
PreparedUpdate PrepareFirst(const io::Sortie& sortie, const std::filesystem::path& path, const UpdateOptions& options) {
  PreparedUpdate p;
  UpdateResult& result = p.result;
  result.decision.kind = UpdateKind::kFirst;
  result.decision.rms_prior_m = std::numeric_limits<double>::quiet_NaN();
  result.decision.rms_gt_m = std::numeric_limits<double>::quiet_NaN();
  result.decision.iterations = sortie.frames.size();
  result.decision.threshold_m = options.threshold_m;
  result.decision.min_localized_fraction = options.min_localized_fraction;
  result.decision.reason = "first session: the map has no session yet; posed by the sortie's ground truth";
  p.commit.change = BuildFromPoses(sortie, path, options, KeyframePoses::kGroundTruth, &result);
  return p;
}

PreparedUpdate PrepareLocalized(const map::Map& map, io::Sortie& sortie, const std::filesystem::path& path,
                                const UpdateOptions& options) {
  PreparedUpdate p;
  UpdateResult& result = p.result;
  const std::string name = SessionName(path, options);
  auto start = Clock::now();
  localization::SortieLocalizerOptions localization = options.localization;
  localization.progress = options.progress;
  const localization::SortieLocalization run = localization::LocalizeSortie(map, sortie, localization);
  result.localize_seconds = Seconds(start);
  result.decision = Decide(run, options);

  if (result.decision.kind == UpdateKind::kObservation) {
    map::ObservationSessionInput input;
    input.session.name = name;
    input.session.start_ns = sortie.frames.front().stamp_ns;
    input.session.end_ns = sortie.frames.back().stamp_ns;
    for (const auto& [landmark, count] : run.observed_counts) {
      input.marks.push_back({landmark, count});
    }
    result.landmarks_reobserved = input.marks.size();
    AddRigCondition(sortie, &input.session);
    input.session.decision = result.decision.ToJson();
    p.commit.change = std::move(input);
    return p;
  }

  // ---- rich session: keyframes posed by the localization, the inliers excluded from new tracks
  start = Clock::now();
  const double dead_reckoned_m = LongestDeadReckoning(run);
  if (dead_reckoned_m > options.max_dead_reckoned_m && ReferenceSpansFrames(sortie)) {
    // Nothing ties the sortie to the map, and odometry from the first frame's prior drifts: the
    // City's 17:30 sortie, lost against the day map, was placed 1.7 m RMS off the true frame by it
    // (0.7 m after the adjustment), and every night sortie that later localized against its
    // landmarks was 0.7 m off too. Its reference trajectory (the vehicle's GNSS/INS on
    // /reference/pose, decimetres off the frame the first session was posed in; a dataset's
    // ground truth without one) poses it instead, without an adjustment (there is no map
    // observation to adjust against): its landmarks carry the reference's error.
    result.decision.reason += std::isfinite(dead_reckoned_m)
                                  ? "; a frame " + FormatMetres(dead_reckoned_m) +
                                        " from the nearest localized frame (more than " +
                                        FormatMetres(options.max_dead_reckoned_m) +
                                        "): posed by the sortie's reference trajectory"
                                  : "; no frame localized: posed by the sortie's reference trajectory";
    map::RichSessionInput input = BuildFromPoses(sortie, path, options, KeyframePoses::kReference, &result);
    result.vertices_rms_gt_before_m = result.vertices_rms_gt_m = VerticesRmsGt(sortie, input.vertices);
    p.commit.change = std::move(input);
    return p;
  }
  const std::vector<std::optional<geometry::Rigid3d>> poses = FramePoses(run, sortie);
  std::vector<Keyframe> keyframes;
  std::vector<map::NewObservation> existing;
  for (size_t k = 0; k < run.iterations.size(); ++k) {
    if (!poses[k]) continue;
    const localization::IterationResult& r = run.iterations[k].result;
    const io::SortieFrame& frame = sortie.frames[k];
    Keyframe keyframe{frame.stamp_ns, *poses[k], frame.features, {}};
    if (r.localized) {
      ++result.vertices_localized;
      keyframe.exclude.resize(sortie.rig.size());
      std::set<std::pair<uint32_t, uint32_t>> used;  // (camera, keypoint): one landmark each
      for (const localization::KeypointObservation& o : r.keypoint_observations) {
        const msg::CameraFeatures* camera = FindCamera(frame.features, o.camera);
        if (camera == nullptr || o.keypoint >= camera->count() || !used.insert({o.camera, o.keypoint}).second) continue;
        std::vector<bool>& mask = keyframe.exclude[o.camera];
        mask.resize(camera->count(), false);
        mask[o.keypoint] = true;
        map::NewObservation observation;
        observation.vertex = static_cast<uint32_t>(keyframes.size());
        observation.camera = map::CameraIndex(static_cast<int32_t>(o.camera));
        observation.keypoint = o.keypoint;
        observation.x = camera->x[o.keypoint];
        observation.y = camera->y[o.keypoint];
        observation.landmark = map::LandmarkRef::Existing(o.landmark);
        existing.push_back(observation);
      }
    }
    keyframes.push_back(std::move(keyframe));
  }
  if (keyframes.empty()) {
    throw InputError(path.string() + ": none of its " + std::to_string(sortie.frames.size()) +
                     " frames could be placed in the map (no localization succeeded and no ground truth to start from)");
  }
  result.placement = result.vertices_localized == 0 ? Placement::kOdometry : Placement::kLocalization;
  if (result.vertices_localized == 0) {
    result.decision.reason += "; no frame localized and no reference trajectory over all its frames: placed by "
                              "odometry from the first frame's prior alone, so its landmarks carry the odometry's drift";
  }
  ReportProgress(options.progress, "build session " + name, 0, 0);
  SessionBuild build = BuildSession(sortie.rig, keyframes, name, options.session);
  result.build = build.stats;
  map::RichSessionInput& input = build.input;
  input.observations.insert(input.observations.end(), existing.begin(), existing.end());
  result.build_seconds = Seconds(start);
  result.vertices_rms_gt_before_m = VerticesRmsGt(sortie, input.vertices);
  ReportProgress(options.progress, "adjust session " + name, 0, 0);
  result.adjustment = AdjustSession(sortie.rig, map, sortie.odometry, options.adjustment, &input);
  RecheckSession(sortie.rig, map, options.session.triangulation, &input, &result.adjustment);
  result.vertices_rms_gt_m = VerticesRmsGt(sortie, input.vertices);
  if (input.landmarks.empty()) {
    throw InputError(path.string() + ": the map does not cover this sortie (" + result.decision.reason +
                     ") but no new landmark could be triangulated from its " + std::to_string(keyframes.size()) +
                     " frames");
  }
  AddRigCondition(sortie, &input.session);
  input.session.decision = result.decision.ToJson();
  p.commit.change = std::move(input);
  return p;
}

// The counts of a prepared rich session (an observation session's marks are counted where they
// are made).
void CountRichSession(const map::RichSessionInput& rich, UpdateResult* result) {
  result->vertices_added = rich.vertices.size();
  result->landmarks_added = rich.landmarks.size();
  result->observations_added = rich.observations.size();
  std::set<int64_t> reobserved;
  for (const map::NewObservation& o : rich.observations) {
    if (!o.landmark.is_new()) reobserved.insert(o.landmark.existing_id().value());
  }
  result->landmarks_reobserved = reobserved.size();
}

}  // namespace

localization::SortieLocalizerOptions UpdateOptions::OfflineLocalizationOptions() {
  localization::SortieLocalizerOptions o;
  // Offline, the recording's GNSS/INS trajectory places the first frame within decimetres, where
  // tracking finds it; a relocalization around a GNSS fix metres off fails at dusk and at night
  // among repeated structure, and the frames before it succeeds would be lost for the decision.
  o.initial = localization::InitialPose::kReference;
  o.selector.ranker.function = localization::RankingFunction::kF0;
  o.selector.ranker.selection.selection_ratio = 1.0;
  return o;
}

bool UpdateOptions::Check(std::string* why) const {
  auto fail = [why](const std::string& text) {
    if (why != nullptr) *why = text;
    return false;
  };
  if (!(threshold_m > 0.0) || !std::isfinite(threshold_m)) return fail("threshold_m must be finite and > 0");
  if (!(min_localized_fraction >= 0.0 && min_localized_fraction <= 1.0)) {
    return fail("min_localized_fraction must be in [0, 1]");
  }
  std::string inner;
  if (!localization.Check(&inner)) return fail("localization: " + inner);
  if (!extractor.Check(&inner)) return fail("extractor: " + inner);
  if (!session.Check(&inner)) return fail("session builder: " + inner);
  if (!adjustment.Check(&inner)) return fail(inner);
  return true;
}

std::string_view PlacementName(Placement placement) {
  switch (placement) {
    case Placement::kNone:
      return "none";
    case Placement::kLocalization:
      return "localization";
    case Placement::kReference:
      return "reference";
    case Placement::kOdometry:
      return "odometry";
  }
  return "unknown";
}

std::string_view UpdateKindName(UpdateKind kind) {
  switch (kind) {
    case UpdateKind::kFirst:
      return "first";
    case UpdateKind::kRich:
      return "rich";
    case UpdateKind::kObservation:
      return "observation";
  }
  return "unknown";
}

std::string UpdateDecision::ToJson() const {
  return nlohmann::json{{"kind", std::string(UpdateKindName(kind))},
                        {"reason", reason},
                        {"rms_prior_m", OrNull(rms_prior_m)},
                        {"rms_gt_m", OrNull(rms_gt_m)},
                        {"localized_fraction", localized_fraction},
                        {"iterations", iterations},
                        {"threshold_m", threshold_m},
                        {"min_localized_fraction", min_localized_fraction}}
      .dump();
}

UpdateDecision Decide(const localization::SortieLocalization& localization, const UpdateOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError("map update options: " + why);
  UpdateDecision d;
  d.rms_prior_m = localization.rms_prior_m;
  d.rms_gt_m = localization.rms_gt_m;
  d.localized_fraction = localization.localized_fraction();
  d.iterations = localization.iterations.size();
  d.threshold_m = options.threshold_m;
  d.min_localized_fraction = options.min_localized_fraction;
  const std::string rms = "rms_prior " + Fixed(d.rms_prior_m) + " m";
  const std::string fraction = "localized " + Fixed(d.localized_fraction) + " of " + std::to_string(d.iterations) +
                               " iterations";
  if (!std::isfinite(d.rms_prior_m)) {
    d.kind = UpdateKind::kRich;
    d.reason = "no tracking iteration localized (" + fraction + ")";
  } else if (d.localized_fraction < options.min_localized_fraction) {
    d.kind = UpdateKind::kRich;
    d.reason = fraction + " < " + Fixed(options.min_localized_fraction) + " (" + rms + ")";
  } else if (d.rms_prior_m > options.threshold_m) {
    d.kind = UpdateKind::kRich;
    d.reason = rms + " > threshold " + Fixed(options.threshold_m) + " m (" + fraction + ")";
  } else {
    d.kind = UpdateKind::kObservation;
    d.reason = rms + " <= threshold " + Fixed(options.threshold_m) + " m, " + fraction;
  }
  return d;
}

PreparedUpdate PrepareUpdate(const map::Map& snapshot, const std::filesystem::path& path,
                             const UpdateOptions& options) {
  const auto start = Clock::now();
  std::string why;
  if (!options.Check(&why)) throw InputError("map update options: " + why);
  io::Sortie sortie = io::ReadSortie(path, options.frames);
  const bool first = snapshot.sessions().empty();
  // Before the features are extracted: a sortie of a rig the map does not know is refused at once.
  if (!first) localization::CheckSortieRig(snapshot, sortie);
  features::ExtractSortieFeatures(&sortie, options.extractor, options.progress);
  PreparedUpdate p = first ? PrepareFirst(sortie, path, options) : PrepareLocalized(snapshot, sortie, path, options);
  p.commit.base_version = snapshot.version();
  p.snapshot_landmarks = snapshot.landmarks().size();
  p.result.base_version = snapshot.version();
  if (const auto* rich = std::get_if<map::RichSessionInput>(&p.commit.change)) CountRichSession(*rich, &p.result);
  if (!options.commit_id.empty()) {
    p.commit_id = options.commit_id + "/" + std::string(UpdateKindName(p.result.decision.kind));
  }
  p.result.seconds = Seconds(start);
  return p;
}

std::optional<AppliedUpdate> FindAppliedUpdate(const map::MapStore& store, const std::string& commit_id) {
  if (commit_id.empty()) return std::nullopt;
  for (UpdateKind kind : {UpdateKind::kFirst, UpdateKind::kRich, UpdateKind::kObservation}) {
    if (const std::optional<map::MapVersion> version =
            store.AppliedCommit(commit_id + "/" + std::string(UpdateKindName(kind)))) {
      return AppliedUpdate{kind, *version};
    }
  }
  return std::nullopt;
}

UpdateResult CompleteUpdate(PreparedUpdate prepared, const map::CommitOutcome& outcome, size_t landmarks_total) {
  UpdateResult& result = prepared.result;
  if (!outcome.applied && !outcome.stale) throw InputError("map update: " + outcome.reason);
  result.committed = outcome.applied;
  if (!outcome.applied) {
    result.stale = true;
    result.stale_reason = outcome.reason;
    return std::move(result);
  }
  result.session = outcome.session;
  result.version = outcome.version;
  result.landmarks_total = landmarks_total;
  return std::move(result);
}

UpdateResult CommitUpdate(map::MapStore& store, PreparedUpdate prepared, const ProgressCallback& progress) {
  if (store.read_only()) throw InputError("map " + store.path().string() + " is open read-only: cannot update it");
  const auto start = Clock::now();
  ReportProgress(progress, "commit session", 0, 0);
  map::WriteOptions write;
  write.progress = [&progress](const map::WriteProgress& w) { ReportProgress(progress, "commit session", w.done, 0); };
  write.commit_id = prepared.commit_id;
  const map::CommitOutcome outcome = map::ApplyCommit(store, prepared.commit, write);
  // A session adds landmarks and removes none, so on top of its own snapshot the count is known;
  // on a map that moved on (an observation session commutes) only the store knows it.
  size_t landmarks_total = prepared.snapshot_landmarks + prepared.result.landmarks_added;
  if (outcome.applied && outcome.version != prepared.commit.base_version + 1) {
    map::LoadOptions load;
    load.check_invariants = false;
    landmarks_total = store.Load(load).landmarks().size();
  }
  const double seconds = Seconds(start);
  UpdateResult result = CompleteUpdate(std::move(prepared), outcome, landmarks_total);
  result.commit_seconds = seconds;
  result.seconds += seconds;
  return result;
}

UpdateResult UpdateMap(map::MapStore& store, const std::filesystem::path& sortie, const UpdateOptions& options) {
  const auto start = Clock::now();
  if (store.read_only()) throw InputError("map " + store.path().string() + " is open read-only: cannot update it");
  ReportProgress(options.progress, "load " + store.path().filename().string(), 0, 0);
  const map::Map map = store.Load();
  UpdateResult result = CommitUpdate(store, PrepareUpdate(map, sortie, options), options.progress);
  result.seconds = Seconds(start);
  return result;
}

UpdateResult UpdateMapFile(const std::filesystem::path& map_path, const std::filesystem::path& sortie,
                           const UpdateOptions& options) {
  if (std::filesystem::exists(map_path)) {
    map::MapStore store = map::MapStore::Open(map_path, map::OpenMode::kOpenExisting);
    return UpdateMap(store, sortie, options);
  }
  const auto start = Clock::now();
  PreparedUpdate prepared = PrepareUpdate(map::Map(), sortie, options);
  // Made aside and renamed into place: a map file that exists is a whole map at version >= 1.
  const std::filesystem::path creating = map_path.string() + ".creating";
  const auto remove_creating = [&creating] {
    std::error_code ignored;
    for (const char* suffix : {"", "-wal", "-shm", "-journal"}) {
      std::filesystem::remove(creating.string() + suffix, ignored);
    }
  };
  remove_creating();  // what a killed creation left
  UpdateResult result;
  try {
    {
      map::MapStore store = map::MapStore::Open(creating, map::OpenMode::kCreate);
      result = CommitUpdate(store, std::move(prepared), options.progress);
    }  // closed: the log is checkpointed into the file and removed
    if (std::filesystem::exists(map_path)) {
      throw InputError("map " + map_path.string() + " was created by another writer while this one built its first session");
    }
    std::filesystem::rename(creating, map_path);
  } catch (...) {
    // The new file holds nothing useful: leave no half-made map behind.
    remove_creating();
    throw;
  }
  result.seconds = Seconds(start);
  return result;
}

}  // namespace perennial::mapping
