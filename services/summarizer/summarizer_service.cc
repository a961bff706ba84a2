#include "summarizer_service.h"

#include <cstdio>
#include <sstream>

#include "perennial/common/error.h"

namespace perennial::services {

struct SummarizerService::Io {
  explicit Io(const dds::Participant& p)
      : request_topic(p, dds::topics::kSummarizeRequest),
        result_topic(p, dds::topics::kSummarizeResult),
        requests(p, request_topic),
        results(p, result_topic) {}
  dds::Topic<msg::SummarizeRequest> request_topic;
  dds::Topic<msg::SummarizeResult> result_topic;
  dds::Reader<msg::SummarizeRequest> requests;
  dds::Writer<msg::SummarizeResult> results;
};

SummarizerService::SummarizerService(const dds::Participant& participant, const std::string& name)
    : Node("summarizer", name, participant) {}

SummarizerService::~SummarizerService() = default;

void SummarizerService::OnConfigure(YamlFields& f) {
  SummarizerServiceOptions o;
  summarization::ProblemOptions& p = o.summarizer.problem;
  uint64_t min_per_vertex = p.min_landmarks_per_vertex;
  f.GetUint64("min_per_vertex", 1, 1000000, &min_per_vertex);
  p.min_landmarks_per_vertex = static_cast<uint32_t>(min_per_vertex);
  f.GetNumber("session_weight", 0.0, 1e6, &p.session_weight);
  f.GetNumber("observation_weight", 0.0, 1e6, &p.observation_weight);
  f.GetNumber("slack_cost", 0.0, 1e9, &p.slack_cost);
  f.GetNumber("mip_gap", 0.0, 0.999, &o.summarizer.mip_gap);
  f.GetInt("max_attempts", 1, 1000, &o.max_attempts);
  f.GetUint64("commit_chunk_bytes", 1024, 1 << 20, &o.commit_chunk_bytes);
  f.GetNumber("commit_timeout_s", 0.1, 1e6, &o.commit_timeout_s);
  f.GetNumber("commit_resend_s", 0.1, 1e6, &o.commit_resend_s);
  // The budget comes with each request; any valid one checks the rest.
  summarization::SummarizerOptions probe = o.summarizer;
  probe.problem.budget = 1;
  std::string why;
  if (!probe.Check(&why)) f.Fail("options", why);
  options_ = o;
  io_ = std::make_unique<Io>(participant());
  replica_ = std::make_unique<service::MapReplica>(participant(), name());
  commits_ = std::make_unique<service::CommitSender>(participant(), name(), o.commit_chunk_bytes, o.commit_resend_s);
  Watch(io_->requests);
  Watch(commits_->result_reader());
  Watch(replica_->version_reader());
  Watch(replica_->chunk_reader());
}

std::string SummarizerService::EffectiveOptions() const {
  const summarization::ProblemOptions& p = options_.summarizer.problem;
  std::ostringstream s;
  s << "min_per_vertex: " << p.min_landmarks_per_vertex << "\nsession_weight: " << p.session_weight
    << "\nobservation_weight: " << p.observation_weight << "\nslack_cost: " << p.slack_cost
    << "\nmip_gap: " << options_.summarizer.mip_gap << "\nmax_attempts: " << options_.max_attempts
    << "\ncommit_chunk_bytes: " << options_.commit_chunk_bytes << "\ncommit_timeout_s: " << options_.commit_timeout_s
    << "\ncommit_resend_s: " << options_.commit_resend_s;
  return s.str();
}

nlohmann::json SummarizerService::Detail() const {
  const auto map = replica_ ? replica_->map() : nullptr;
  return {{"map_version", map ? map->version() : 0},
          {"queued", queue_.size()},
          {"working", job_ ? nlohmann::json(job_->request.request_id) : nlohmann::json()},
          {"committing", job_ && job_->committing},
          {"summaries", summaries_},
          {"failures", failures_},
          {"stale_redone", stale_redone_},
          {"commits_resent", commits_ ? commits_->resends() : 0}};
}

void SummarizerService::Answer(bool ok, uint64_t map_version, const std::string& result_json,
                               const std::string& error) {
  msg::SummarizeResult r;
  r.header.stamp_ns = now_ns_;
  r.request_id = job_->request.request_id;
  r.ok = ok;
  r.map_version = map_version;
  r.result_json = result_json;
  r.error = error;
  io_->results.Write(r);
  CountOut();
  if (ok) {
    ++summaries_;
  } else {
    ++failures_;
    std::fprintf(stderr, "%s: request %s failed: %s\n", name().c_str(), r.request_id.c_str(), error.c_str());
  }
  job_.reset();
}

void SummarizerService::Solve() {
  Job& job = *job_;
  const std::shared_ptr<const map::Map> map = replica_->map();
  summarization::SummarizerOptions o = options_.summarizer;
  o.problem.budget = job.request.budget;
  o.solver = summarization::ParseSolver(msg::SummarizationSolverName(job.request.solver));
  o.time_limit_s = job.request.time_limit_s;
  ++job.attempts;
  try {
    job.result = summarization::Summarize(*map, o);
  } catch (const std::exception& e) {
    Answer(false, static_cast<uint64_t>(map->version()), "", e.what());
    return;
  }
  job.landmarks_before = map->landmarks().size();
  const map::MapVersion version = map->version();
  if (job.result.removed.empty()) {
    Answer(true, static_cast<uint64_t>(version),
           summarization::SummaryJson(job.result, job.landmarks_before, version, version).dump(), "");
    return;
  }
  commits_->Send(replica_->map_id(), summarization::RemovalCommit(job.result));
  job.committing = true;
  job.deadline_ns = now_ns_ + static_cast<int64_t>(options_.commit_timeout_s * 1e9);
}

void SummarizerService::OnCommitResult(const msg::CommitResult& r) {
  if (!job_ || !job_->committing) return;
  Job& job = *job_;
  job.committing = false;
  job.deadline_ns.reset();
  if (r.accepted) {
    Answer(true, r.map_version,
           summarization::SummaryJson(job.result, job.landmarks_before, job.result.map_version,
                                      static_cast<map::MapVersion>(r.map_version))
               .dump(),
           "");
    return;
  }
  if (r.stale && job.attempts < options_.max_attempts) {
    ++stale_redone_;
    job.wait_version = r.map_version;
    return;
  }
  Answer(false, r.map_version, "",
         r.stale ? "still stale after " + std::to_string(job.attempts) + " attempts: " + r.reason : r.reason);
}

bool SummarizerService::Step() {
  if (!job_) {
    if (queue_.empty()) return false;
    job_.emplace();
    job_->request = std::move(queue_.front());
    job_->wait_version = job_->request.map_version;
    queue_.pop_front();
    return true;
  }
  if (job_->committing) return false;
  const std::shared_ptr<const map::Map> map = replica_->map();
  if (map == nullptr || static_cast<uint64_t>(map->version()) < job_->wait_version) return false;
  if (replica_->map_id() != job_->request.map_id) {
    Answer(false, job_->request.map_version, "", "this summarizer follows map '" + replica_->map_id() + "'");
    return true;
  }
  Solve();
  return true;
}

size_t SummarizerService::OnSpin() {
  size_t n = 0;
  try {
    if (replica_->Spin()) ++n;
  } catch (const InputError& e) {
    Reject("map chunk", e.what());
  }
  n += TakeEach(io_->requests, "summarize request", [&](const msg::SummarizeRequest& r) { queue_.push_back(r); });
  if (const std::optional<msg::CommitResult> r = commits_->Spin()) {
    ++n;
    OnCommitResult(*r);
  }
  if (Step()) ++n;
  return n;
}

void SummarizerService::Tick(int64_t now_ns) {
  now_ns_ = now_ns;
  if (!replica_) return;
  replica_->Tick(now_ns);
  commits_->Tick(now_ns);
  if (job_ && job_->deadline_ns && now_ns > *job_->deadline_ns) {
    commits_->Abandon();
    job_->committing = false;
    Answer(false, job_->request.map_version, "",
           "no answer from the map store within " + std::to_string(options_.commit_timeout_s) + " s");
  }
}

}  // namespace perennial::services
