#pragma once
// The map update (METHOD.md "Map update", paper section III-A): a returned vehicle's sortie is
// localized offline against the current map and added to it either as
//  - an observation session, when the map covers the sortie's appearance: the landmarks that were
//    inliers of the localization are marked as observed in the new session (their Z_l grows) with
//    their inlier counts; nothing else is stored;
//  - a rich session, when it does not: every frame of the sortie becomes a vertex posed by the
//    offline localization (dead-reckoned by wheel odometry where it failed), new landmarks are
//    tracked and triangulated from the keypoints that no map landmark explains, the poses and the
//    new landmarks are refined by a bundle adjustment against the existing map held fixed, and the
//    existing landmarks the sortie re-observed get keypoint observations of the new session.
// The first sortie of a map that has no session yet is a rich session posed by its ground truth
// (there is nothing to localize against).
//
// In two phases, so that the long part needs no store and several writers can share one:
// PrepareUpdate computes the session on a snapshot of the map (a replica's, or a store's Load)
// into a map::Commit based on the snapshot's version; CommitUpdate applies it to the store with
// map::ApplyCommit, which checks that version inside its transaction. A rich session prepared on
// a version the store has left is refused as stale (prepare it again on the current map); an
// observation session commits on a later version all the same (its marks commute). UpdateMap does
// both on one store. Every outcome is one store transaction; on any error (bad options, a rig the
// map was not built with, an unreadable sortie, nothing to triangulate) the store is left
// untouched.
//
// Summarization back to the landmark budget is not done here (the summarization library comes
// later in the layer order): the ingest library (perennial/ingest/ingest.h) runs it after a rich
// session.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <limits>
#include <string>

#include "perennial/common/progress.h"
#include "perennial/features/extractor.h"
#include "perennial/io/frame_slice.h"
#include "perennial/localization/sortie_localizer.h"
#include "perennial/map/commit.h"
#include "perennial/map/map.h"
#include "perennial/map/map_store.h"
#include "perennial/mapping/session_builder.h"

namespace perennial::mapping {

// The bundle adjustment of a rich session. Parameters: the body pose of every vertex and the
// position of every new landmark; the existing landmarks are constants, so the map frame stays
// where the earlier sessions put it. Residuals: the reprojection error (pixels, Huber loss) of
// every keypoint observation of the session, of new and existing landmarks alike, and the
// relative motion between consecutive vertices measured by the wheel odometry, when the sortie
// has some: it holds stretches where the localization was lost, which only new landmarks see.
struct AdjustmentOptions {
  bool enabled = true;
  // Huber scale (pixels): quadratic up to about 1.5 sigma of the 0.6 px simulator keypoint noise
  // and of good real corners, linear beyond, so one mismatched keypoint cannot drag a pose.
  double huber_px = 1.0;
  int max_iterations = 50;
  // Standard deviation of the odometry's relative motion between two frames. The simulated wheel
  // odometry has a 1 % scale error per traversal and 2 % speed noise per 20 ms measurement (about
  // 1 % over the 80 ms between frames), so 2 % of the distance plus 5 mm bounds it; its yaw drift
  // (0.05 deg/s bias, 0.3 deg/s noise) is below 0.01 degrees per frame, and 0.05 degrees also
  // covers the roll and pitch a planar odometry does not measure on gentle slopes.
  double odometry_translation_sigma_m = 0.005;
  double odometry_translation_sigma_fraction = 0.02;
  double odometry_rotation_sigma_deg = 0.05;
  bool use_odometry = true;

