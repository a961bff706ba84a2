// perennial upload --sortie FILE --vehicle ID: a returned vehicle's sortie sent to the mesh's
// ingest in chunks, resumed where the ingest's latched status says chunks are missing, and the
// ingest's report printed once the map update is committed (the JSON of `perennial ingest`).
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "commands.h"
#include "perennial/common/error.h"
#include "perennial/common/progress.h"
#include "perennial/dds/topics.h"
#include "perennial/msg/chunking.h"
#include "perennial/msg/messages_upload.h"

namespace perennial::cli {
namespace {

using Clock = std::chrono::steady_clock;

struct UploadArgs {
  std::string sortie;
  std::string vehicle;
  std::string upload_id;
  uint64_t chunk_bytes = 60000;
  MeshArgs mesh;
  double wait_s = 60.0;
  double timeout_s = 1800.0;
  double resend_after_s = 3.0;
  int64_t max_chunks = -1;
  bool quiet = false;
};

std::chrono::nanoseconds Seconds(double s) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(s));
}

std::vector<uint8_t> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("--sortie: cannot read " + path);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// The vehicle's side of one upload.
class Uploader {
 public:
  Uploader(const dds::Participant& p, const UploadArgs& args, std::span<const uint8_t> sortie)
      : args_(args),
        upload_id_(args.upload_id.empty() ? args.vehicle + "/" + std::filesystem::path(args.sortie).stem().string()
                                          : args.upload_id),
        splitter_(sortie, args.chunk_bytes),
        chunk_topic_(p, dds::topics::kUploadChunk),
        status_topic_(p, dds::topics::kUploadStatus),
        chunks_(p, chunk_topic_, dds::VehiclePartition(args.vehicle)),
        statuses_(p, status_topic_, dds::VehiclePartition(args.vehicle)) {}

  // The ingest's report once the upload is committed.
  std::string Run() {
    const auto deadline = Clock::now() + Seconds(args_.timeout_s);
    if (!chunks_.WaitForReaders(1, Seconds(args_.wait_s))) {
      throw InputError("no ingest takes uploads of vehicle " + args_.vehicle +
                       " (is the mesh launched, with the same --tag?)");
    }
    // The ingest's latched status of this upload, if it has one, says what it still lacks. An
    // ingest has a status writer in this vehicle's partition only once it holds an upload of the
    // vehicle, so its absence after discovery (well under a second on a link) means none.
    std::vector<uint32_t> to_send;
    if (statuses_.WaitForWriters(1, Seconds(std::min(args_.wait_s, 2.0)))) statuses_.WaitForData(Seconds(1.0));
    TakeStatuses();
    if (status_ && status_->state == msg::UploadState::kCommitted) return status_->result_json;
    if (status_ && status_->state == msg::UploadState::kFailed) earlier_failure_ = status_;
    if (status_ && status_->state == msg::UploadState::kReceiving && status_->chunk_count > 0) {
      if (status_->chunk_count != splitter_.count()) {
        throw InputError("the ingest holds " + std::to_string(status_->chunk_count) + " chunks of upload " +
                         upload_id_ + ", this sortie makes " + std::to_string(splitter_.count()) +
                         " (resume with the --chunk-bytes of the first upload)");
      }
      Log("resuming upload " + upload_id_ + ": the ingest lacks " +
          std::to_string(status_->chunk_count - status_->chunks_received) + " of " + std::to_string(splitter_.count()) +
          " chunks");
      to_send = Missing(*status_);
    } else {
      for (uint32_t i = 0; i < splitter_.count(); ++i) to_send.push_back(i);
    }
    ProgressPrinter progress(!args_.quiet);
    const ProgressCallback report = progress.Callback();
    const std::string phase = "upload " + std::filesystem::path(args_.sortie).filename().string();
    Send(to_send, deadline, report, phase);
    if (args_.max_chunks >= 0) return "";
    for (;;) {
      if (Clock::now() > deadline) {
        throw InputError("upload " + upload_id_ + " not committed within " + std::to_string(args_.timeout_s) + " s");
      }
      statuses_.WaitForData(std::chrono::milliseconds(200));
      TakeStatuses();
      if (!status_) continue;
      switch (status_->state) {
        case msg::UploadState::kCommitted:
          progress.Finish();
          return status_->result_json;
        case msg::UploadState::kFailed:
          // The earlier upload's failure, read again, is not this one's: its chunks start it anew.
          if (!(earlier_failure_ && *earlier_failure_ == *status_)) {
            throw InputError("the ingest failed upload " + upload_id_ + ": " + status_->error);
          }
          break;
        case msg::UploadState::kIngesting:
          ReportProgress(report, "ingest " + upload_id_, 0, 0);
          break;
        case msg::UploadState::kReceiving:
          // Chunks in flight are not counted yet: resend only what a status newer than the quiet
          // period still lists (an ingest busy with another sortie publishes nothing meanwhile).
          if (fresh_status_ && !status_->missing.empty() && Clock::now() - last_send_ > Seconds(args_.resend_after_s)) {
            Log("the ingest lacks " + std::to_string(status_->chunk_count - status_->chunks_received) +
                " chunks: sending them again");
            Send(Missing(*status_), deadline, report, phase);
          }
          break;
      }
    }
  }

