// The map update on the simulator's quick scenario (a midday, an afternoon and a night traversal of
// one street): the first sortie makes a new map, a sortie in similar light is an observation
// session, the night sortie a rich session that the night then localizes against; bad input leaves
// the store untouched. Plus the decision rule on its own and `perennial ingest`.
#include "perennial/mapping/map_update.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/io/recording.h"
#include "perennial/io/sortie.h"
#include "perennial/map/invariants.h"
#include "perennial/map/map_store.h"
#include "perennial/msg/rig_conversion.h"
#include "perennial/sim/scenario.h"
#include "perennial/testing/command.h"
#include "perennial/testing/data.h"
#include "perennial/testing/suite_set_up.h"

namespace perennial::mapping {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::RunCommand;
using testing::ShellQuote;

// ---- the decision rule

localization::SortieLocalization FakeRun(size_t iterations, size_t localized, double rms_prior_m) {
  localization::SortieLocalization run;
  run.iterations.resize(iterations);
  run.localized = localized;
  run.rms_prior_m = rms_prior_m;
  run.rms_gt_m = std::numeric_limits<double>::quiet_NaN();
  return run;
}

TEST(Decide, CoveredSortiesAreObservationSessions) {
  const UpdateOptions options;
  const UpdateDecision d = Decide(FakeRun(100, 100, 0.04), options);
  EXPECT_EQ(d.kind, UpdateKind::kObservation) << d.reason;
  EXPECT_EQ(d.session_kind(), map::SessionKind::kObservation);
  EXPECT_DOUBLE_EQ(d.rms_prior_m, 0.04);
  EXPECT_DOUBLE_EQ(d.localized_fraction, 1.0);
  EXPECT_DOUBLE_EQ(d.threshold_m, 0.10);
  // At the threshold itself the map still covers the sortie ("above the threshold" is rich).
  EXPECT_EQ(Decide(FakeRun(100, 95, 0.10), options).kind, UpdateKind::kObservation);
}

TEST(Decide, ImpreciseLostOrUnlocalizedSortiesAreRich) {
  const UpdateOptions options;
  const UpdateDecision imprecise = Decide(FakeRun(100, 100, 0.1001), options);
  EXPECT_EQ(imprecise.kind, UpdateKind::kRich);
  EXPECT_NE(imprecise.reason.find("threshold"), std::string::npos) << imprecise.reason;
  // Precise where it localized, but lost in a fifth of the frames.
  const UpdateDecision lost = Decide(FakeRun(100, 80, 0.02), options);
  EXPECT_EQ(lost.kind, UpdateKind::kRich);
  EXPECT_DOUBLE_EQ(lost.localized_fraction, 0.8);
  EXPECT_EQ(Decide(FakeRun(100, 0, std::numeric_limits<double>::quiet_NaN()), options).kind, UpdateKind::kRich);
  EXPECT_EQ(Decide(FakeRun(0, 0, std::numeric_limits<double>::quiet_NaN()), options).kind, UpdateKind::kRich);

  UpdateOptions loose;
  loose.threshold_m = 0.2;
  loose.min_localized_fraction = 0.5;
  EXPECT_EQ(Decide(FakeRun(100, 80, 0.15), loose).kind, UpdateKind::kObservation);
}

TEST(Decide, TheDecisionIsRecordedAsJson) {
  const UpdateDecision d = Decide(FakeRun(50, 40, 0.3), UpdateOptions{});
  const json j = json::parse(d.ToJson());
  EXPECT_EQ(j.at("kind"), "rich");
  EXPECT_DOUBLE_EQ(j.at("rms_prior_m").get<double>(), 0.3);
  EXPECT_DOUBLE_EQ(j.at("localized_fraction").get<double>(), 0.8);
  EXPECT_EQ(j.at("iterations"), 50);
  EXPECT_TRUE(j.at("rms_gt_m").is_null());
  EXPECT_EQ(j.at("reason"), d.reason);
}

TEST(Decide, BadOptionsAreRefused) {
  std::string why;
  UpdateOptions o;
  EXPECT_TRUE(o.Check(&why)) << why;
  o.threshold_m = 0.0;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("threshold_m"), std::string::npos);
  EXPECT_THROW(Decide(FakeRun(10, 10, 0.01), o), InputError);
  o = UpdateOptions{};
  o.min_localized_fraction = 1.5;
  EXPECT_FALSE(o.Check(&why));
  o = UpdateOptions{};
  o.adjustment.huber_px = -1.0;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("huber_px"), std::string::npos);
}

TEST(Decide, OfflineLocalizationUsesEveryCandidate) {
  const localization::SortieLocalizerOptions o = UpdateOptions::OfflineLocalizationOptions();
  EXPECT_EQ(o.selector.ranker.function, localization::RankingFunction::kF0);
  EXPECT_DOUBLE_EQ(o.selector.ranker.selection.selection_ratio, 1.0);
}

// ---- the update on simulated sorties

std::string FileBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

map::Map LoadMap(const fs::path& path) {
  return map::MapStore::Open(path, map::OpenMode::kReadOnly).Load();
}

// Progress is reported only to a callback, which these options leave empty.
UpdateOptions QuietOptions() { return UpdateOptions{}; }