  bool Check(std::string* why) const;
};

struct UpdateOptions {
  // Translation RMS between the odometry prior and the refined pose above which the map does not
  // cover the sortie (the paper's 10 cm, an upper bound of the localization precision with this
  // sensor suite).
  double threshold_m = 0.10;
  // A sortie lost for more than a twentieth of its frames is not covered either, whatever the RMS
  // of the frames that did localize: the RMS is measured on the localized frames only, and a map
  // that loses the vehicle every few seconds lacks landmarks of that appearance. A covered sortie
  // loses no frame (measured: every City sortie from 12:15 to 17:15, every KITTI 07 and EuRoC
  // V1_01 frame), so 0.95 only leaves room for the odd frame lost to blur or an occlusion. It was
  // 0.9, which let the City's 17:22 sortie (0.901 localized) pass as covered: the 17:30 sortie
  // then localized nowhere, became a rich session placed by odometry alone, and every night
  // sortie after it localized 0.7 m off the true frame (rms_gt); with 17:22 a rich session, the
  // night localizes at 2-3 cm (bench/map_update/README.md).
  double min_localized_fraction = 0.95;
  // A rich session is posed by its localization (localized frames, and odometry between them)
  // only when every frame is within this distance along its trajectory of a localized frame;
  // otherwise, when its reference trajectory spans its frames, by that (as a sortie that
  // localized nowhere is). The quick scenario's night, against a daylight map, localized one
  // frame of 187 (1.4 cm from the truth); posed from it by odometry its vertices ended 0.33 m RMS
  // from the truth, and the next night localized 0.33 m off against its landmarks. The simulated
  // odometry drifted 0.14 m over the 42 m before that frame (about 3 mm/m), so 10 m keeps a
  // dead-reckoned vertex within a few centimetres of its anchor, under threshold_m.
  double max_dead_reckoned_m = 10.0;
  // The offline localization. Offline there is no downlink to budget, so every candidate is used:
  // Omega(f_0, 1.0), the paper's reference policy (see OfflineLocalizationOptions). The decision is
  // then about the map's coverage, not about the online selection.
  localization::SortieLocalizerOptions localization = OfflineLocalizationOptions();
  // Features for sorties that carry images instead of /features.
  features::ExtractorOptions extractor;
  SessionBuilderOptions session;
  AdjustmentOptions adjustment;
  // The frames of the sortie to use (all by default).
  io::FrameSlice frames;
  // Session name; empty: the sortie file's stem.
  std::string session_name;
  // When not empty, the session is committed under the id "<commit_id>/<kind>" (UpdateKindName:
  // first, rich, observation; map::WriteOptions::commit_id), in its own transaction: a writer that
  // died learns from the map whether, and as what, the session was committed (FindAppliedUpdate),
  // and the same commit is never applied twice.
  std::string commit_id;
  // The steps of the update as they run (none when empty): "load <map>" (UpdateMap), "features
  // <sortie>" (sorties with images), "localize <sortie>" (in frames; it replaces
  // localization.progress), "build session <name>", "adjust session <name>", "commit session" (in
  // rows written).
  ProgressCallback progress;

  static localization::SortieLocalizerOptions OfflineLocalizationOptions();

  bool Check(std::string* why) const;
};

enum class UpdateKind : int32_t {
  kFirst = 0,        // a rich session from ground truth on a map without sessions
  kRich = 1,         // not covered: a rich session
  kObservation = 2,  // covered: an observation session
};

// "first", "rich", "observation".
std::string_view UpdateKindName(UpdateKind kind);

// The coverage decision and what it was made from.
struct UpdateDecision {
  UpdateKind kind = UpdateKind::kRich;
  double rms_prior_m = 0.0;  // NaN when no tracking iteration localized
  double rms_gt_m = 0.0;     // NaN without ground truth (not used for the decision)
  double localized_fraction = 0.0;
  size_t iterations = 0;
  double threshold_m = 0.0;
  double min_localized_fraction = 0.0;
  std::string reason;  // one line, e.g. "rms_prior 0.153 m > threshold 0.100 m"

