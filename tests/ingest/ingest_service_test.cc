// The ingest and summarizer services with the map store, in this process on loopback DDS (a
// discovery tag of their own), on the simulator's quick scenario:
//  - `perennial upload` of the five sorties prints, through the mesh, the figures `perennial
//    ingest` computes offline (three observation sessions, the night a rich session summarized
//    back to 12,000 landmarks);
//  - an upload cut short resumes after the ingest restarted, from the chunks its spool kept;
//  - a rich session prepared, and a removal solved, on a version that another writer moved on
//    are refused by the store and prepared again (stepped: each service spins only when the test
//    says so);
//  - a map store that dies while a commit is in flight (its chunks received, not applied; or
//    applied, not answered) and a new store on the same file: the commit is sent again and the
//    map holds the change once (stepped).
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "ingest_service.h"
#include "map_store_service.h"
#include "perennial/ingest/ingest.h"
#include "perennial/map/map_store.h"
#include "perennial/service/commit_sender.h"
#include "perennial/testing/command.h"
#include "perennial/testing/data.h"
#include "perennial/testing/suite_set_up.h"
#include "quick_scenario.h"
#include "summarizer_service.h"

namespace perennial::services {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::RunCommand;
using testing::ShellQuote;
using Clock = std::chrono::steady_clock;

constexpr uint64_t kBudget = 12000;
// Generous: a bound only reached by a test about to fail.
constexpr std::chrono::seconds kPatience{120};

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

std::vector<uint8_t> FileBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

template <typename NodeT>
std::unique_ptr<NodeT> Started(const dds::Participant& participant, const std::string& name, const std::string& yaml) {
  auto node = std::make_unique<NodeT>(participant, name);
  std::string error;
  if (!node->Configure(YAML::Load(yaml), name, &error)) throw std::runtime_error(name + ": " + error);
  if (!node->Activate(&error)) throw std::runtime_error(name + ": " + error);
  return node;
}

// The quick scenario, simulated once.
class IngestMesh : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    set_up_.Run([] {
      dir_ = new fs::path(fs::temp_directory_path() / ("perennial_ingest_service_" + std::to_string(::getpid())));
      fs::remove_all(*dir_);
      fs::create_directories(*dir_);
      testing::SimulateQuick(*dir_ / "sim");
    });
  }
  static void TearDownTestSuite() {
    if (dir_ != nullptr) fs::remove_all(*dir_);
    delete dir_;
    dir_ = nullptr;
  }
  void SetUp() override {
    set_up_.Check();
    if (HasFatalFailure()) return;
    const std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    run_ = *dir_ / test;
    fs::create_directories(run_);
    dds::DomainOptions options;
    // At most 64 characters: the process and the test's index.
    options.tag = "perennial-ingest-" + std::to_string(::getpid()) + "-" +
                  std::to_string(::testing::UnitTest::GetInstance()->current_test_info()->line());
    tag_ = options.tag;
    domain_ = std::make_unique<dds::Domain>(options);
    participant_ = std::make_unique<dds::Participant>(*domain_);
  }
  void TearDown() override {
    StopThread();
    nodes_.clear();
    participant_.reset();
    domain_.reset();
  }

  static std::vector<fs::path> Sorties() { return testing::SortiesThroughTheFirstNight(*dir_ / "sim"); }

  void StartStore(const fs::path& map) {
    store_ = Add(Started<MapStoreService>(*participant_, "map-store", "map: " + map.string()));
  }
  void StartIngest(const std::string& extra = "") {
    ingest_ = Add(Started<IngestService>(*participant_, "ingest",
                                         "spool: " + (run_ / "spool").string() + "\nstatus_period_s: 0.2\n" + extra));
  }
  void StartSummarizer() { Add(Started<SummarizerService>(*participant_, "summarizer", "{}")); }
  template <typename NodeT>
  NodeT* Add(std::unique_ptr<NodeT> node) {
    NodeT* raw = node.get();
    nodes_.push_back(std::move(node));
    return raw;
  }
  void Remove(service::Node* node) {
    std::erase_if(nodes_, [&](const std::unique_ptr<service::Node>& n) { return n.get() == node; });
  }

  std::vector<service::Node*> All() const {
    std::vector<service::Node*> all;
    for (const auto& n : nodes_) all.push_back(n.get());
    return all;
  }
  // Rounds of `nodes` as the runner does them (wait at most 20 ms for data on their readers and
  // `extra`, spin, tick) until `done`; fails after kPatience.
  void SpinUntil(const std::function<bool()>& done, std::vector<service::Node*> nodes = {},
                 const std::vector<const dds::ReaderBase*>& extra = {}, std::chrono::seconds patience = kPatience) {
    if (nodes.empty()) nodes = All();
    dds::WaitSet waitset(*participant_);
    for (service::Node* n : nodes) {
      for (const dds::ReaderBase* r : n->readers()) waitset.Attach(*r);
    }
    for (const dds::ReaderBase* r : extra) waitset.Attach(*r);
    const auto deadline = Clock::now() + patience;
    while (!done()) {
      ASSERT_LT(Clock::now(), deadline) << "not reached within " << patience.count() << " s";
      waitset.Wait(std::chrono::milliseconds(20));
      for (service::Node* n : nodes) {
        while (n->SpinOnce() > 0) {
        }
        n->Tick(NowNs());
      }
    }
  }
  // The runner's loop in a thread, while a child process (perennial upload) talks to the mesh.
  void StartThread() {
    stop_ = false;
    // Bounded by the commands the test runs meanwhile (their --timeout), not here.
    thread_ = std::thread([this] { SpinUntil([this] { return stop_.load(); }, {}, {}, std::chrono::hours(1)); });
  }
  void StopThread() {
    if (!thread_.joinable()) return;
    stop_ = true;
    thread_.join();
  }
  // Another writer's commit on `base`, an observation session that marks the map's first
  // landmark, applied by the store (the only node that spins meanwhile).
  void CommitFromAnotherWriter(const fs::path& map_path, const std::string& map_id, map::MapVersion base) {
    service::CommitSender other(*participant_, "other-writer", 60000);
    map::ObservationSessionInput marks;
    marks.session.name = "another writer";
    marks.marks.push_back({map::MapStore::Open(map_path, map::OpenMode::kReadOnly).Load().landmarks().front().id, 1});
    other.Send(map_id, map::Commit{base, marks});
    std::optional<msg::CommitResult> result;
    SpinUntil(
        [&] {
          if (!result) result = other.Spin();
          return result.has_value();
        },
        {store_}, {&other.result_reader()});
    if (HasFatalFailure()) return;
    ASSERT_TRUE(result->accepted) << result->reason;
    ASSERT_EQ(result->map_version, static_cast<uint64_t>(base + 1));
  }
  // The ingest's side of a summarization: its request, and the summarizer's answer to it.
  struct SummarizeClient {
    explicit SummarizeClient(const dds::Participant& p)
        : request_topic(p, dds::topics::kSummarizeRequest),
          result_topic(p, dds::topics::kSummarizeResult),
          requests(p, request_topic),
          results(p, result_topic) {}
    dds::Topic<msg::SummarizeRequest> request_topic;
    dds::Topic<msg::SummarizeResult> result_topic;
    dds::Writer<msg::SummarizeRequest> requests;
    dds::Reader<msg::SummarizeResult> results;
    msg::SummarizeRequest request;
    std::optional<msg::SummarizeResult> result;
  };
  // Asks for `map_id` at `version` to be summarized to `budget` (30 s limit).
  void SendSummarizeRequest(SummarizeClient& c, const std::string& map_id, uint64_t version, uint64_t budget) {
    ASSERT_TRUE(c.requests.WaitForReaders(1, kPatience));
    c.request.request_id = "after-the-night";
    c.request.map_id = map_id;
    c.request.map_version = version;
    c.request.budget = budget;
    c.request.time_limit_s = 30.0;
    c.requests.Write(c.request);
  }
  // Spins every node until the answer to c.request came.
  void WaitForSummarizeResult(SummarizeClient& c) {
    SpinUntil(
        [&] {
          for (msg::SummarizeResult& r : c.results.Take()) {
            if (r.request_id == c.request.request_id) c.result = r;
          }
          return c.result.has_value();
        },
        {}, {&c.results});
  }
  testing::CommandResult Upload(const fs::path& sortie, const std::string& extra = "") {
    return RunCommand(ShellQuote(testing::PerennialBin().string()) + " upload --quiet --sortie " +
                      ShellQuote(sortie.string()) + " --vehicle car-1 --wait 30 --timeout 300 --tag " + tag_ + " " +
                      extra);
  }

  static testing::SuiteSetUp set_up_;
  static fs::path* dir_;
  fs::path run_;
  std::string tag_;
  std::unique_ptr<dds::Domain> domain_;
  std::unique_ptr<dds::Participant> participant_;
  std::vector<std::unique_ptr<service::Node>> nodes_;
  MapStoreService* store_ = nullptr;
  IngestService* ingest_ = nullptr;
  std::thread thread_;
  std::atomic<bool> stop_{false};
};
testing::SuiteSetUp IngestMesh::set_up_;
fs::path* IngestMesh::dir_ = nullptr;

