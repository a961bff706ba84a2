#include "perennial/map/commit.h"

#include <algorithm>
#include <limits>
#include <set>

#include "applied_commits.h"
#include "payload.h"
#include "perennial/common/error.h"
#include "perennial/map/pb/commit.pb.h"
#include "records_pb.h"
#include "sqlite_db.h"

namespace perennial::map {
namespace {

using internal::FailPayload;
using internal::FromPb;
using internal::ToPb;

constexpr std::string_view kContext = "map commit";

void ToPb(const RichSessionInput& in, pb::RichSession* out) {
  internal::SessionInfoToPb(in.session, out->mutable_session());
  out->mutable_vertices()->Reserve(static_cast<int>(in.vertices.size()));
  for (const NewVertex& v : in.vertices) {
    pb::NewVertex* p = out->add_vertices();
    p->set_stamp_ns(v.stamp_ns);
    ToPb(v.map_from_body, p->mutable_map_from_body());
  }
  out->mutable_landmarks()->Reserve(static_cast<int>(in.landmarks.size()));
  for (const NewLandmark& l : in.landmarks) {
    pb::NewLandmark* p = out->add_landmarks();
    ToPb(l.position_in_map, p->mutable_position_in_map());
    p->set_descriptor_count(l.descriptor_count);
    p->set_descriptors(l.descriptors.data(), l.descriptors.size());
  }
  pb::NewObservations* obs = out->mutable_observations();
  for (const NewObservation& o : in.observations) {
    obs->add_vertex(o.vertex);
    obs->add_camera(o.camera.value());
    obs->add_keypoint(o.keypoint);
    obs->add_x(o.x);
    obs->add_y(o.y);
    obs->add_landmark(o.landmark.is_new() ? int64_t{o.landmark.new_index()}
                                          : o.landmark.existing_id().value());
    obs->add_existing(!o.landmark.is_new());
  }
}

RichSessionInput FromPb(const pb::RichSession& in) {
  RichSessionInput out;
  internal::SessionInfoFromPb(in.session(), "map commit: rich session", &out.session);
  out.vertices.reserve(static_cast<size_t>(in.vertices_size()));
  for (const pb::NewVertex& v : in.vertices()) {
    out.vertices.push_back({v.stamp_ns(), FromPb(v.map_from_body())});
  }
  out.landmarks.reserve(static_cast<size_t>(in.landmarks_size()));
  for (const pb::NewLandmark& l : in.landmarks()) {
    out.landmarks.push_back({FromPb(l.position_in_map()), l.descriptor_count(),
                             std::vector<uint8_t>(l.descriptors().begin(), l.descriptors().end())});
  }
  const pb::NewObservations& obs = in.observations();
  const size_t n = internal::RequireEqualColumns(kContext, "rich session observations",
                                                 {{"vertex", obs.vertex_size()},
                                                  {"camera", obs.camera_size()},
                                                  {"keypoint", obs.keypoint_size()},
                                                  {"x", obs.x_size()},
                                                  {"y", obs.y_size()},
                                                  {"landmark", obs.landmark_size()},
                                                  {"existing", obs.existing_size()}});
  out.observations.reserve(n);
  for (int i = 0; i < static_cast<int>(n); ++i) {
    const int64_t landmark = obs.landmark(i);
    if (!obs.existing(i) && (landmark < 0 || landmark > std::numeric_limits<uint32_t>::max())) {
      FailPayload(kContext, "rich session observation " + std::to_string(i) +
                                " references new landmark index " + std::to_string(landmark));
    }
    out.observations.push_back(
        {obs.vertex(i), CameraIndex(obs.camera(i)), obs.keypoint(i), obs.x(i), obs.y(i),
         obs.existing(i) ? LandmarkRef::Existing(LandmarkId(landmark))
                         : LandmarkRef::New(static_cast<uint32_t>(landmark))});
  }
  return out;
}

void ToPb(const ObservationSessionInput& in, pb::ObservationSession* out) {
  internal::SessionInfoToPb(in.session, out->mutable_session());
  out->mutable_landmark()->Reserve(static_cast<int>(in.marks.size()));
  out->mutable_count()->Reserve(static_cast<int>(in.marks.size()));
  for (const Mark& m : in.marks) {
    out->add_landmark(m.landmark.value());
    out->add_count(m.count);
  }
}

ObservationSessionInput FromPb(const pb::ObservationSession& in) {
  ObservationSessionInput out;
  internal::SessionInfoFromPb(in.session(), "map commit: observation session", &out.session);
  const size_t n =
      internal::RequireEqualColumns(kContext, "observation session marks",
                                    {{"landmark", in.landmark_size()}, {"count", in.count_size()}});
  out.marks.reserve(n);
  for (int i = 0; i < static_cast<int>(n); ++i) {
    out.marks.push_back({LandmarkId(in.landmark(i)), in.count(i)});
  }
  return out;
}

Removal FromPb(const pb::Removal& in) {
  Removal out;
  out.description = in.description();
  out.landmarks.reserve(static_cast<size_t>(in.landmarks_size()));
  for (const int64_t id : in.landmarks()) {
    if (id < 0)
      FailPayload(kContext, "the removal lists invalid landmark id " + std::to_string(id));
    out.landmarks.emplace_back(id);
  }
  std::vector<LandmarkId> sorted = out.landmarks;
  std::sort(sorted.begin(), sorted.end());
  if (const auto dup = std::adjacent_find(sorted.begin(), sorted.end()); dup != sorted.end()) {
    FailPayload(kContext, "the removal lists landmark " + std::to_string(dup->value()) + " twice");
  }
  return out;
}

// Runs one of the store's input checks, as an error of the commit.
template <typename Input>
void CheckInput(void (*check)(const Input&), const Input& input) {
  try {
    check(input);
  } catch (const InputError& e) {
    FailPayload(kContext, e.what());
  }
}

std::string Stale(const std::string& what, MapVersion base, MapVersion current) {
  return what + " was computed on version " + std::to_string(base) + ", the map is at version " +
         std::to_string(current);
}

}  // namespace

CommitAlreadyAppliedError::CommitAlreadyAppliedError(const std::string& commit_id, MapVersion version)
    : Error("commit " + commit_id + " was applied already, as version " + std::to_string(version)),
      commit_id_(commit_id),
      version_(version) {}

namespace {

CommitOutcome AlreadyApplied(const CommitAlreadyAppliedError& e) {
  CommitOutcome outcome;
  outcome.applied = true;
  outcome.already_applied = true;
  outcome.version = e.version();
  return outcome;
}

}  // namespace

namespace internal {

std::optional<MapVersion> FindCommitId(Db* db, const std::string& commit_id) {
  if (commit_id.empty()) return std::nullopt;
  Statement s(db, "SELECT value FROM meta WHERE key = ?");
  const std::string key = "applied_commit:" + commit_id;
  s.Bind(1, std::string_view(key));
  if (!s.Step()) return std::nullopt;
  return s.Int(0);
}

void RecordCommitId(Db* db, const std::string& commit_id, MapVersion stored_version) {
  if (commit_id.empty()) return;
  if (const std::optional<MapVersion> made = FindCommitId(db, commit_id)) {
    throw CommitAlreadyAppliedError(commit_id, *made);
  }
  if (sqlite3_get_autocommit(db->handle()) != 0) return;  // no transaction: nothing is written
  const std::string key = "applied_commit:" + commit_id;
  Statement s(db, "INSERT INTO meta (key, value) VALUES (?, ?)");
  s.Bind(1, std::string_view(key));
  s.Bind(2, stored_version + 1);
  s.Run();
}

}  // namespace internal

std::string EncodeCommit(const Commit& commit) {
  pb::Commit c;
  c.set_base_version(commit.base_version);
  if (const auto* rich = std::get_if<RichSessionInput>(&commit.change)) {
    ToPb(*rich, c.mutable_rich_session());
  } else if (const auto* obs = std::get_if<ObservationSessionInput>(&commit.change)) {
    ToPb(*obs, c.mutable_observation_session());
  } else {
    const Removal& removal = std::get<Removal>(commit.change);
    pb::Removal* r = c.mutable_removal();
    r->mutable_landmarks()->Reserve(static_cast<int>(removal.landmarks.size()));
    for (const LandmarkId id : removal.landmarks) r->add_landmarks(id.value());
    r->set_description(removal.description);
  }
  return internal::Wrap(pb::PAYLOAD_KIND_COMMIT, c);
}

Commit DecodeCommit(std::string_view bytes) {
  pb::Commit c;
  internal::Unwrap(bytes, pb::PAYLOAD_KIND_COMMIT, &c);
  Commit out;
  out.base_version = c.base_version();
  if (out.base_version < 0) {
    FailPayload(kContext, "negative base version " + std::to_string(out.base_version));
  }
  switch (c.change_case()) {
    case pb::Commit::kRichSession: {
      RichSessionInput rich = FromPb(c.rich_session());
      CheckInput(&CheckRichSessionInput, rich);
      out.change = std::move(rich);
      break;
    }
    case pb::Commit::kObservationSession: {
      ObservationSessionInput obs = FromPb(c.observation_session());
      CheckInput(&CheckObservationSessionInput, obs);
      out.change = std::move(obs);
      break;
    }
    case pb::Commit::kRemoval:
      out.change = FromPb(c.removal());
      break;
    case pb::Commit::CHANGE_NOT_SET:
      FailPayload(kContext,
                  "no change: neither a rich session, an observation session nor a removal");
  }
  return out;
}

CommitOutcome ApplyCommit(MapStore& store, const Commit& commit, const WriteOptions& options) {
  const MapVersion base = commit.base_version;
  CommitOutcome outcome;
  outcome.version = store.version();
  if (base > outcome.version) {
    outcome.reason = "the commit was computed on version " + std::to_string(base) +
                     ", which this map (at version " + std::to_string(outcome.version) +
                     ") has not reached";
    return outcome;
  }
  WriteOptions write = options;
  write.expected_version.reset();
  if (const auto* obs = std::get_if<ObservationSessionInput>(&commit.change)) {
    try {
      const ObservationSessionIds ids = store.AddObservationSession(*obs, write);
      outcome.applied = true;
      outcome.stale = ids.version != base + 1;
      outcome.version = ids.version;
      outcome.session = ids.session;
    } catch (const CommitAlreadyAppliedError& e) {
      return AlreadyApplied(e);
    } catch (const MissingLandmarkError& e) {
      // At its own base version, a mark of a landmark the map lacks is a bad commit.
      outcome.version = store.version();
      if (outcome.version == base) throw;
      outcome.stale = true;
      outcome.reason =
          Stale("observation session '" + obs->session.name + "'", base, outcome.version) +
          ", which no longer holds landmark " + std::to_string(e.landmark().value()) +
          " (one it marks)";
    }
    return outcome;
  }
  // Rich sessions and removals are only valid on the version they were computed on.
  write.expected_version = base;
  const auto* rich = std::get_if<RichSessionInput>(&commit.change);
  const auto* removal = std::get_if<Removal>(&commit.change);
  try {
    if (rich != nullptr) {
      const RichSessionIds ids = store.AddRichSession(*rich, write);
      outcome.version = ids.version;
      outcome.session = ids.session;
    } else {
      outcome.version = store.RemoveLandmarks(
          std::set<LandmarkId>(removal->landmarks.begin(), removal->landmarks.end()),
          removal->description, write);
    }
    outcome.applied = true;
  } catch (const CommitAlreadyAppliedError& e) {
    return AlreadyApplied(e);
  } catch (const StaleVersionError& e) {
    outcome.stale = true;
    outcome.version = e.actual();
    const std::string what =
        rich != nullptr ? "rich session '" + rich->session.name + "'"
                        : "removal of " + std::to_string(removal->landmarks.size()) + " landmarks";
    outcome.reason = Stale(what, base, e.actual()) + ": prepare it again on the current map";
  }
  return outcome;
}

}  // namespace perennial::map