  map::SessionKind session_kind() const {
    return kind == UpdateKind::kObservation ? map::SessionKind::kObservation : map::SessionKind::kRich;
  }
  // The JSON text stored in SessionInfo::decision.
  std::string ToJson() const;
};

// Observation session when the sortie was localized in at least min_localized_fraction of its
// iterations with rms_prior_m at most threshold_m; rich otherwise (also when rms_prior is NaN:
// no tracking iteration localized). Never returns kFirst. Throws InputError for options that do
// not Check.
UpdateDecision Decide(const localization::SortieLocalization& localization, const UpdateOptions& options);

struct AdjustmentSummary {
  bool ran = false;
  std::string message;  // Ceres's termination message, or why it did not run
  int iterations = 0;
  size_t residuals_existing = 0;  // reprojection residuals of existing (fixed) landmarks
  size_t residuals_new = 0;       // of new landmarks
  size_t residuals_odometry = 0;
  double initial_rms_px = 0.0;  // reprojection RMS over all observations, before and after
  double final_rms_px = 0.0;
  double max_vertex_shift_m = 0.0;  // largest change of a vertex position
  // The re-check after the adjustment: observations beyond the triangulation's reprojection bound
  // are dropped, and new landmarks left with fewer than 2 observations or failing the depth
  // bounds with them.
  size_t dropped_observations = 0;
  size_t dropped_landmarks = 0;
  double seconds = 0.0;
};

// How the vertices of a new rich session were posed in the map frame.
enum class Placement : int32_t {
  kNone = 0,          // an observation session: no vertex
  kLocalization = 1,  // by the offline localization against the map, dead-reckoned where it was lost
  kReference = 2,     // by the sortie's reference trajectory (the first session; a sortie that
                      // localized nowhere but carries one)
  kOdometry = 3,      // localized nowhere and no reference over all its frames: odometry from the
                      // first frame's prior
};

// "none", "localization", "reference", "odometry".
std::string_view PlacementName(Placement placement);

struct UpdateResult {
  UpdateDecision decision;
  Placement placement = Placement::kNone;
  // The version of the snapshot the session was prepared on (its commit's base version).
  map::MapVersion base_version = 0;
  // Set by CommitUpdate: whether the store took the session, and when it did not because the map
  // had moved on since base_version (a rich session, or an observation session that marks a
  // landmark removed since), `stale` with the reason; prepare it again on the current map then.
  bool committed = false;
  bool stale = false;
  std::string stale_reason;
  // The new session and the map version it made (committed only).
  map::SessionId session;
  map::MapVersion version = 0;
  size_t vertices_added = 0;
  // Rich sessions placed by localization: vertices whose pose came from a localization against
  // the map; the others are dead-reckoned.
  size_t vertices_localized = 0;
  size_t landmarks_added = 0;
  size_t landmarks_reobserved = 0;  // existing landmarks with observations (rich) or marks (observation)
  size_t observations_added = 0;    // keypoint observations of the new session
  size_t landmarks_total = 0;       // in the map after the update (committed only)
  SessionBuildStats build;
  AdjustmentSummary adjustment;
  // Rich sessions of sorties with ground truth: RMS of the vertex positions against it, as the
  // localization left them (dead-reckoned where lost) and after the adjustment. NaN otherwise.
  double vertices_rms_gt_before_m = std::numeric_limits<double>::quiet_NaN();
  double vertices_rms_gt_m = std::numeric_limits<double>::quiet_NaN();
  double localize_seconds = 0.0;
  double build_seconds = 0.0;  // features, tracks, triangulation
  double commit_seconds = 0.0;
  double seconds = 0.0;  // PrepareUpdate and CommitUpdate (UpdateMap: with the load)
};

// A session computed on a snapshot of the map, ready to commit.
struct PreparedUpdate {
  // Everything but what the commit decides (committed, stale, session, version, landmarks_total,
  // commit_seconds). Rich sessions: vertices_added, landmarks_added, landmarks_reobserved and
  // observations_added are those of the prepared input.
  UpdateResult result;
  // base_version = the snapshot's version; change = the map::RichSessionInput or
  // map::ObservationSessionInput.
  map::Commit commit;
  size_t snapshot_landmarks = 0;  // landmarks of the snapshot
  // The id CommitUpdate commits it under (UpdateOptions::commit_id and the kind), or empty.
  std::string commit_id;
};

// A session committed under UpdateOptions::commit_id: its kind and the version it made.
struct AppliedUpdate {
  UpdateKind kind = UpdateKind::kRich;
  map::MapVersion version = 0;
};

// The session that `store` holds committed under `commit_id` (UpdateOptions::commit_id), or
// nothing (also for an empty id).
std::optional<AppliedUpdate> FindAppliedUpdate(const map::MapStore& store, const std::string& commit_id);

// Computes the update of `snapshot` with the sortie at `sortie`, without a store: reads it
// (features extracted when it has images), checks its rig against the map
// (localization::CheckSortieRig), localizes it offline and decides; a snapshot without sessions
// gets the first session from the sortie's ground truth. A rich session is posed by the
// localization (frames where it was lost dead-reckoned from the last fix, then adjusted against
// the fixed map); one that localized nowhere by its reference trajectory when it has one (see
// Placement), else by odometry from the first frame's prior, which the reason then says. Throws
// InputError for options that do not Check, a sortie that cannot be read (the reader's errors), a
// rig the map was not built with, a first sortie without ground truth, a rich session from which
// no landmark can be triangulated, or a rich session none of whose frames could be placed in the
// map.
PreparedUpdate PrepareUpdate(const map::Map& snapshot, const std::filesystem::path& sortie,
                             const UpdateOptions& options = {});

// Applies `prepared` to `store` (opened for writing) with map::ApplyCommit and completes its
// result: committed, or stale with the reason (an expected outcome, nothing written). Throws
// InputError for a read-only store and for a commit the store refuses at its own base version or
// whose base version the store has not reached (the snapshot was of another map), and what the
// store throws for errors of its file. `progress` reports the step "commit session".
UpdateResult CommitUpdate(map::MapStore& store, PreparedUpdate prepared, const ProgressCallback& progress = {});

// The result of `prepared` once the map store answered its commit with `outcome` (CommitUpdate,
// or a map store over the mesh) and the map holds `landmarks_total` landmarks afterwards (used
// when applied). Throws InputError for an outcome neither applied nor stale (see CommitUpdate).
UpdateResult CompleteUpdate(PreparedUpdate prepared, const map::CommitOutcome& outcome, size_t landmarks_total);

// PrepareUpdate on the map in `store` (opened for writing), then CommitUpdate: one attempt, whose
// result is stale only when another writer committed in between. Throws what they throw; the
// store is untouched then.
UpdateResult UpdateMap(map::MapStore& store, const std::filesystem::path& sortie, const UpdateOptions& options = {});

// The same on a map file: an existing one is opened for writing; a missing one is created, with
// the first session, only once that session is built, and atomically: the map is written as
// "<map>.creating" and renamed into place once its first session is committed, so an error or a
// process killed at any instant leaves either no map or the whole first version (a leftover
// "<map>.creating" of a killed run is removed by the next).
UpdateResult UpdateMapFile(const std::filesystem::path& map, const std::filesystem::path& sortie,
                           const UpdateOptions& options = {});

}  // namespace perennial::mapping