TEST_F(IngestMesh, UploadsThroughTheMeshGiveTheFiguresOfTheOfflineIngest) {
  StartStore(run_ / "mesh.db");
  StartIngest("budget: " + std::to_string(kBudget) + "\ntime_limit_s: 30");
  StartSummarizer();
  StartThread();
  ingest::IngestOptions offline;
  offline.budget = kBudget;
  offline.summarization.time_limit_s = 30.0;
  for (const fs::path& sortie : Sorties()) {
    const auto up = Upload(sortie);
    ASSERT_EQ(up.exit_code, 0) << up.err;
    const json mesh = json::parse(up.out);
    EXPECT_EQ(mesh.at("map"), "mesh");  // the map store's map id
    const ingest::IngestResult r = ingest::IngestFile(run_ / "offline.db", sortie, offline);
    EXPECT_EQ(testing::ReportFigures(mesh), testing::ReportFigures(ingest::IngestJson(r, ""))) << sortie;
  }
  StopThread();
  const map::Map m = map::MapStore::Open(run_ / "mesh.db", map::OpenMode::kReadOnly).Load();
  EXPECT_EQ(m.landmarks().size(), kBudget);
  EXPECT_EQ(m.version(), 6);
  EXPECT_EQ(m.sessions().size(), 5u);
  // Uploaded again, a committed sortie is answered with its report and not ingested twice.
  StartThread();
  const auto again = Upload(Sorties().back());
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(json::parse(again.out).at("session_id"), 5);
  StopThread();
  EXPECT_EQ(map::MapStore::Open(run_ / "mesh.db", map::OpenMode::kReadOnly).version(), 6);
}

