#pragma once
// The ingest's spool: sortie uploads kept on disk, so that a restarted ingest keeps every chunk it
// had and the vehicle resends only the missing ones. Nothing here knows DDS.
//
// Layout: one folder per upload under the spool's folder (its upload_id, percent-escaped), holding
// upload.json (the upload's state, written whole by rename) and, while chunks arrive, chunks/<i>
// (one chunk each: a fixed header and the bytes, written by rename, so a chunk is on disk whole or
// not at all). Once every chunk is there the sortie is put together, checked against the whole
// buffer's CRC-32 and written as <sortie_name>; the chunks are then deleted. On opening, the
// chunks of unfinished uploads are read again and checked by their CRCs: a damaged or partial one
// is dropped and asked for again.
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "perennial/msg/chunking.h"
#include "perennial/msg/messages_upload.h"

namespace perennial::services {

// The session an ingest sent to the map store for an upload: how a restarted ingest recognizes
// that the commit went through before it died (the map then holds a session of this name and
// these times).
struct SentSession {
  std::string name;
  int64_t start_ns = 0;
  int64_t end_ns = 0;
};

struct SpooledUpload {
  std::string upload_id;
  std::string vehicle_id;
  std::string sortie_name;
  msg::UploadState state = msg::UploadState::kReceiving;
  uint32_t chunk_count = 0;  // 0 until the first chunk arrived
  std::string error;         // failed only
  std::string result_json;   // committed only
  std::optional<SentSession> sent_session;
};

class UploadSpool {
 public:
  // Opens the spool in `dir` (created when missing) with every upload it holds. Throws
  // InputError when `dir` cannot be created or an upload.json does not parse.
  explicit UploadSpool(std::filesystem::path dir);

  // Takes one chunk and writes it to disk. Returns true when it was new (false: a
  // retransmission, or an upload that is past receiving). A chunk of a failed upload starts it
  // again from nothing (the vehicle retries). When it completes the upload, the sortie is put
  // together, checked and written, and the upload is ingesting. Throws InputError for a chunk
  // that does not validate, contradicts the upload's other chunks (vehicle, sortie name, count,
  // sizes, CRCs), or whose sortie_name is not a plain file name; the spool is unchanged then.
  bool Add(const msg::SortieChunk& chunk);

  // The upload's status as the ingest publishes it (without a stamp). Throws InvariantError for
  // an unknown upload.
  msg::UploadStatus Status(const std::string& upload_id) const;
  const SpooledUpload* Find(const std::string& upload_id) const;
  std::vector<std::string> UploadIds() const;
  // The uploads that are ingesting (whole and checked, not committed yet), in upload_id order.
  std::vector<std::string> Ingesting() const;

  // The sortie of an ingesting or committed upload.
  std::filesystem::path SortiePath(const std::string& upload_id) const;

  void SetSentSession(const std::string& upload_id, const SentSession& session);
  // Committed with `result_json`; the sortie file is deleted unless `keep_sortie`.
  void SetCommitted(const std::string& upload_id, const std::string& result_json, bool keep_sortie);
  void SetFailed(const std::string& upload_id, const std::string& error);

  const std::filesystem::path& dir() const { return dir_; }

 private:
  struct Entry {
    SpooledUpload upload;
    msg::ChunkAssembler chunks;
  };
  std::filesystem::path Folder(const std::string& upload_id) const;
  void Save(const SpooledUpload& upload) const;
  void Load(const std::filesystem::path& folder);
  Entry& Get(const std::string& upload_id);
  const Entry& Get(const std::string& upload_id) const;

  std::filesystem::path dir_;
  std::map<std::string, Entry> uploads_;
};

// `id` with every byte outside [A-Za-z0-9._-] as %XX: a folder name, one per id.
std::string EscapeFileName(const std::string& id);

}  // namespace perennial::services