 private:
  void Log(const std::string& line) const {
    if (!args_.quiet) std::fprintf(stderr, "%s\n", line.c_str());
  }

  // The chunks a status says the ingest lacks: those it lists, and when the list is cut short
  // (UploadStatus::kMaxListedMissing), every chunk after the last one listed too.
  static std::vector<uint32_t> Missing(const msg::UploadStatus& status) {
    std::vector<uint32_t> missing = status.missing;
    if (!missing.empty() && missing.size() < status.chunk_count - status.chunks_received) {
      for (uint32_t i = missing.back() + 1; i < status.chunk_count; ++i) missing.push_back(i);
    }
    return missing;
  }

  void TakeStatuses() {
    for (msg::UploadStatus& s : statuses_.Take()) {
      if (s.upload_id != upload_id_) continue;
      status_ = std::move(s);
      fresh_status_ = true;
    }
  }

  void Send(const std::vector<uint32_t>& indices, Clock::time_point deadline, const ProgressCallback& report,
            const std::string& phase) {
    msg::SortieChunk c;
    c.upload_id = upload_id_;
    c.vehicle_id = args_.vehicle;
    c.sortie_name = std::filesystem::path(args_.sortie).filename().string();
    uint64_t done = 0;
    for (const uint32_t i : indices) {
      if (args_.max_chunks >= 0 && sent_ >= static_cast<uint64_t>(args_.max_chunks)) return;
      c.header.stamp_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
      c.chunk = splitter_.chunk(i);
      // Back-pressure: the ingest (or the link) is behind; TryWrite has waited already.
      while (!chunks_.TryWrite(c)) {
        if (Clock::now() > deadline) throw InputError("upload " + upload_id_ + ": the ingest takes no more chunks");
      }
      ++sent_;
      ReportProgress(report, phase, ++done, indices.size());
    }
    last_send_ = Clock::now();
    fresh_status_ = false;
  }

  const UploadArgs& args_;
  std::string upload_id_;
  msg::ChunkSplitter splitter_;
  dds::Topic<msg::SortieChunk> chunk_topic_;
  dds::Topic<msg::UploadStatus> status_topic_;
  dds::Writer<msg::SortieChunk> chunks_;
  dds::Reader<msg::UploadStatus> statuses_;
  std::optional<msg::UploadStatus> status_;  // the newest
  std::optional<msg::UploadStatus> earlier_failure_;
  bool fresh_status_ = false;  // a status came since the last chunks were sent
  uint64_t sent_ = 0;
  Clock::time_point last_send_ = Clock::now();
};

void Run(const UploadArgs& args) {
  if (args.vehicle.empty()) throw InputError("--vehicle must name the vehicle");
  if (args.chunk_bytes == 0) throw InputError("--chunk-bytes must be > 0");
  const std::vector<uint8_t> sortie = ReadFile(args.sortie);
  const dds::Domain domain(MeshDomainOptions(args.mesh));
  const dds::Participant participant(domain);
  Uploader uploader(participant, args, sortie);
  const std::string report = uploader.Run();
  if (!report.empty()) PrintJson(nlohmann::json::parse(report));
}

}  // namespace

void RegisterUploadCommands(CLI::App& app) {
  auto args = std::make_shared<UploadArgs>();
  CLI::App* cmd = app.add_subcommand(
      "upload",
      "Upload a returned vehicle's sortie to the mesh's ingest in chunks (resumed where the ingest's status says "
      "chunks are missing) and print the ingest's report, as `perennial ingest` prints it, once the map update is "
      "committed");
  cmd->add_option("--sortie", args->sortie, "Recording (MCAP) of the sortie")->required();
  cmd->add_option("--vehicle", args->vehicle, "The vehicle id (its partition vehicle/<id>)")->required();
  cmd->add_option("--upload-id", args->upload_id, "The upload's id (default: VEHICLE/the file's stem)");
  cmd->add_option("--chunk-bytes", args->chunk_bytes, "Bytes per chunk")->capture_default_str();
  AddMeshOptions(cmd, &args->mesh);
  cmd->add_option("--wait", args->wait_s, "Seconds to wait for an ingest to listen")->capture_default_str();
  cmd->add_option("--timeout", args->timeout_s, "Seconds to wait for the upload to be committed")
      ->capture_default_str();
  cmd->add_option("--resend-after", args->resend_after_s,
                  "Seconds a chunk the ingest reports missing may still be in flight before it is sent again")
      ->capture_default_str();
  cmd->add_option("--max-chunks", args->max_chunks,
                  "Send at most this many chunks, then stop without waiting (a link that drops; for tests)");
  cmd->add_flag("--quiet", args->quiet, "No progress on stderr");
  cmd->callback([args] { Run(*args); });
}

}  // namespace perennial::cli