// The quick scenario, simulated once per suite; if that (or the rest of a suite's set-up) fails,
// every test of the suite fails with its error (testing::SuiteSetUp).
class Simulated : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { set_up_.Run(&Simulate); }
  // Throws when `perennial simulate` fails, so that MapUpdate's set-up stops there too.
  static void Simulate() {
    dir_ = new fs::path(fs::temp_directory_path() / ("perennial_map_update_" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    const auto sim = RunCommand(ShellQuote(testing::PerennialBin().string()) +
                                " simulate --scenario quick --seed 1 --quiet --out " + ShellQuote((*dir_ / "sim").string()));
    if (sim.exit_code != 0) throw std::runtime_error("perennial simulate failed: " + sim.err);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    dir_ = nullptr;
  }
  void SetUp() override { set_up_.Check(); }
  static fs::path Sortie(const std::string& prefix) {
    for (const auto& e : fs::directory_iterator(*dir_ / "sim")) {
      if (e.path().filename().string().rfind(prefix, 0) == 0) return e.path();
    }
    return {};
  }
  // A small map of the first 40 midday frames (about 40 m of the street).
  static fs::path SmallMap(const std::string& name) {
    UpdateOptions options = QuietOptions();
    options.frames = io::ParseFrameSlice("0:40");
    const fs::path path = *dir_ / name;
    UpdateMapFile(path, Sortie("sortie_00"), options);
    return path;
  }
  static testing::SuiteSetUp set_up_;  // of the suite now running (Simulated or MapUpdate)
  static fs::path* dir_;
};
testing::SuiteSetUp Simulated::set_up_;
fs::path* Simulated::dir_ = nullptr;

// The sequence midday (first), afternoon (observation), dusk at a 2 cm threshold (rich), night
// (rich), and the night on a copy of the daylight map, run once per suite.
class MapUpdate : public Simulated {
 protected:
  static void SetUpTestSuite() {
    set_up_.Run([] {
      Simulate();
      UpdateInSequence();
    });
  }
  static void UpdateInSequence() {
    state_ = new State;
    State& s = *state_;
    s.map_path = *dir_ / "map.db";
    const UpdateOptions options = QuietOptions();
    s.first = UpdateMapFile(s.map_path, Sortie("sortie_00"), options);
    s.after_first = LoadMap(s.map_path);
    s.afternoon = UpdateMapFile(s.map_path, Sortie("sortie_01"), options);
    s.after_afternoon = LoadMap(s.map_path);
    // The night, added to a map of daylight only: not one frame localizes, so nothing ties the
    // session to the map and it is posed by its reference trajectory, as the first session is.
    fs::copy_file(s.map_path, *dir_ / "daylight.db");
    s.lost_night = UpdateMapFile(*dir_ / "daylight.db", Sortie("sortie_04"), options);
    s.lost_night_map = LoadMap(*dir_ / "daylight.db");
    // Dusk is covered at the paper's 10 cm; at a stricter 2 cm it becomes a rich session that
    // re-observes the daylight landmarks it localized with, like the paper's rich sessions at
    // dusk (17:15 to 17:43) that bridge day and night.
    UpdateOptions strict = options;
    strict.threshold_m = 0.02;
    s.dusk = UpdateMapFile(s.map_path, Sortie("sortie_03"), strict);
    s.after_dusk = LoadMap(s.map_path);
    s.night = UpdateMapFile(s.map_path, Sortie("sortie_04"), options);
    s.after_night = LoadMap(s.map_path);
    const io::Sortie night = io::ReadSortie(Sortie("sortie_04"), {});
    const localization::SortieLocalizerOptions localize = options.localization;
    s.night_before = localization::LocalizeSortie(s.after_dusk, night, localize);
    s.night_again = localization::LocalizeSortie(s.after_night, night, localize);
    std::printf("first: %zu vertices, %zu landmarks (%.1f s)\n", s.first.vertices_added, s.first.landmarks_added,
                s.first.seconds);
    Print("afternoon", s.afternoon);
    Print("lost night", s.lost_night);
    Print("dusk (2 cm)", s.dusk);
    Print("night", s.night);
    std::printf("night again: rms_prior %.4f m, localized %.3f, rms_gt %.4f m\n", s.night_again.rms_prior_m,
                s.night_again.localized_fraction(), s.night_again.rms_gt_m);
  }
  static void Print(const char* what, const UpdateResult& r) {
    const AdjustmentSummary& a = r.adjustment;
    std::printf(
        "%s: %s, rms_prior %.4f m, rms_gt %.4f m, localized %.3f; +%zu landmarks, %zu re-observed, %zu marks; adjustment %.3f -> "
        "%.3f px in %d iterations (%zu existing, %zu new, %zu odometry residuals), vertices vs ground truth %.4f -> "
        "%.4f m, dropped %zu observations / %zu landmarks; %.1f s (localize %.1f, build %.1f, adjust %.1f, commit "
        "%.2f)\n",
        what, std::string(UpdateKindName(r.decision.kind)).c_str(), r.decision.rms_prior_m, r.decision.rms_gt_m,
        r.decision.localized_fraction, r.landmarks_added, r.landmarks_reobserved,
        r.decision.kind == UpdateKind::kObservation ? r.landmarks_reobserved : size_t{0}, a.initial_rms_px,
        a.final_rms_px, a.iterations, a.residuals_existing, a.residuals_new, a.residuals_odometry,
        r.vertices_rms_gt_before_m, r.vertices_rms_gt_m, a.dropped_observations, a.dropped_landmarks, r.seconds,
        r.localize_seconds, r.build_seconds, a.seconds, r.commit_seconds);
  }
  static void TearDownTestSuite() {
    delete state_;
    state_ = nullptr;
    Simulated::TearDownTestSuite();
  }
  struct State {
    fs::path map_path;
    UpdateResult first, afternoon, lost_night, dusk, night;
    map::Map after_first, after_afternoon, lost_night_map, after_dusk, after_night;
    localization::SortieLocalization night_before, night_again;
  };
  static State* state_;
};
MapUpdate::State* MapUpdate::state_ = nullptr;

TEST_F(MapUpdate, TheFirstSortieMakesANewMapFromItsGroundTruth) {
  const State& s = *state_;
  EXPECT_EQ(s.first.decision.kind, UpdateKind::kFirst);
  const map::Map& m = s.after_first;
  ASSERT_EQ(m.sessions().size(), 1u);
  const map::Session& session = m.sessions()[0];
  EXPECT_EQ(session.kind, map::SessionKind::kRich);
  EXPECT_EQ(session.name, Sortie("sortie_00").stem().string());
  EXPECT_EQ(json::parse(session.decision).at("kind"), "first");
  const io::Sortie sortie = io::ReadSortie(Sortie("sortie_00"), {});
  EXPECT_EQ(session.conditions.at(std::string(msg::kRigCondition)), msg::RigLayout(sortie.rig_message));
  EXPECT_EQ(m.vertices().size(), sortie.frames.size());
  EXPECT_EQ(s.first.vertices_added, sortie.frames.size());
  EXPECT_GT(m.landmarks().size(), 100u);
  EXPECT_EQ(s.first.landmarks_total, m.landmarks().size());
  // Ground-truth poses: the vertices are where the vehicle was.
  for (size_t k = 0; k < m.vertices().size(); ++k) {
    const auto gt = sortie.GroundTruthAt(m.vertices()[k].stamp_ns);
    ASSERT_TRUE(gt);
    EXPECT_LT((gt->translation - m.vertices()[k].map_from_body.translation).norm(), 1e-6);
  }
}

TEST_F(MapUpdate, ASortieInSimilarLightIsAnObservationSession) {
  const State& s = *state_;
  ASSERT_EQ(s.afternoon.decision.kind, UpdateKind::kObservation) << s.afternoon.decision.reason;
  EXPECT_LE(s.afternoon.decision.rms_prior_m, 0.10);
  const map::Map& before = s.after_first;
  const map::Map& after = s.after_afternoon;
  // Nothing but the session and its marks.
  EXPECT_EQ(after.landmarks().size(), before.landmarks().size());
  EXPECT_EQ(after.vertices().size(), before.vertices().size());
  EXPECT_EQ(after.observations().size(), before.observations().size());
  EXPECT_EQ(s.afternoon.landmarks_added, 0u);
  EXPECT_EQ(s.afternoon.version, before.version() + 1);
  ASSERT_EQ(after.sessions().size(), 2u);
  const map::Session* session = after.FindSession(s.afternoon.session);
  ASSERT_NE(session, nullptr);
  EXPECT_EQ(session->kind, map::SessionKind::kObservation);
  EXPECT_EQ(json::parse(session->decision).at("kind"), "observation");
  ASSERT_GT(after.marks().size(), 0u);
  EXPECT_EQ(after.marks().size(), s.afternoon.landmarks_reobserved);
  // Z_l of every marked landmark grew by the new session; the others did not change.
  std::set<int64_t> marked;
  for (const map::ObservationMark& mark : after.marks()) {
    EXPECT_EQ(mark.session, s.afternoon.session);
    EXPECT_GE(mark.count, 1u);
    marked.insert(mark.landmark.value());
  }
  for (uint32_t i = 0; i < after.landmarks().size(); ++i) {
    const auto z = after.SessionsObserving(i);
    const auto z_before = before.SessionsObserving(before.LandmarkIndex(after.landmarks()[i].id));
    const bool is_marked = marked.count(after.landmarks()[i].id.value()) > 0;
    EXPECT_EQ(z.size(), z_before.size() + (is_marked ? 1 : 0));
  }
  // A well covered sortie sees a large part of the map again.
  EXPECT_GT(marked.size(), after.landmarks().size() / 4);
}

TEST_F(MapUpdate, TheNightSortieIsARichSessionThatReobservesTheMap) {
  const State& s = *state_;
  ASSERT_EQ(s.night.decision.kind, UpdateKind::kRich) << s.night.decision.reason;
  const map::Map& before = s.after_dusk;
  const map::Map& after = s.after_night;
  map::CheckInvariants(after);
  const io::Sortie sortie = io::ReadSortie(Sortie("sortie_04"), {});
  EXPECT_EQ(s.night.vertices_added, sortie.frames.size());
  EXPECT_EQ(after.vertices().size(), before.vertices().size() + s.night.vertices_added);
  EXPECT_GT(s.night.landmarks_added, 0u);
  EXPECT_EQ(after.landmarks().size(), before.landmarks().size() + s.night.landmarks_added);
  EXPECT_EQ(s.night.landmarks_total, after.landmarks().size());
  const map::Session* session = after.FindSession(s.night.session);
  ASSERT_NE(session, nullptr);
  EXPECT_EQ(session->kind, map::SessionKind::kRich);
  const json decision = json::parse(session->decision);
  EXPECT_EQ(decision.at("kind"), "rich");
  EXPECT_EQ(session->conditions.at(std::string(msg::kRigCondition)), msg::RigLayout(sortie.rig_message));

  // Existing landmarks seen again have observations of the new session (their Z_l holds it), and
  // they did not move: the adjustment holds the map fixed.
  ASSERT_GT(s.night.landmarks_reobserved, 0u);
  size_t reobserved = 0;
  for (uint32_t i = 0; i < after.landmarks().size(); ++i) {
    const map::Landmark& l = after.landmarks()[i];
    if (l.created_by == s.night.session) continue;
    const map::Landmark* old = before.FindLandmark(l.id);
    ASSERT_NE(old, nullptr);
    EXPECT_EQ(l.position_in_map, old->position_in_map);
    const auto z = after.SessionsObserving(i);
    if (std::find(z.begin(), z.end(), s.night.session) != z.end()) ++reobserved;
  }
  EXPECT_EQ(reobserved, s.night.landmarks_reobserved);

  EXPECT_GT(s.night.adjustment.residuals_existing, 0u);
  // Every stored observation of the session passes the triangulation's reprojection bound.
  const TriangulationOptions triangulation;
  for (const map::Observation& o : after.observations()) {
    const map::Vertex* v = after.FindVertex(o.vertex);
    ASSERT_NE(v, nullptr);
    if (v->session != s.night.session) continue;
    const geometry::RigCamera& camera = sortie.rig.at(static_cast<size_t>(o.camera.value()));
    const Eigen::Vector3d in_camera = (v->map_from_body * camera.body_from_camera).Inverse() *
                                      after.FindLandmark(o.landmark)->position_in_map;
    const geometry::Projection p = camera.camera.Project(in_camera);
    ASSERT_TRUE(p.pixel.allFinite());
    EXPECT_LE((p.pixel - Eigen::Vector2d(o.x, o.y)).norm(), triangulation.max_reprojection_px + 1e-6);
  }
}

TEST_F(MapUpdate, AStricterThresholdMakesTheDuskARichSession) {
  const State& s = *state_;
  ASSERT_EQ(s.dusk.decision.kind, UpdateKind::kRich) << s.dusk.decision.reason;
  EXPECT_GT(s.dusk.decision.rms_prior_m, 0.02);
  EXPECT_DOUBLE_EQ(json::parse(s.after_dusk.FindSession(s.dusk.session)->decision).at("threshold_m").get<double>(),
                   0.02);
  EXPECT_GT(s.dusk.landmarks_added, 0u);
  EXPECT_GT(s.dusk.landmarks_reobserved, 0u);
  map::CheckInvariants(s.after_dusk);
}

// Against a daylight map the night localizes (almost) nowhere: one frame of 187, tracked from
// its dead-reckoned prior. Posed from it by odometry the session drifts away from the map's frame
// (0.33 m RMS), so it is posed by its reference trajectory (the vehicle's GNSS/INS, decimetres off
// the frame the first session was posed in): its frames are farther from a localized frame than
// max_dead_reckoned_m.
TEST_F(MapUpdate, TheNightOfADaylightMapIsARichSessionPosedByItsReferenceTrajectory) {
  const State& s = *state_;
  ASSERT_EQ(s.lost_night.decision.kind, UpdateKind::kRich);
  EXPECT_LT(s.lost_night.decision.localized_fraction, 0.05);
  EXPECT_EQ(s.lost_night.placement, Placement::kReference);
  EXPECT_NE(s.lost_night.decision.reason.find("reference trajectory"), std::string::npos) << s.lost_night.decision.reason;
  EXPECT_GT(s.lost_night.landmarks_added, 0u);
  EXPECT_EQ(s.lost_night.vertices_added, s.night.vertices_added);
  // The vertices are the reference poses (GNSS/INS), off the truth by the reference's smooth error:
  // at most 2.45 sigma per axis (sim::ReferenceOptions, three unit-variance sinusoids), so within
  // 2.45 sqrt(3) position_std_m, and not the truth itself.
  const double reference_std = sim::ReferenceOptions{}.position_std_m;
  EXPECT_LE(s.lost_night.vertices_rms_gt_m, 3.0 * std::sqrt(2.0 / 3.0) * std::sqrt(3.0) * reference_std);
  EXPECT_GT(s.lost_night.vertices_rms_gt_m, 0.01 * reference_std);
  EXPECT_FALSE(s.lost_night.adjustment.ran);
  map::CheckInvariants(s.lost_night_map);
  // A rich session that did localize is posed by its localization.
  EXPECT_EQ(s.night.placement, Placement::kLocalization);
  EXPECT_GT(s.night.vertices_localized, 0u);
}

// The adjustment is worth it where ground truth can tell: the vertices end closer to where the
// vehicle was than the localization (dead-reckoned where lost) left them.
TEST_F(MapUpdate, TheAdjustmentBringsTheVerticesCloserToTheTruth) {
  const State& s = *state_;
  for (const UpdateResult* r : {&s.dusk, &s.night}) {
    const AdjustmentSummary& a = r->adjustment;
    EXPECT_TRUE(a.ran) << a.message;
    ASSERT_TRUE(std::isfinite(r->vertices_rms_gt_before_m));
    EXPECT_LT(r->vertices_rms_gt_m, r->vertices_rms_gt_before_m);
    // Huber weights down the worst keypoints, so the plain RMS over all of them can rise a little
    // while the robust cost falls; a tenth is far more than that and far less than a diverged solve.
    EXPECT_LE(a.final_rms_px, 1.1 * a.initial_rms_px);
  }
  // Anchored by the re-observed landmarks, the night's vertices reach the precision the coverage
  // criterion asks of a localization (the paper's 10 cm), which its dead-reckoned stretches miss.
  EXPECT_LT(s.night.vertices_rms_gt_m, UpdateOptions{}.threshold_m);
}

TEST_F(MapUpdate, AfterTheRichSessionTheNightLocalizesBetter) {
  const State& s = *state_;
  const UpdateDecision& before = s.night.decision;
  const localization::SortieLocalization& again = s.night_again;
  EXPECT_GE(again.localized_fraction(), before.localized_fraction);
  const bool more_localized = again.localized_fraction() > before.localized_fraction + 0.01;
  const bool more_precise = !std::isfinite(before.rms_prior_m) || again.rms_prior_m < before.rms_prior_m;
  EXPECT_TRUE(more_localized || more_precise)
      << "before: " << before.reason << "; after: rms " << again.rms_prior_m << " localized "
      << again.localized_fraction();
  // Where ground truth can tell, the poses are truly better, not only more consistent with the
  // odometry: on the frames both localize (the RMS over all localized frames compares different
  // frames once more of the hard ones localize), and no frame is reported localized wrongly.
  // (The 10 cm criterion is still missed: the simulated night has 13-25 inliers per frame along
  // the first 40 m of the street, and those frames keep the RMS above it even against the night's
  // own landmarks; see the report of the suite's set-up.)
  const localization::SortieLocalization& first = s.night_before;
  ASSERT_EQ(first.iterations.size(), again.iterations.size());
  EXPECT_EQ(first.localized_fraction(), before.localized_fraction);  // the update's own localization
  double before_sq = 0.0, again_sq = 0.0;
  size_t common = 0;
  for (size_t i = 0; i < again.iterations.size(); ++i) {
    const localization::SortieIteration& a = first.iterations[i];
    const localization::SortieIteration& b = again.iterations[i];
    if (!a.result.localized || !b.result.localized || !a.ground_truth) continue;
    before_sq += (a.result.map_from_body.translation - a.ground_truth->translation).squaredNorm();
    again_sq += (b.result.map_from_body.translation - b.ground_truth->translation).squaredNorm();
    ++common;
  }
  ASSERT_GT(common, again.iterations.size() / 2);
  EXPECT_LT(again_sq, before_sq) << common << " frames localized by both: rms_gt " << std::sqrt(before_sq / common)
                                 << " -> " << std::sqrt(again_sq / common) << " m";
  EXPECT_EQ(first.false_localized, std::optional<size_t>(0));
  EXPECT_EQ(again.false_localized, std::optional<size_t>(0));
}

TEST_F(Simulated, ASortieOfAnotherRigIsRefusedAndTheMapIsUnchanged) {
  const fs::path map_path = SmallMap("rig.db");
  // A hand-written recording: the night sortie's features under a rig with a wider first camera.
  const io::Sortie night = io::ReadSortie(Sortie("sortie_04"), io::ParseFrameSlice("0:5"));
  msg::RigDescription rig = night.rig_message;
  rig.cameras[0].width += 64;
  const fs::path other = *dir_ / "other_rig.mcap";
  {
    io::RecordingWriter writer = io::RecordingWriter::Open(other);
    writer.Write(io::topics::kRig, rig, "state");
    for (const io::SortieFrame& f : night.frames) writer.Write(io::topics::kFeatures, f.features);
    writer.Close();
  }
  const std::string bytes = FileBytes(map_path);
  const map::MapVersion version = LoadMap(map_path).version();
  try {
    UpdateMapFile(map_path, other, QuietOptions());
    ADD_FAILURE() << "a sortie of another rig was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("rig"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("other_rig.mcap"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(FileBytes(map_path) == bytes) << "the map file changed";
  EXPECT_EQ(map::MapStore::Open(map_path, map::OpenMode::kReadOnly).version(), version);
}

// A sortie that localizes nowhere and whose reference trajectory ends after its first frames
// cannot be posed by it: it is placed by odometry from the first frame's prior, and the decision
// says that its landmarks carry the odometry's drift.
TEST_F(Simulated, ALostSortieWithoutAWholeReferenceIsPlacedByOdometryAndSaysSo) {
  const fs::path map_path = SmallMap("odometry.db");
  const io::Sortie night = io::ReadSortie(Sortie("sortie_04"), io::ParseFrameSlice("0:60"));
  ASSERT_FALSE(night.odometry.empty());
  const fs::path short_reference = *dir_ / "night_short_reference.mcap";
  {
    io::RecordingWriter writer = io::RecordingWriter::Open(short_reference);
    writer.Write(io::topics::kRig, night.rig_message, "state");
    for (const msg::WheelOdometry& o : night.odometry) writer.Write(io::topics::kWheelOdometry, o);
    for (size_t k = 0; k < 3; ++k) {
      const geometry::Rigid3d pose = *night.GroundTruthAt(night.frames[k].stamp_ns);
      msg::PoseStamped p;
      p.header.stamp_ns = night.frames[k].stamp_ns;
      p.pose.position = pose.translation;
      p.pose.orientation = pose.rotation;
      writer.Write(io::topics::kGroundTruthPose, p);
    }
    for (const io::SortieFrame& f : night.frames) writer.Write(io::topics::kFeatures, f.features);
    writer.Close();
  }
  const UpdateResult r = UpdateMapFile(map_path, short_reference, QuietOptions());
  ASSERT_EQ(r.decision.kind, UpdateKind::kRich) << r.decision.reason;
  EXPECT_EQ(r.decision.localized_fraction, 0.0);
  EXPECT_EQ(r.placement, Placement::kOdometry);
  EXPECT_EQ(r.vertices_localized, 0u);
  EXPECT_NE(r.decision.reason.find("odometry's drift"), std::string::npos) << r.decision.reason;
  EXPECT_GT(r.landmarks_added, 0u);
  // The reason is stored with the session.
  const map::Map after = LoadMap(map_path);
  EXPECT_NE(after.FindSession(r.session)->decision.find("odometry's drift"), std::string::npos);
  map::CheckInvariants(after);
}

TEST_F(Simulated, ACorruptSortieLeavesTheMapUnchanged) {
  const fs::path map_path = SmallMap("corrupt.db");
  const std::string sortie = FileBytes(Sortie("sortie_01"));
  // A file that does not start as an MCAP file.
  const fs::path corrupt = *dir_ / "corrupt.mcap";
  std::ofstream(corrupt, std::ios::binary) << ("NOT-MCAP" + sortie.substr(8));
  // A vehicle whose logger died half-way: the MCAP reader could recover the first half, but a
  // sortie is never taken in part (it would be ingested as a shorter, complete one).
  const fs::path truncated = *dir_ / "half.mcap";
  std::ofstream(truncated, std::ios::binary) << sortie.substr(0, sortie.size() / 2);
  const std::string bytes = FileBytes(map_path);
  EXPECT_THROW(UpdateMapFile(map_path, corrupt, QuietOptions()), Error);
  EXPECT_THROW(UpdateMapFile(map_path, *dir_ / "missing.mcap", QuietOptions()), Error);
  try {
    UpdateMapFile(map_path, truncated, QuietOptions());
    ADD_FAILURE() << "a truncated sortie was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("half.mcap"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(FileBytes(map_path) == bytes) << "the map file changed";
  // `perennial ingest` says so and fails.
  const auto ingest = RunCommand(ShellQuote(testing::PerennialBin().string()) + " ingest --quiet --map " +
                                 ShellQuote(map_path.string()) + " --sortie " + ShellQuote(truncated.string()));
  EXPECT_EQ(ingest.exit_code, 1) << ingest.out;
  EXPECT_NE(ingest.err.find("half.mcap"), std::string::npos) << ingest.err;
  EXPECT_NE(ingest.err.find("truncated"), std::string::npos) << ingest.err;
  EXPECT_TRUE(FileBytes(map_path) == bytes) << "the map file changed";
  // A new map is not created from a sortie that fails.
  const fs::path fresh = *dir_ / "fresh.db";
  EXPECT_THROW(UpdateMapFile(fresh, corrupt, QuietOptions()), Error);
  EXPECT_THROW(UpdateMapFile(fresh, truncated, QuietOptions()), InputError);
  EXPECT_FALSE(fs::exists(fresh));
  EXPECT_FALSE(fs::exists(fresh.string() + ".creating"));
}

// A new map is made aside and renamed into place once its first session is committed, so a map
// file that exists is always whole (bench/chaos kills the ingest during the creation too); what
// a killed creation left aside is cleared by the next.
TEST_F(Simulated, ANewMapAppearsWholeAndWhatAKilledCreationLeftIsCleared) {
  const fs::path path = *dir_ / "created.db";
  const fs::path creating = path.string() + ".creating";
  {
    std::ofstream junk(creating);
    junk << "the first page of a map whose creation was killed";
  }
  std::ofstream(creating.string() + "-wal") << "and its log";
  UpdateOptions options = QuietOptions();
  options.frames = io::ParseFrameSlice("0:20");
  bool aside = false;
  options.progress = [&](std::string_view phase, uint64_t, uint64_t) {
    if (phase == "commit session" && !fs::exists(path) && fs::exists(creating)) aside = true;
  };
  const UpdateResult r = UpdateMapFile(path, Sortie("sortie_00"), options);
  EXPECT_TRUE(aside) << "the first session should be committed into " << creating << " before " << path << " exists";
  EXPECT_EQ(r.version, 1);
  EXPECT_FALSE(fs::exists(creating));
  EXPECT_FALSE(fs::exists(creating.string() + "-wal"));
  EXPECT_EQ(map::MapStore::Open(path, map::OpenMode::kReadOnly).version(), 1);
}

TEST_F(Simulated, AFirstSortieWithoutGroundTruthIsRefused) {
  const io::Sortie night = io::ReadSortie(Sortie("sortie_04"), io::ParseFrameSlice("0:5"));
  const fs::path no_truth = *dir_ / "no_truth.mcap";
  {
    io::RecordingWriter writer = io::RecordingWriter::Open(no_truth);
    writer.Write(io::topics::kRig, night.rig_message, "state");
    for (const io::SortieFrame& f : night.frames) writer.Write(io::topics::kFeatures, f.features);
    writer.Close();
  }
  const fs::path fresh = *dir_ / "no_truth.db";
  try {
    UpdateMapFile(fresh, no_truth, QuietOptions());
    ADD_FAILURE() << "a first session without ground truth was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ground truth"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(fresh));
}

TEST_F(Simulated, KeypointsOfExistingLandmarksStartNoNewTrack) {
  io::Sortie sortie = io::ReadSortie(Sortie("sortie_00"), io::ParseFrameSlice("0:20"));
  std::vector<Keyframe> keyframes = GroundTruthKeyframes(sortie);
  const SessionBuild all = BuildSession(sortie.rig, keyframes, "all");
  EXPECT_EQ(all.stats.rejected_existing, 0u);
  // Exclude every second keypoint of every image of the middle keyframe.
  Keyframe& middle = keyframes[10];
  middle.exclude.resize(sortie.rig.size());
  size_t excluded = 0;
  for (const msg::CameraFeatures& c : middle.features.cameras) {
    std::vector<bool>& mask = middle.exclude[c.camera_index];
    mask.assign(c.count(), false);
    for (size_t i = 0; i < c.count(); i += 2) {
      mask[i] = true;
      ++excluded;
    }
  }
  const SessionBuild masked = BuildSession(sortie.rig, keyframes, "masked");
  EXPECT_GT(masked.stats.rejected_existing, 0u);
  EXPECT_LE(masked.stats.rejected_existing, excluded);
  EXPECT_LT(masked.input.landmarks.size(), all.input.landmarks.size());
  for (const map::NewObservation& o : masked.input.observations) {
    if (o.vertex != 10) continue;
    EXPECT_FALSE(middle.exclude[static_cast<size_t>(o.camera.value())][o.keypoint])
        << "camera " << o.camera.value() << " keypoint " << o.keypoint;
  }
}

// ---- the two phases: prepared on a snapshot, committed on the store as it is then

UpdateOptions FirstFrames(const std::string& slice) {
  UpdateOptions o = QuietOptions();
  o.frames = io::ParseFrameSlice(slice);
  return o;
}

// A map of the first 40 midday frames, against which the first 40 afternoon frames are covered
// (an observation session) and the first 40 night frames are not (a rich session).
class TwoPhase : public Simulated {
 protected:
  void SetUp() override {
    Simulated::SetUp();
    map_path_ = SmallMap(std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + ".db");
  }
  PreparedUpdate Prepare(const map::Map& snapshot, const std::string& sortie) const {
    return PrepareUpdate(snapshot, Sortie(sortie), FirstFrames("0:40"));
  }
  fs::path map_path_;
};

TEST_F(TwoPhase, ARichSessionPreparedOnAnOldVersionIsRefusedAsStaleAndRedoneOnTheNewOne) {
  map::MapStore store = map::MapStore::Open(map_path_, map::OpenMode::kOpenExisting);
  const map::Map v1 = store.Load();
  PreparedUpdate night = Prepare(v1, "sortie_04");
  ASSERT_EQ(night.result.decision.kind, UpdateKind::kRich) << night.result.decision.reason;
  EXPECT_EQ(night.commit.base_version, v1.version());
  EXPECT_EQ(night.result.base_version, v1.version());
  EXPECT_EQ(night.snapshot_landmarks, v1.landmarks().size());
  ASSERT_TRUE(std::holds_alternative<map::RichSessionInput>(night.commit.change));
  EXPECT_EQ(night.result.landmarks_added, std::get<map::RichSessionInput>(night.commit.change).landmarks.size());
  EXPECT_FALSE(night.result.committed);

  // Another writer commits first: the afternoon, prepared on the same version.
  PreparedUpdate afternoon = Prepare(v1, "sortie_01");
  ASSERT_EQ(afternoon.result.decision.kind, UpdateKind::kObservation) << afternoon.result.decision.reason;
  const UpdateResult a = CommitUpdate(store, std::move(afternoon));
  ASSERT_TRUE(a.committed);
  EXPECT_FALSE(a.stale);
  EXPECT_EQ(a.version, v1.version() + 1);

  // The night's vertices, landmarks and re-observations were computed on v1: refused, not thrown.
  const UpdateResult stale = CommitUpdate(store, std::move(night));
  EXPECT_FALSE(stale.committed);
  EXPECT_TRUE(stale.stale);
  EXPECT_NE(stale.stale_reason.find("prepare it again"), std::string::npos) << stale.stale_reason;
  EXPECT_FALSE(stale.session.valid());
  EXPECT_EQ(stale.decision.kind, UpdateKind::kRich);
  EXPECT_EQ(store.version(), v1.version() + 1);
  const map::Map v2 = store.Load();
  EXPECT_EQ(v2.landmarks().size(), v1.landmarks().size());
  EXPECT_EQ(v2.sessions().size(), v1.sessions().size() + 1);

  // Prepared again on the map as it is now, it commits.
  const UpdateResult redone = CommitUpdate(store, Prepare(v2, "sortie_04"));
  ASSERT_TRUE(redone.committed) << redone.stale_reason;
  EXPECT_FALSE(redone.stale);
  EXPECT_EQ(redone.base_version, v2.version());
  EXPECT_EQ(redone.version, v2.version() + 1);
  EXPECT_EQ(redone.decision.kind, UpdateKind::kRich);
  const map::Map v3 = store.Load();
  map::CheckInvariants(v3);
  EXPECT_EQ(v3.landmarks().size(), v2.landmarks().size() + redone.landmarks_added);
  EXPECT_EQ(redone.landmarks_total, v3.landmarks().size());
  ASSERT_NE(v3.FindSession(redone.session), nullptr);
  EXPECT_EQ(v3.FindSession(redone.session)->kind, map::SessionKind::kRich);
}

TEST_F(TwoPhase, AnObservationSessionPreparedOnAnOldVersionCommitsOnTheNewOneWithTheSameMarks) {
  map::MapStore store = map::MapStore::Open(map_path_, map::OpenMode::kOpenExisting);
  const map::Map v1 = store.Load();
  PreparedUpdate afternoon = Prepare(v1, "sortie_01");
  ASSERT_EQ(afternoon.result.decision.kind, UpdateKind::kObservation) << afternoon.result.decision.reason;
  ASSERT_TRUE(std::holds_alternative<map::ObservationSessionInput>(afternoon.commit.change));
  std::map<int64_t, uint32_t> prepared_marks;
  for (const map::Mark& m : std::get<map::ObservationSessionInput>(afternoon.commit.change).marks) {
    prepared_marks[m.landmark.value()] = m.count;
  }
  ASSERT_FALSE(prepared_marks.empty());

  // A rich session prepared on the same version commits first and adds landmarks.
  const UpdateResult night = CommitUpdate(store, Prepare(v1, "sortie_04"));
  ASSERT_TRUE(night.committed) << night.stale_reason;
  EXPECT_EQ(night.version, v1.version() + 1);
  ASSERT_GT(night.landmarks_added, 0u);

  // Marks commute with it: committed on v1 + 1, with the landmarks and counts found on v1.
  const UpdateResult r = CommitUpdate(store, std::move(afternoon));
  ASSERT_TRUE(r.committed) << r.stale_reason;
  EXPECT_FALSE(r.stale);
  EXPECT_EQ(r.base_version, v1.version());
  EXPECT_EQ(r.version, v1.version() + 2);
  EXPECT_EQ(r.landmarks_reobserved, prepared_marks.size());
  const map::Map after = store.Load();
  map::CheckInvariants(after);
  // The total counts the night's landmarks, which the afternoon's snapshot did not hold.
  EXPECT_EQ(r.landmarks_total, after.landmarks().size());
  EXPECT_EQ(after.landmarks().size(), v1.landmarks().size() + night.landmarks_added);
  std::map<int64_t, uint32_t> stored_marks;
  for (const map::ObservationMark& m : after.marks()) {
    if (m.session == r.session) stored_marks[m.landmark.value()] = m.count;
  }
  EXPECT_EQ(stored_marks, prepared_marks);
}

TEST_F(TwoPhase, AFirstSessionIsPreparedOnAnEmptySnapshot) {
  const PreparedUpdate first = PrepareUpdate(map::Map(), Sortie("sortie_00"), FirstFrames("0:20"));
  EXPECT_EQ(first.result.decision.kind, UpdateKind::kFirst);
  EXPECT_EQ(first.commit.base_version, 0);
  EXPECT_EQ(first.snapshot_landmarks, 0u);
  const fs::path path = *dir_ / "two_phase_first.db";
  map::MapStore store = map::MapStore::Open(path, map::OpenMode::kCreate);
  const UpdateResult r = CommitUpdate(store, first);
  ASSERT_TRUE(r.committed);
  EXPECT_EQ(r.version, 1);
  EXPECT_EQ(r.landmarks_total, store.Load().landmarks().size());
  // Once the store has its first session, the same commit is stale: it would start a second map.
  const UpdateResult again = CommitUpdate(store, first);
  EXPECT_TRUE(again.stale);
  EXPECT_EQ(store.version(), 1);
}

TEST_F(TwoPhase, ACommitOfAnotherMapOrToAReadOnlyStoreIsRefused) {
  map::MapStore store = map::MapStore::Open(map_path_, map::OpenMode::kOpenExisting);
  const map::Map v1 = store.Load();
  const PreparedUpdate afternoon = PrepareUpdate(v1, Sortie("sortie_01"), FirstFrames("0:10"));
  // Prepared on a version this store has not reached: the snapshot was of another map.
  PreparedUpdate ahead = afternoon;
  ahead.commit.base_version = v1.version() + 5;
  EXPECT_THROW(CommitUpdate(store, ahead), InputError);
  map::MapStore read_only = map::MapStore::Open(map_path_, map::OpenMode::kReadOnly);
  EXPECT_THROW(CommitUpdate(read_only, afternoon), InputError);
  EXPECT_EQ(store.version(), v1.version());
}

TEST_F(TwoPhase, TheUpdateReportsItsStepsToTheProgressCallback) {
  map::MapStore store = map::MapStore::Open(map_path_, map::OpenMode::kOpenExisting);
  struct Call {
    std::string phase;
    uint64_t done, total;
  };
  std::vector<Call> calls;
  UpdateOptions options = FirstFrames("0:20");
  options.progress = [&calls](std::string_view phase, uint64_t done, uint64_t total) {
    calls.push_back({std::string(phase), done, total});
  };
  const UpdateResult r = UpdateMap(store, Sortie("sortie_01"), options);
  ASSERT_TRUE(r.committed);
  std::vector<std::string> steps;
  for (const Call& c : calls) {
    if (steps.empty() || steps.back() != c.phase) steps.push_back(c.phase);
  }
  const std::string localize = "localize " + Sortie("sortie_01").filename().string();
  EXPECT_EQ(steps, (std::vector<std::string>{"load " + map_path_.filename().string(), localize, "commit session"}));
  // The localization counts its 20 frames, from 0 to all of them.
  std::vector<uint64_t> frames;
  for (const Call& c : calls) {
    if (c.phase != localize) continue;
    EXPECT_EQ(c.total, 20u);
    frames.push_back(c.done);
  }
  ASSERT_EQ(frames.size(), 21u);
  for (uint64_t k = 0; k <= 20; ++k) EXPECT_EQ(frames[k], k);
}

// ---- perennial ingest

TEST_F(Simulated, IngestCommandPrintsTheOutcomeAndSummarizesRichSessions) {
  const std::string bin = ShellQuote(testing::PerennialBin().string());
  const fs::path map_path = *dir_ / "cli.db";
  auto ingest = [&](const std::string& sortie, const std::string& extra) {
    return RunCommand(bin + " ingest --quiet --map " + ShellQuote(map_path.string()) + " --sortie " +
                      ShellQuote(Sortie(sortie).string()) + " " + extra);
  };
  auto first = ingest("sortie_00", "--frames 0:60");
  ASSERT_EQ(first.exit_code, 0) << first.err;
  json j = json::parse(first.out);
  EXPECT_EQ(j.at("kind"), "first");
  EXPECT_TRUE(j.at("rms_prior_m").is_null());
  EXPECT_EQ(j.at("session_id").get<int64_t>(), LoadMap(map_path).sessions().at(0).id.value());
  EXPECT_GT(j.at("landmarks_added").get<size_t>(), 0u);
  EXPECT_EQ(j.at("landmarks_total"), j.at("landmarks_added"));
  EXPECT_TRUE(j.at("summarization").is_null());

  // Covered: an observation session, never summarized even with a budget.
  auto covered = ingest("sortie_01", "--frames 0:60 --budget 50");
  ASSERT_EQ(covered.exit_code, 0) << covered.err;
  j = json::parse(covered.out);
  EXPECT_EQ(j.at("kind"), "observation") << j.dump();
  EXPECT_EQ(j.at("landmarks_added"), 0);
  for (const char* key : {"session_id", "rms_prior_m", "localized_fraction", "landmarks_total", "version"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_TRUE(j.at("summarization").is_null());

  // Not covered, with a budget below the map: rich, then summarized to exactly the budget.
  const size_t before = LoadMap(map_path).landmarks().size();
  const size_t budget = before / 2;
  auto night = ingest("sortie_04", "--frames 0:60 --budget " + std::to_string(budget) + " --time-limit 20");
  ASSERT_EQ(night.exit_code, 0) << night.err;
  j = json::parse(night.out);
  EXPECT_EQ(j.at("kind"), "rich") << j.dump();
  ASSERT_FALSE(j.at("summarization").is_null());
  EXPECT_EQ(j.at("summarization").at("kept"), budget);
  EXPECT_EQ(j.at("landmarks_total"), budget);
  const map::Map m = LoadMap(map_path);
  EXPECT_EQ(m.landmarks().size(), budget);
  EXPECT_EQ(j.at("version").get<int64_t>(), m.version());
  EXPECT_EQ(j.at("session_version").get<int64_t>() + 1, m.version());

  // Bad arguments: clear errors, the map untouched.
  const std::string bytes = FileBytes(map_path);
  auto bad = ingest("sortie_01", "--budget -3");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("--budget"), std::string::npos) << bad.err;
  bad = ingest("sortie_01", "--threshold 0");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("threshold"), std::string::npos) << bad.err;
  bad = ingest("sortie_01", "--budget 10 --solver simplex");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("simplex"), std::string::npos) << bad.err;
  EXPECT_TRUE(FileBytes(map_path) == bytes) << "the map file changed";
}

}  // namespace
}  // namespace perennial::mapping