TEST_F(IngestMesh, AnUploadCutShortResumesAfterTheIngestRestarted) {
  StartStore(run_ / "resume.db");
  StartIngest();
  StartThread();
  // The vehicle's link drops after 100 chunks.
  const fs::path sortie = Sorties().front();
  const auto cut =
      RunCommand(ShellQuote(testing::PerennialBin().string()) + " upload --sortie " + ShellQuote(sortie.string()) +
                 " --vehicle car-1 --max-chunks 100 --wait 30 --tag " + tag_);
  ASSERT_EQ(cut.exit_code, 0) << cut.err;
  EXPECT_TRUE(cut.out.empty()) << cut.out;
  // Until the ingest has written them, the chunks may still be in flight.
  const fs::path chunks = run_ / "spool" / EscapeFileName("car-1/" + sortie.stem().string()) / "chunks";
  const auto deadline = Clock::now() + kPatience;
  while (!fs::exists(chunks) || std::distance(fs::directory_iterator(chunks), fs::directory_iterator()) < 100) {
    ASSERT_LT(Clock::now(), deadline);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  // The ingest goes away (its process dies) and a new one starts on the same spool.
  StopThread();
  Remove(ingest_);
  StartIngest();
  StartThread();
  const auto resumed =
      RunCommand(ShellQuote(testing::PerennialBin().string()) + " upload --sortie " + ShellQuote(sortie.string()) +
                 " --vehicle car-1 --wait 30 --timeout 300 --tag " + tag_);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  const size_t total = (FileBytes(sortie).size() + 59999) / 60000;
  EXPECT_NE(resumed.err.find("lacks " + std::to_string(total - 100) + " of " + std::to_string(total) + " chunks"),
            std::string::npos)
      << resumed.err;
  const json report = json::parse(resumed.out);
  EXPECT_EQ(report.at("kind"), "first");
  EXPECT_EQ(report.at("version"), 1);
  StopThread();
  EXPECT_EQ(map::MapStore::Open(run_ / "resume.db", map::OpenMode::kReadOnly).version(), 1);
}

// The spool outlives maps: a sortie committed to one map and uploaded again to a mesh whose store
// holds another map (a new file) is ingested into that map, not answered with the first map's
// report.
TEST_F(IngestMesh, AnUploadCommittedToAnotherMapIsIngestedIntoThisOne) {
  const fs::path sortie = Sorties().front();
  StartStore(run_ / "first.db");
  StartIngest();
  StartThread();
  const auto first = Upload(sortie);
  ASSERT_EQ(first.exit_code, 0) << first.err;
  EXPECT_EQ(json::parse(first.out).at("map"), "first");
  StopThread();
  Remove(store_);
  Remove(ingest_);
  StartStore(run_ / "second.db");
  StartIngest();
  StartThread();
  const auto again = Upload(sortie);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  const json report = json::parse(again.out);
  EXPECT_EQ(report.at("map"), "second");
  EXPECT_EQ(report.at("kind"), "first");
  StopThread();
  EXPECT_EQ(map::MapStore::Open(run_ / "second.db", map::OpenMode::kReadOnly).Load().sessions().size(), 1u);
  EXPECT_EQ(map::MapStore::Open(run_ / "first.db", map::OpenMode::kReadOnly).Load().sessions().size(), 1u);
}

// Stepped: the ingest prepares the night on version 1 while another writer has moved the store
// to version 2 (the ingest's replica has not heard yet); the store refuses the rich session as
// stale and the ingest prepares it again on version 2.
TEST_F(IngestMesh, ARichSessionMadeStaleByAnotherWriterIsPreparedAgain) {
  const fs::path map_path = run_ / "stale.db";
  mapping::UpdateOptions first;
  first.frames = io::ParseFrameSlice("0:40");
  mapping::UpdateMapFile(map_path, Sorties().front(), first);
  StartStore(map_path);
  StartIngest();
  SpinUntil([&] { return ingest_->Detail().at("map_version") == 1; });
  if (HasFatalFailure()) return;

  // Another writer's commit, while the ingest does not spin.
  CommitFromAnotherWriter(map_path, "stale", 1);
  if (HasFatalFailure()) return;

  // The night's upload; only the ingest spins until its session, prepared on version 1, is sent.
  dds::Topic<msg::SortieChunk> chunk_topic(*participant_, dds::topics::kUploadChunk);
  dds::Topic<msg::UploadStatus> status_topic(*participant_, dds::topics::kUploadStatus);
  dds::Writer<msg::SortieChunk> chunks(*participant_, chunk_topic, dds::VehiclePartition("car-1"));
  dds::Reader<msg::UploadStatus> statuses(*participant_, status_topic, dds::VehiclePartition("car-1"));
  ASSERT_TRUE(chunks.WaitForReaders(1, kPatience));
  const std::vector<uint8_t> night = FileBytes(Sorties().back());
  const std::vector<msg::Chunk> pieces = msg::SplitIntoChunks(night, 60000);
  for (const msg::Chunk& piece : pieces) {
    msg::SortieChunk c;
    c.upload_id = "car-1/night";
    c.vehicle_id = "car-1";
    c.sortie_name = Sorties().back().filename().string();
    c.chunk = piece;
    ASSERT_TRUE(chunks.TryWrite(c));
  }
  SpinUntil([&] { return ingest_->Detail().at("phase") == "committing"; }, {ingest_});
  if (HasFatalFailure()) return;
  EXPECT_EQ(ingest_->Detail().at("map_version"), 1);

  // Everyone spins: refused as stale, prepared again on version 2, committed as version 3.
  std::optional<msg::UploadStatus> done;
  SpinUntil(
      [&] {
        for (msg::UploadStatus& s : statuses.Take()) {
          if (s.upload_id == "car-1/night" && s.state >= msg::UploadState::kCommitted) done = s;
        }
        return done.has_value();
      },
      {}, {&statuses});
  if (HasFatalFailure()) return;
  ASSERT_EQ(done->state, msg::UploadState::kCommitted) << done->error;
  EXPECT_EQ(ingest_->Detail().at("stale_redone"), 1);
  const json report = json::parse(done->result_json);
  EXPECT_EQ(report.at("kind"), "rich");
  EXPECT_EQ(report.at("session_version"), 3);
  EXPECT_EQ(report.at("version"), 3);
  EXPECT_EQ(report.at("session_id"), 3);
  EXPECT_TRUE(report.at("summarization").is_null());
  const map::Map m = map::MapStore::Open(map_path, map::OpenMode::kReadOnly).Load();
  EXPECT_EQ(m.version(), 3);
  ASSERT_EQ(m.sessions().size(), 3u);
  EXPECT_EQ(m.sessions()[2].kind, map::SessionKind::kRich);
  EXPECT_EQ(report.at("landmarks_total"), m.landmarks().size());
}

// Stepped: the summarizer solves on version 2 while another writer has moved the store to
// version 3; the store refuses the removal as stale and the summarizer solves again on version 3.
TEST_F(IngestMesh, ARemovalMadeStaleByAnotherWriterIsSolvedAgain) {
  const fs::path map_path = run_ / "removal.db";
  mapping::UpdateOptions options;
  options.frames = io::ParseFrameSlice("0:40");
  const size_t budget = mapping::UpdateMapFile(map_path, Sorties().front(), options).landmarks_total;
  const mapping::UpdateResult night = mapping::UpdateMapFile(map_path, Sorties().back(), options);
  ASSERT_EQ(night.version, 2);
  ASSERT_GT(night.landmarks_total, budget);
  StartStore(map_path);
  SummarizerService* summarizer = Add(Started<SummarizerService>(*participant_, "summarizer", "{}"));
  SpinUntil([&] { return summarizer->Detail().at("map_version") == 2; });
  if (HasFatalFailure()) return;
  CommitFromAnotherWriter(map_path, "removal", 2);
  if (HasFatalFailure()) return;

  SummarizeClient client(*participant_);
  SendSummarizeRequest(client, "removal", 2, budget);
  if (HasFatalFailure()) return;
  SpinUntil([&] { return summarizer->Detail().at("committing") == true; }, {summarizer});
  if (HasFatalFailure()) return;
  EXPECT_EQ(summarizer->Detail().at("map_version"), 2);

  WaitForSummarizeResult(client);
  if (HasFatalFailure()) return;
  const std::optional<msg::SummarizeResult>& result = client.result;
  ASSERT_TRUE(result->ok) << result->error;
  EXPECT_EQ(result->map_version, 4u);
  EXPECT_EQ(summarizer->Detail().at("stale_redone"), 1);
  const json report = json::parse(result->result_json);
  EXPECT_EQ(report.at("version_before"), 3);
  EXPECT_EQ(report.at("version"), 4);
  EXPECT_EQ(report.at("kept"), budget);
  EXPECT_EQ(report.at("landmarks_before"), night.landmarks_total);
  const map::Map m = map::MapStore::Open(map_path, map::OpenMode::kReadOnly).Load();
  EXPECT_EQ(m.version(), 4);
  EXPECT_EQ(m.landmarks().size(), budget);
}


// What the map store receives of the commits: a reader of the commit topic beside the store's,
// which reassembles each commit as the store would.
struct CommitEars {
  explicit CommitEars(const dds::Participant& p) : topic(p, dds::topics::kMapCommit), reader(p, topic) {}
  // Takes what arrived; returns whether a commit is whole (the first one, kept in `id`, `bytes`).
  bool Whole() {
    for (msg::CommitRequest& c : reader.Take()) {
      if (!id.empty() && c.commit_id != id) continue;
      id = c.commit_id;
      assembler.Add(std::move(c.payload));
    }
    if (bytes.empty() && assembler.complete()) bytes = assembler.Take();
    return !bytes.empty();
  }
  dds::Topic<msg::CommitRequest> topic;
  dds::Reader<msg::CommitRequest> reader;
  msg::ChunkAssembler assembler{"commit"};
  std::string id;
  std::vector<uint8_t> bytes;
};

// The vehicle car-1's side of an upload, written by the test as `perennial upload` would.
struct Car {
  explicit Car(const dds::Participant& p)
      : chunk_topic(p, dds::topics::kUploadChunk),
        status_topic(p, dds::topics::kUploadStatus),
        chunks(p, chunk_topic, dds::VehiclePartition("car-1")),
        statuses(p, status_topic, dds::VehiclePartition("car-1")) {}
  void Upload(const fs::path& sortie, const std::string& upload_id) {
    ASSERT_TRUE(chunks.WaitForReaders(1, kPatience));
    for (const msg::Chunk& piece : msg::SplitIntoChunks(FileBytes(sortie), 60000)) {
      msg::SortieChunk c;
      c.upload_id = upload_id;
      c.vehicle_id = "car-1";
      c.sortie_name = sortie.filename().string();
      c.chunk = piece;
      ASSERT_TRUE(chunks.TryWrite(c));
    }
  }
  // The final status of `upload_id`, once it came.
  std::optional<msg::UploadStatus> Done(const std::string& upload_id) {
    for (msg::UploadStatus& s : statuses.Take()) {
      if (s.upload_id == upload_id && s.state >= msg::UploadState::kCommitted) done = s;
    }
    return done;
  }
  dds::Topic<msg::SortieChunk> chunk_topic;
  dds::Topic<msg::UploadStatus> status_topic;
  dds::Writer<msg::SortieChunk> chunks;
  dds::Reader<msg::UploadStatus> statuses;
  std::optional<msg::UploadStatus> done;
};

// The map store dies while an ingest's commit is in flight, and a new store opens the same file:
// the night (a rich session on the first 40 frames of the midday, version 1) is uploaded; only the
// ingest spins until the store's reader holds every chunk of its commit, so the store never
// applies it. The commit timeout (10 s) is longer than the test may take.
class StoreRestart : public IngestMesh {
 protected:
  void SetUp() override {
    IngestMesh::SetUp();
    if (HasFatalFailure()) return;
    map_path_ = run_ / "restart.db";
    mapping::UpdateOptions first;
    first.frames = io::ParseFrameSlice("0:40");
    mapping::UpdateMapFile(map_path_, Sorties().front(), first);
    // What one ingest of the night makes of this map, on a copy.
    const fs::path copy = run_ / "single.db";
    fs::copy_file(map_path_, copy);
    single_ = mapping::UpdateMapFile(copy, Sorties().back());
    single_sessions_ = map::MapStore::Open(copy, map::OpenMode::kReadOnly).Load().sessions().size();
    ASSERT_EQ(single_.version, 2);

    ears_ = std::make_unique<CommitEars>(*participant_);
    car_ = std::make_unique<Car>(*participant_);
    StartStore(map_path_);
    StartIngest("commit_timeout_s: 10");
    SpinUntil([&] { return ingest_->Detail().at("map_version") == 1; });
    if (HasFatalFailure()) return;
    car_->Upload(Sorties().back(), "car-1/night");
    if (HasFatalFailure()) return;
    SpinUntil([&] { return ears_->Whole(); }, {ingest_}, {&ears_->reader});
    if (HasFatalFailure()) return;
    ASSERT_EQ(ingest_->Detail().at("phase"), "committing");
  }
  // Everyone spins until the upload is committed or failed.
  msg::UploadStatus Outcome() {
    SpinUntil([&] { return car_->Done("car-1/night").has_value(); }, {}, {&car_->statuses});
    return car_->done.value_or(msg::UploadStatus{});
  }
  // The map holds the night once: as many sessions and landmarks as after a single ingest.
  void ExpectTheNightOnce(const msg::UploadStatus& done) {
    ASSERT_EQ(done.state, msg::UploadState::kCommitted) << done.error;
    const json report = json::parse(done.result_json);
    EXPECT_EQ(report.at("kind"), "rich");
    EXPECT_EQ(report.at("version"), 2);
    EXPECT_EQ(report.at("session_id"), 2);
    EXPECT_EQ(report.at("landmarks_total"), single_.landmarks_total);
    const map::Map m = map::MapStore::Open(map_path_, map::OpenMode::kReadOnly).Load();
    EXPECT_EQ(m.version(), 2);
    EXPECT_EQ(m.sessions().size(), single_sessions_);
    EXPECT_EQ(m.landmarks().size(), single_.landmarks_total);
    EXPECT_EQ(m.observations().size(), map::MapStore::Open(run_ / "single.db", map::OpenMode::kReadOnly)
                                           .Load().observations().size());
  }

  fs::path map_path_;
  mapping::UpdateResult single_;
  size_t single_sessions_ = 0;
  std::unique_ptr<CommitEars> ears_;
  std::unique_ptr<Car> car_;
};

// The store dies with the chunks received and the commit not applied: the ingest resends the
// commit to the new store, which applies it; the upload is committed with the night once.
TEST_F(StoreRestart, ACommitTheStoreDiedBeforeApplyingIsResentToTheNewStoreAndAppliedOnce) {
  Remove(store_);  // its node destroyed, the commit's chunks with it, as if killed
  StartStore(map_path_);
  const auto start = Clock::now();
  const msg::UploadStatus done = Outcome();
  if (HasFatalFailure()) return;
  ExpectTheNightOnce(done);
  EXPECT_LT(Clock::now() - start, std::chrono::seconds(10)) << "not before the commit timeout";
  EXPECT_GE(ingest_->Detail().at("commits_resent"), 1);
}

// The store dies after it applied the commit, before its answer left: the test applies the
// chunks the store received (map::ApplyCommit under their commit id, as the store does) and
// removes the store unanswered. The new store answers the resent commit as already applied; the
// map holds the night once, and no second session is prepared.
TEST_F(StoreRestart, ACommitTheStoreAppliedButDidNotAnswerIsAnsweredAsAlreadyAppliedNotAppliedTwice) {
  Remove(store_);
  {
    map::MapStore store = map::MapStore::Open(map_path_, map::OpenMode::kOpenExisting);
    const map::Commit commit =
        map::DecodeCommit(std::string_view(reinterpret_cast<const char*>(ears_->bytes.data()), ears_->bytes.size()));
    map::WriteOptions write;
    write.commit_id = ears_->id;
    const map::CommitOutcome applied = map::ApplyCommit(store, commit, write);
    ASSERT_TRUE(applied.applied) << applied.reason;
    ASSERT_EQ(applied.version, 2);
  }
  StartStore(map_path_);
  const msg::UploadStatus done = Outcome();
  if (HasFatalFailure()) return;
  ExpectTheNightOnce(done);
  EXPECT_EQ(ingest_->Detail().at("stale_redone"), 0);
  EXPECT_GE(ingest_->Detail().at("commits_resent"), 1);
  EXPECT_EQ(store_->Detail().at("commits_already_applied"), 1);
  EXPECT_EQ(store_->Detail().at("commits_applied"), 0);
}


// Stepped: the summarizer's removal (the night's map back to the midday's size) is sent; only
// the summarizer spins until the store's reader holds every chunk of it; the store dies unapplied
// and a new one opens the same file. The summarizer sends the removal again; it is applied once.
TEST_F(IngestMesh, ARemovalTheStoreDiedBeforeApplyingIsResentToTheNewStoreAndAppliedOnce) {
  const fs::path map_path = run_ / "removal_restart.db";
  mapping::UpdateOptions options;
  options.frames = io::ParseFrameSlice("0:40");
  const size_t budget = mapping::UpdateMapFile(map_path, Sorties().front(), options).landmarks_total;
  const mapping::UpdateResult night = mapping::UpdateMapFile(map_path, Sorties().back(), options);
  ASSERT_GT(night.landmarks_total, budget);
  CommitEars ears(*participant_);
  StartStore(map_path);
  SummarizerService* summarizer =
      Add(Started<SummarizerService>(*participant_, "summarizer", "commit_timeout_s: 10"));
  SpinUntil([&] { return summarizer->Detail().at("map_version") == 2; });
  if (HasFatalFailure()) return;

  SummarizeClient client(*participant_);
  SendSummarizeRequest(client, "removal_restart", 2, budget);
  if (HasFatalFailure()) return;
  SpinUntil([&] { return ears.Whole(); }, {summarizer}, {&ears.reader});
  if (HasFatalFailure()) return;
  ASSERT_EQ(summarizer->Detail().at("committing"), true);
  Remove(store_);
  StartStore(map_path);

  WaitForSummarizeResult(client);
  if (HasFatalFailure()) return;
  const std::optional<msg::SummarizeResult>& result = client.result;
  ASSERT_TRUE(result->ok) << result->error;
  EXPECT_EQ(result->map_version, 3u);
  EXPECT_GE(summarizer->Detail().at("commits_resent"), 1);
  EXPECT_EQ(summarizer->Detail().at("stale_redone"), 0);
  const json report = json::parse(result->result_json);
  EXPECT_EQ(report.at("version"), 3);
  EXPECT_EQ(report.at("kept"), budget);
  const map::Map m = map::MapStore::Open(map_path, map::OpenMode::kReadOnly).Load();
  EXPECT_EQ(m.version(), 3);
  EXPECT_EQ(m.landmarks().size(), budget);
}

}  // namespace
}  // namespace perennial::services
