#include "ingest_service.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "perennial/common/error.h"

namespace perennial::services {

namespace fs = std::filesystem;

struct IngestService::Io {
  Io(const dds::Participant& p, const dds::Partitions& partitions)
      : chunk_topic(p, dds::topics::kUploadChunk),
        status_topic(p, dds::topics::kUploadStatus),
        request_topic(p, dds::topics::kSummarizeRequest),
        result_topic(p, dds::topics::kSummarizeResult),
        chunks(p, chunk_topic, partitions),
        requests(p, request_topic),
        results(p, result_topic) {}
  dds::Writer<msg::UploadStatus>& StatusWriter(const dds::Participant& p, const std::string& vehicle) {
    auto it = statuses.find(vehicle);
    if (it == statuses.end()) {
      it = statuses
               .emplace(vehicle, std::make_unique<dds::Writer<msg::UploadStatus>>(p, status_topic,
                                                                                  dds::VehiclePartition(vehicle)))
               .first;
    }
    return *it->second;
  }
  dds::Topic<msg::SortieChunk> chunk_topic;
  dds::Topic<msg::UploadStatus> status_topic;
  dds::Topic<msg::SummarizeRequest> request_topic;
  dds::Topic<msg::SummarizeResult> result_topic;
  dds::Reader<msg::SortieChunk> chunks;
  dds::Writer<msg::SummarizeRequest> requests;
  dds::Reader<msg::SummarizeResult> results;
  std::map<std::string, std::unique_ptr<dds::Writer<msg::UploadStatus>>> statuses;  // per vehicle
};

namespace {

int64_t Ns(double seconds) { return static_cast<int64_t>(seconds * 1e9); }

std::string DefaultSpool(const std::string& name) {
  const std::string leaf = "spool-" + EscapeFileName(name);
  // systemd's StateDirectory= (deploy/systemd) survives reboots; a temporary folder survives
  // restarts of the service, which is what resuming an upload needs.
  if (const char* state = std::getenv("STATE_DIRECTORY"); state != nullptr && *state != '\0') {
    return (fs::path(state) / leaf).string();
  }
  return (fs::temp_directory_path() / ("perennial-" + leaf)).string();
}

const map::SessionInfo& SessionOf(const map::Commit& commit) {
  if (const auto* rich = std::get_if<map::RichSessionInput>(&commit.change)) return rich->session;
  return std::get<map::ObservationSessionInput>(commit.change).session;
}

// The newest session of `map` with this name and these times.
const map::Session* FindSession(const map::Map& map, const SentSession& s) {
  const map::Session* found = nullptr;
  for (const map::Session& session : map.sessions()) {
    if (session.name == s.name && session.start_ns == s.start_ns && session.end_ns == s.end_ns &&
        (found == nullptr || session.id > found->id)) {
      found = &session;
    }
  }
  return found;
}

}  // namespace

IngestService::IngestService(const dds::Participant& participant, const std::string& name)
    : Node("ingest", name, participant) {}

IngestService::~IngestService() = default;

void IngestService::OnConfigure(YamlFields& f) {
  IngestServiceOptions o;
  o.spool = DefaultSpool(name());
  f.GetString("spool", &o.spool);
  if (const YAML::Node* p = f.Find("partitions")) {
    if (!p->IsSequence() || p->size() == 0) f.Fail("partitions", "must be a non-empty list of partition names");
    o.partitions.clear();
    for (const YAML::Node& n : *p) {
      if (!n.IsScalar()) f.Fail("partitions", "must list partition names, not " + DescribeYaml(n));
      o.partitions.push_back(n.Scalar());
    }
  }
  mapping::UpdateOptions& u = o.ingest.update;
  f.GetNumber("threshold_m", 1e-6, 100.0, &u.threshold_m);
  f.GetNumber("min_localized", 0.0, 1.0, &u.min_localized_fraction);
  f.GetInt("keypoints", 1, 1000000, &u.extractor.keypoints_per_rig);  // per rig (features::ForRig)
  f.GetBool("adjustment", &u.adjustment.enabled);
  uint64_t budget = 0;
  f.GetUint64("budget", 0, uint64_t{1} << 40, &budget);
  if (budget > 0) o.ingest.budget = budget;
  std::string solver(summarization::SolverName(o.ingest.summarization.solver));
  f.GetString("solver", &solver);
  try {
    o.ingest.summarization.solver = summarization::ParseSolver(solver);
  } catch (const InputError&) {
    f.Fail("solver", "must be cbc or ipopt, not '" + solver + "'");
  }
  f.GetNumber("time_limit_s", 1e-3, 1e6, &o.ingest.summarization.time_limit_s);
  f.GetInt("max_attempts", 1, 1000, &o.ingest.max_attempts);
  f.GetUint64("commit_chunk_bytes", 1024, 1 << 20, &o.commit_chunk_bytes);
  f.GetNumber("commit_timeout_s", 0.1, 1e6, &o.commit_timeout_s);
  f.GetNumber("commit_resend_s", 0.1, 1e6, &o.commit_resend_s);
  f.GetNumber("summarize_timeout_s", 0.1, 1e6, &o.summarize_timeout_s);
  f.GetNumber("status_period_s", 0.01, 3600.0, &o.status_period_s);
  f.GetBool("keep_sorties", &o.keep_sorties);
  std::string why;
  if (!o.ingest.Check(&why)) f.Fail("options", why);
  options_ = o;
  spool_ = std::make_unique<UploadSpool>(o.spool);
  io_ = std::make_unique<Io>(participant(), dds::Partitions{o.partitions});
  replica_ = std::make_unique<service::MapReplica>(participant(), name());
  commits_ = std::make_unique<service::CommitSender>(participant(), name(), o.commit_chunk_bytes, o.commit_resend_s);
  Watch(io_->chunks);
  Watch(io_->results);
  Watch(commits_->result_reader());
  Watch(replica_->version_reader());
  Watch(replica_->chunk_reader());
}

void IngestService::OnActivate() {
  // A restarted ingest: every vehicle learns what it holds, and whole sorties are ingested. A
  // committed upload is confirmed only once the map is known (CheckCommitted).
  for (const std::string& id : spool_->UploadIds()) {
    if (spool_->Find(id)->state != msg::UploadState::kCommitted) Publish(id);
  }
  const std::vector<std::string> ingesting = spool_->Ingesting();
  queue_.assign(ingesting.begin(), ingesting.end());
}

std::string IngestService::EffectiveOptions() const {
  const mapping::UpdateOptions& u = options_.ingest.update;
  std::ostringstream s;
  s << "spool: " << options_.spool << "\npartitions: [";
  for (size_t i = 0; i < options_.partitions.size(); ++i) s << (i ? ", " : "") << '"' << options_.partitions[i] << '"';
  s << "]\nthreshold_m: " << u.threshold_m << "\nmin_localized: " << u.min_localized_fraction
    << "\nkeypoints: " << u.extractor.keypoints_per_rig << "\nadjustment: " << (u.adjustment.enabled ? "true" : "false")
    << "\nbudget: " << options_.ingest.budget.value_or(0) << (options_.ingest.budget ? "" : "  # never summarize")
    << "\nsolver: " << summarization::SolverName(options_.ingest.summarization.solver)
    << "\ntime_limit_s: " << options_.ingest.summarization.time_limit_s
    << "\nmax_attempts: " << options_.ingest.max_attempts << "\ncommit_chunk_bytes: " << options_.commit_chunk_bytes
    << "\ncommit_timeout_s: " << options_.commit_timeout_s << "\ncommit_resend_s: " << options_.commit_resend_s
    << "\nsummarize_timeout_s: " << options_.summarize_timeout_s
    << "\nstatus_period_s: " << options_.status_period_s
    << "\nkeep_sorties: " << (options_.keep_sorties ? "true" : "false");
  return s.str();
}

nlohmann::json IngestService::Detail() const {
  static constexpr const char* kPhases[] = {"wait_map", "committing", "wait_replica", "summarizing"};
  const auto map = replica_ ? replica_->map() : nullptr;
  return {{"map_version", map ? map->version() : 0},
          {"uploads", spool_ ? spool_->UploadIds().size() : 0},
          {"queued", queue_.size()},
          {"ingesting", job_ ? nlohmann::json(job_->upload_id) : nlohmann::json()},
          {"phase", job_ ? nlohmann::json(kPhases[static_cast<int>(job_->phase)]) : nlohmann::json()},
          {"chunks_received", chunks_received_},
          {"uploads_committed", uploads_committed_},
          {"uploads_failed", uploads_failed_},
          {"stale_redone", stale_redone_},
          {"commits_sent", commits_ ? commits_->commits_sent() : 0},
          {"commits_resent", commits_ ? commits_->resends() : 0}};
}

void IngestService::Publish(const std::string& upload_id) {
  msg::UploadStatus status = spool_->Status(upload_id);
  status.header.stamp_ns = now_ns_;
  io_->StatusWriter(participant(), status.vehicle_id).Write(status);
  dirty_.erase(upload_id);
  CountOut();
}

void IngestService::OnChunk(const msg::SortieChunk& chunk) {
  (void)dds::VehiclePartition(chunk.vehicle_id);  // an id no status could be published under
  if (!committed_checked_) {
    // Until the map is known, a chunk may belong to an upload that the spool holds as committed
    // but the map does not: it waits (bounded; beyond, the uploader resends what the status lists).
    if (held_.size() < kMaxHeldChunks) held_.push_back(chunk);
    return;
  }
  const SpooledUpload* before = spool_->Find(chunk.upload_id);
  const bool fresh = before == nullptr || before->state == msg::UploadState::kFailed;
  const bool added = spool_->Add(chunk);
  if (added) ++chunks_received_;
  const SpooledUpload& u = *spool_->Find(chunk.upload_id);
  if (added && u.state == msg::UploadState::kIngesting) {
    std::fprintf(stderr, "%s: upload %s whole (%u chunks): queued for ingest\n", name().c_str(), u.upload_id.c_str(),
                 u.chunk_count);
    queue_.push_back(u.upload_id);
    Publish(u.upload_id);
  } else if (fresh) {
    Publish(u.upload_id);
  } else {
    dirty_[u.upload_id] = true;
  }
}

// The spool outlives maps (a new map file, another mesh on the same spool): a committed upload is
// answered with its report only if this map holds its session; otherwise it is reset, so that its
// chunks start it again and the sortie is ingested into this map.
void IngestService::CheckCommitted() {
  const std::shared_ptr<const map::Map> map = replica_->map();
  for (const std::string& id : spool_->UploadIds()) {
    const SpooledUpload& u = *spool_->Find(id);
    if (u.state != msg::UploadState::kCommitted) continue;
    if (!u.sent_session || FindSession(*map, *u.sent_session) == nullptr) {
      std::fprintf(stderr, "%s: upload %s was committed to another map (map %s holds no such session): it will be "
                   "ingested again\n", name().c_str(), id.c_str(), replica_->map_id().c_str());
      spool_->SetFailed(id, "committed to another map than " + replica_->map_id());
    }
    Publish(id);
  }
  committed_checked_ = true;
  std::deque<msg::SortieChunk> held;
  held.swap(held_);
  for (const msg::SortieChunk& c : held) {
    try {
      OnChunk(c);
    } catch (const std::exception& e) {
      Reject("sortie chunk", e.what());
    }
  }
}

void IngestService::Fail(const std::string& why) {
  std::fprintf(stderr, "%s: upload %s failed: %s\n", name().c_str(), job_->upload_id.c_str(), why.c_str());
  spool_->SetFailed(job_->upload_id, why);
  Publish(job_->upload_id);
  ++uploads_failed_;
  job_.reset();
}

void IngestService::Finish(const nlohmann::json& summary, map::MapVersion version, size_t landmarks_total,
                           const std::string& summary_error) {
  nlohmann::json report = ingest::IngestJson(job_->update, summary, version, landmarks_total, replica_->map_id());
  if (!summary_error.empty()) report["summarization_error"] = summary_error;
  spool_->SetCommitted(job_->upload_id, report.dump(), options_.keep_sorties);
  Publish(job_->upload_id);
  ++uploads_committed_;
  std::fprintf(stderr, "%s: upload %s committed: %s session %lld, map version %lld\n", name().c_str(),
               job_->upload_id.c_str(), std::string(mapping::UpdateKindName(job_->update.decision.kind)).c_str(),
               static_cast<long long>(job_->update.session.value()), static_cast<long long>(version));
  job_.reset();
}

void IngestService::Prepare() {
  Job& job = *job_;
  const std::shared_ptr<const map::Map> map = replica_->map();
  const SpooledUpload& upload = *spool_->Find(job.upload_id);
  if (upload.sent_session && job.attempts == 0) {
    if (const map::Session* s = FindSession(*map, *upload.sent_session)) {
      Fail("the map already holds session " + std::to_string(s->id.value()) + " '" + s->name +
           "', committed before the ingest restarted (its report was lost)");
      return;
    }
  }
  ++job.attempts;
  try {
    job.prepared = mapping::PrepareUpdate(*map, spool_->SortiePath(job.upload_id), options_.ingest.update);
  } catch (const std::exception& e) {
    // A sortie the update refuses (InputError) or that breaks it: the upload fails, the service
    // goes on with the next.
    Fail(e.what());
    return;
  }
  const map::SessionInfo& session = SessionOf(job.prepared->commit);
  job.session = {session.name, session.start_ns, session.end_ns};
  spool_->SetSentSession(job.upload_id, job.session);
  commits_->Send(replica_->map_id(), job.prepared->commit);
  job.phase = Job::Phase::kCommitting;
  job.deadline_ns = now_ns_ + Ns(options_.commit_timeout_s);
}

void IngestService::OnCommitResult(const msg::CommitResult& r) {
  if (!job_ || job_->phase != Job::Phase::kCommitting) return;
  Job& job = *job_;
  if (r.accepted) {
    map::CommitOutcome outcome;
    outcome.applied = true;
    outcome.version = static_cast<map::MapVersion>(r.map_version);
    const size_t landmarks = job.prepared->snapshot_landmarks + job.prepared->result.landmarks_added;
    job.update = mapping::CompleteUpdate(std::move(*job.prepared), outcome, landmarks);
    job.prepared.reset();
    job.phase = Job::Phase::kWaitReplica;
    job.wait_version = r.map_version;
    job.deadline_ns.reset();
    return;
  }
  if (r.stale && job.attempts < options_.ingest.max_attempts) {
    std::fprintf(stderr, "%s: upload %s: %s; preparing it again on version %llu\n", name().c_str(),
                 job.upload_id.c_str(), r.reason.c_str(), static_cast<unsigned long long>(r.map_version));
    ++stale_redone_;
    job.prepared.reset();
    job.phase = Job::Phase::kWaitMap;
    job.wait_version = r.map_version;
    job.deadline_ns.reset();
    return;
  }
  Fail(r.stale ? "still stale after " + std::to_string(job.attempts) + " attempts: " + r.reason : r.reason);
}

void IngestService::OnSummarizeResult(const msg::SummarizeResult& r) {
  if (!job_ || job_->phase != Job::Phase::kSummarizing || r.request_id != job_->request_id) return;
  if (!r.ok) {
    Finish(nlohmann::json(), job_->update.version, job_->update.landmarks_total, r.error);
    return;
  }
  const nlohmann::json summary = nlohmann::json::parse(r.result_json);
  Finish(summary, static_cast<map::MapVersion>(r.map_version), summary.at("kept").get<size_t>());
}

bool IngestService::Step() {
  if (!job_) {
    if (queue_.empty()) return false;
    job_.emplace();
    job_->upload_id = queue_.front();
    queue_.pop_front();
    Publish(job_->upload_id);
    return true;
  }
  Job& job = *job_;
  const std::shared_ptr<const map::Map> map = replica_->map();
  const bool map_reached = map != nullptr && static_cast<uint64_t>(map->version()) >= job.wait_version;
  switch (job.phase) {
    case Job::Phase::kWaitMap:
      if (!map_reached) return false;
      Prepare();
      return true;
    case Job::Phase::kWaitReplica: {
      if (!map_reached) return false;
      // The store's answer names the version, not the session: the replica at that version has it.
      if (const map::Session* s = FindSession(*map, job.session)) {
        job.update.session = s->id;
      } else {
        CountError("upload " + job.upload_id + ": session '" + job.session.name + "' is not in the map at version " +
                   std::to_string(map->version()));
      }
      // An observation session committed on a later version than its snapshot: only the map
      // knows the total.
      if (job.update.version != job.update.base_version + 1 && map->version() == job.update.version) {
        job.update.landmarks_total = map->landmarks().size();
      }
      if (!ingest::NeedsSummary(job.update, options_.ingest)) {
        Finish(nlohmann::json(), job.update.version, job.update.landmarks_total);
        return true;
      }
      job.request_id = name() + "/" + std::to_string(now_ns_) + "/" + std::to_string(next_request_++);
      job.phase = Job::Phase::kSummarizing;
      job.deadline_ns = now_ns_ + Ns(options_.summarize_timeout_s);
      return true;
    }
    case Job::Phase::kSummarizing: {
      // A queue topic is volatile: the request waits until a summarizer listens.
      if (job.request_sent || io_->requests.MatchedReaders() == 0) return false;
      msg::SummarizeRequest request;
      request.header.stamp_ns = now_ns_;
      request.request_id = job.request_id;
      request.map_id = replica_->map_id();
      request.map_version = static_cast<uint64_t>(job.update.version);
      request.budget = *options_.ingest.budget;
      request.solver = msg::ParseSummarizationSolver(summarization::SolverName(options_.ingest.summarization.solver));
      request.time_limit_s = options_.ingest.summarization.time_limit_s;
      io_->requests.Write(request);
      CountOut();
      job.request_sent = true;
      return true;
    }
    case Job::Phase::kCommitting:
      return false;
  }
  return false;
}

size_t IngestService::OnSpin() {
  size_t n = 0;
  try {
    if (replica_->Spin()) ++n;
  } catch (const InputError& e) {
    Reject("map chunk", e.what());
  }
  if (!committed_checked_ && replica_->map() != nullptr) CheckCommitted();
  n += TakeEach(io_->chunks, "sortie chunk", [&](const msg::SortieChunk& c) { OnChunk(c); });
  if (const std::optional<msg::CommitResult> r = commits_->Spin()) {
    ++n;
    OnCommitResult(*r);
  }
  n += TakeEach(io_->results, "summarize result", [&](const msg::SummarizeResult& r) { OnSummarizeResult(r); });
  if (Step()) ++n;
  return n;
}

void IngestService::Tick(int64_t now_ns) {
  now_ns_ = now_ns;
  if (!replica_) return;
  replica_->Tick(now_ns);
  commits_->Tick(now_ns);
  if (job_ && job_->deadline_ns && now_ns > *job_->deadline_ns) {
    if (job_->phase == Job::Phase::kCommitting) {
      commits_->Abandon();
      Fail("no answer from the map store within " + std::to_string(options_.commit_timeout_s) + " s");
    } else if (job_->phase == Job::Phase::kSummarizing) {
      Finish(nlohmann::json(), job_->update.version, job_->update.landmarks_total,
             "no answer from the summarizer within " + std::to_string(options_.summarize_timeout_s) + " s");
    }
  }
  if (now_ns >= next_status_ns_) {
    next_status_ns_ = now_ns + Ns(options_.status_period_s);
    std::vector<std::string> dirty;
    for (const auto& [id, d] : dirty_) dirty.push_back(id);
    for (const std::string& id : dirty) Publish(id);
  }
}

}  // namespace perennial::services
