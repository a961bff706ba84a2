#include "perennial/service/node.h"

#include <unistd.h>

#include <cstdio>

#include "perennial/common/error.h"
#include "perennial/dds/topics.h"

namespace perennial::service {

namespace {

std::string HostName() {
  char buffer[256] = {};
  if (::gethostname(buffer, sizeof(buffer) - 1) != 0) return "unknown";
  return buffer;
}

}  // namespace

struct Node::StatusWriter {
  explicit StatusWriter(const dds::Participant& participant)
      : topic(participant, dds::topics::kServiceStatus), writer(participant, topic) {}
  dds::Topic<msg::ServiceStatus> topic;
  dds::Writer<msg::ServiceStatus> writer;
};

Node::Node(std::string kind, std::string name, const dds::Participant& participant)
    : kind_(std::move(kind)), name_(std::move(name)), participant_(participant),
      status_(std::make_unique<StatusWriter>(participant)) {
  if (name_.empty()) throw InputError(kind_ + ": an instance needs a name");
}

Node::~Node() = default;

bool Node::Configure(const YAML::Node& options, const std::string& subject, std::string* error) {
  if (state_ != LifecycleState::kUnconfigured) {
    *error = name_ + ": configure from state " + std::string(msg::LifecycleStateName(state_));
    return false;
  }
  try {
    const YAML::Node document = options.IsNull() ? YAML::Node(YAML::NodeType::Map) : options;
    YamlFields fields(document, "", subject);
    OnConfigure(fields);
    fields.Finish();
  } catch (const std::exception& e) {  // InputError from the fields, or yaml-cpp's own
    *error = e.what();
    readers_.clear();
    return false;
  }
  state_ = LifecycleState::kInactive;
  return true;
}

bool Node::Activate(std::string* error) {
  if (state_ != LifecycleState::kInactive) {
    *error = name_ + ": activate from state " + std::string(msg::LifecycleStateName(state_));
    return false;
  }
  try {
    OnActivate();
  } catch (const Error& e) {
    *error = e.what();
    return false;
  }
  state_ = LifecycleState::kActive;
  return true;
}

bool Node::Deactivate(std::string* error) {
  if (state_ != LifecycleState::kActive) {
    *error = name_ + ": deactivate from state " + std::string(msg::LifecycleStateName(state_));
    return false;
  }
  try {
    OnDeactivate();
  } catch (const Error& e) {
    *error = e.what();
    CountError(e.what());
  }
  state_ = LifecycleState::kInactive;
  return true;
}

void Node::Shutdown() {
  if (state_ == LifecycleState::kFinalized) return;
  std::string ignored;
  if (state_ == LifecycleState::kActive) Deactivate(&ignored);
  try {
    OnShutdown();
  } catch (const std::exception& e) {
    CountError(std::string("shutdown: ") + e.what());
  }
  state_ = LifecycleState::kFinalized;
}

size_t Node::SpinOnce() {
  if (state_ != LifecycleState::kActive) return 0;
  try {
    return OnSpin();
  } catch (const InputError& e) {
    Reject("input", e.what());
  } catch (const std::exception& e) {
    CountError(e.what());
  }
  return 0;
}

void Node::Tick(int64_t now_ns) { (void)now_ns; }

nlohmann::json Node::Detail() const { return nlohmann::json::object(); }

void Node::Reject(std::string_view what, const std::string& why) {
  ++counters_.samples_rejected;
  counters_.last_error = std::string(what) + ": " + why;
  auto it = rejected_by_kind_.find(what);
  if (it == rejected_by_kind_.end()) {
    rejected_by_kind_.emplace(std::string(what), 1);
    std::fprintf(stderr, "%s: rejected %.*s: %s (further ones are counted, not logged)\n", name_.c_str(),
                 static_cast<int>(what.size()), what.data(), why.c_str());
  } else {
    ++it->second;
  }
}

void Node::CountError(const std::string& why) {
  ++counters_.errors;
  counters_.last_error = why;
  std::fprintf(stderr, "%s: error: %s\n", name_.c_str(), why.c_str());
}

void Node::PublishStatus(int64_t stamp_ns) {
  status_requested_ = false;
  msg::ServiceStatus s;
  s.header.stamp_ns = stamp_ns;
  s.name = name_;
  s.service = kind_;
  s.host = HostName();
  s.pid = static_cast<int32_t>(::getpid());
  s.state = state_;
  s.samples_in = counters_.samples_in;
  s.samples_out = counters_.samples_out;
  s.samples_rejected = counters_.samples_rejected;
  s.errors = counters_.errors;
  s.last_error = counters_.last_error;
  nlohmann::json detail = Detail();
  nlohmann::json rejected = nlohmann::json::object();
  for (const auto& [what, n] : rejected_by_kind_) rejected[what] = n;
  detail["rejected"] = rejected;
  // What Cyclone dropped before the service saw it (DroppedByDds), over the watched readers.
  dds::ReaderBase::Losses dropped;
  for (const dds::ReaderBase* reader : readers_) {
    const dds::ReaderBase::Losses r = reader->DroppedByDds();
    dropped.lost += r.lost;
    dropped.rejected += r.rejected;
  }
  detail["dds_lost"] = dropped.lost;
  detail["dds_rejected"] = dropped.rejected;
  s.detail_json = detail.dump();
  try {
    status_->writer.Write(s);
  } catch (const std::exception& e) {
    CountError(std::string("status: ") + e.what());
  }
}

}  // namespace perennial::service
