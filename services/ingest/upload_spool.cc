#include "upload_spool.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

#include "perennial/common/error.h"

namespace perennial::services {
namespace {

namespace fs = std::filesystem;

// A chunk file: this magic, then index, count (u32), offset, total_bytes (u64), crc32,
// total_crc32 (u32), in the host's byte order (the spool never leaves its machine), then the data.
constexpr char kChunkMagic[8] = {'P', 'R', 'N', 'L', 'C', 'H', 'K', '1'};
constexpr size_t kChunkHeaderBytes = sizeof(kChunkMagic) + 2 * 4 + 2 * 8 + 2 * 4;

// Writes `bytes` to `path` through a temporary file and a rename, so `path` is whole or absent.
void WriteWhole(const fs::path& path, const void* bytes, size_t size) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(static_cast<const char*>(bytes), static_cast<std::streamsize>(size));
    out.flush();
    if (!out) throw Error("cannot write " + tmp.string());
  }
  fs::rename(tmp, path);
}

std::vector<uint8_t> ReadWhole(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

template <typename T>
void Put(std::vector<uint8_t>* out, T value) {
  const auto* p = reinterpret_cast<const uint8_t*>(&value);
  out->insert(out->end(), p, p + sizeof(T));
}

template <typename T>
T Get(const std::vector<uint8_t>& in, size_t* at) {
  T value;
  std::memcpy(&value, in.data() + *at, sizeof(T));
  *at += sizeof(T);
  return value;
}

void WriteChunk(const fs::path& path, const msg::Chunk& c) {
  std::vector<uint8_t> bytes(kChunkMagic, kChunkMagic + sizeof(kChunkMagic));
  bytes.reserve(kChunkHeaderBytes + c.data.size());
  Put(&bytes, c.index);
  Put(&bytes, c.count);
  Put(&bytes, c.offset);
  Put(&bytes, c.total_bytes);
  Put(&bytes, c.crc32);
  Put(&bytes, c.total_crc32);
  bytes.insert(bytes.end(), c.data.begin(), c.data.end());
  WriteWhole(path, bytes.data(), bytes.size());
}

std::optional<msg::Chunk> ReadChunk(const fs::path& path) {
  const std::vector<uint8_t> bytes = ReadWhole(path);
  if (bytes.size() < kChunkHeaderBytes || std::memcmp(bytes.data(), kChunkMagic, sizeof(kChunkMagic)) != 0) {
    return std::nullopt;
  }
  size_t at = sizeof(kChunkMagic);
  msg::Chunk c;
  c.index = Get<uint32_t>(bytes, &at);
  c.count = Get<uint32_t>(bytes, &at);
  c.offset = Get<uint64_t>(bytes, &at);
  c.total_bytes = Get<uint64_t>(bytes, &at);
  c.crc32 = Get<uint32_t>(bytes, &at);
  c.total_crc32 = Get<uint32_t>(bytes, &at);
  c.data.assign(bytes.begin() + static_cast<std::ptrdiff_t>(at), bytes.end());
  return c;
}

msg::UploadState ParseState(const std::string& name) {
  for (const msg::UploadState s : {msg::UploadState::kReceiving, msg::UploadState::kIngesting,
                                   msg::UploadState::kCommitted, msg::UploadState::kFailed}) {
    if (msg::UploadStateName(s) == name) return s;
  }
  throw InputError("unknown upload state '" + name + "'");
}

// A sortie name is stored as a file of the upload's folder, so it must be one.
void RequirePlainFileName(const std::string& name) {
  if (name.empty() || name == "." || name == ".." || name.find('/') != std::string::npos ||
      name.find('\0') != std::string::npos || name.ends_with(".tmp") || name == "upload.json" || name == "chunks") {
    throw InputError("sortie_name '" + name + "' is not a plain file name");
  }
}

}  // namespace

std::string EscapeFileName(const std::string& id) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string out;
  for (const char ch : id) {
    const auto c = static_cast<unsigned char>(ch);
    if (std::isalnum(c) || c == '.' || c == '_' || c == '-') {
      out += ch;
    } else {
      out += '%';
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  // "." and ".." are names of their own folders.
  if (out == "." || out == "..") out = "%2E" + out.substr(1);
  return out;
}

UploadSpool::UploadSpool(fs::path dir) : dir_(std::move(dir)) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec || !fs::is_directory(dir_)) throw InputError("spool " + dir_.string() + ": cannot create it: " + ec.message());
  for (const auto& e : fs::directory_iterator(dir_)) {
    if (e.is_directory() && fs::exists(e.path() / "upload.json")) Load(e.path());
  }
}

fs::path UploadSpool::Folder(const std::string& upload_id) const { return dir_ / EscapeFileName(upload_id); }

void UploadSpool::Save(const SpooledUpload& u) const {
  nlohmann::json j = {{"upload_id", u.upload_id},     {"vehicle_id", u.vehicle_id},
                      {"sortie_name", u.sortie_name}, {"state", std::string(msg::UploadStateName(u.state))},
                      {"chunk_count", u.chunk_count}, {"error", u.error},
                      {"result_json", u.result_json}};
  if (u.sent_session) {
    j["sent_session"] = {
        {"name", u.sent_session->name}, {"start_ns", u.sent_session->start_ns}, {"end_ns", u.sent_session->end_ns}};
  }
  const std::string text = j.dump(1);
  WriteWhole(Folder(u.upload_id) / "upload.json", text.data(), text.size());
}

void UploadSpool::Load(const fs::path& folder) {
  const std::vector<uint8_t> bytes = ReadWhole(folder / "upload.json");
  Entry entry;
  SpooledUpload& u = entry.upload;
  try {
    const nlohmann::json j = nlohmann::json::parse(bytes.begin(), bytes.end());
    u.upload_id = j.at("upload_id").get<std::string>();
    u.vehicle_id = j.at("vehicle_id").get<std::string>();
    u.sortie_name = j.at("sortie_name").get<std::string>();
    u.state = ParseState(j.at("state").get<std::string>());
    u.chunk_count = j.at("chunk_count").get<uint32_t>();
    u.error = j.at("error").get<std::string>();
    u.result_json = j.at("result_json").get<std::string>();
    if (j.contains("sent_session")) {
      const nlohmann::json& s = j.at("sent_session");
      u.sent_session =
          SentSession{s.at("name").get<std::string>(), s.at("start_ns").get<int64_t>(), s.at("end_ns").get<int64_t>()};
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError("spool " + (folder / "upload.json").string() + ": " + e.what());
  }
  entry.chunks = msg::ChunkAssembler("upload " + u.upload_id);
  if (u.state == msg::UploadState::kReceiving && fs::is_directory(folder / "chunks")) {
    for (const auto& e : fs::directory_iterator(folder / "chunks")) {
      std::optional<msg::Chunk> chunk = ReadChunk(e.path());
      try {
        if (chunk) {
          entry.chunks.Add(std::move(*chunk));
          continue;
        }
      } catch (const InputError&) {
      }
      // Damaged: asked for again.
      fs::remove(e.path());
    }
  }
  if (u.state == msg::UploadState::kIngesting && !fs::exists(folder / u.sortie_name)) {
    u.state = msg::UploadState::kFailed;
    u.error = "the spooled sortie " + (folder / u.sortie_name).string() + " is gone";
    Save(u);
  }
  const std::string id = u.upload_id;
  uploads_.insert_or_assign(id, std::move(entry));
}

UploadSpool::Entry& UploadSpool::Get(const std::string& upload_id) {
  const auto it = uploads_.find(upload_id);
  Check(it != uploads_.end(), "UploadSpool: no upload " + upload_id);
  return it->second;
}

const UploadSpool::Entry& UploadSpool::Get(const std::string& upload_id) const {
  const auto it = uploads_.find(upload_id);
  Check(it != uploads_.end(), "UploadSpool: no upload " + upload_id);
  return it->second;
}

bool UploadSpool::Add(const msg::SortieChunk& c) {
  msg::Validate(c);
  RequirePlainFileName(c.sortie_name);
  if (msg::Crc32(c.chunk.data) != c.chunk.crc32) {
    throw InputError("upload " + c.upload_id + ": chunk " + std::to_string(c.chunk.index) +
                     " does not match its CRC-32");
  }
  auto it = uploads_.find(c.upload_id);
  if (it != uploads_.end() && it->second.upload.state == msg::UploadState::kFailed) {
    fs::remove_all(Folder(c.upload_id));
    uploads_.erase(it);
    it = uploads_.end();
  }
  if (it == uploads_.end()) {
    Entry entry;
    entry.upload.upload_id = c.upload_id;
    entry.upload.vehicle_id = c.vehicle_id;
    entry.upload.sortie_name = c.sortie_name;
    entry.upload.chunk_count = c.chunk.count;
    entry.chunks = msg::ChunkAssembler("upload " + c.upload_id);
    fs::create_directories(Folder(c.upload_id) / "chunks");
    Save(entry.upload);
    it = uploads_.emplace(c.upload_id, std::move(entry)).first;
  }
  Entry& e = it->second;
  SpooledUpload& u = e.upload;
  if (u.state != msg::UploadState::kReceiving) return false;
  if (c.vehicle_id != u.vehicle_id || c.sortie_name != u.sortie_name || c.chunk.count != u.chunk_count) {
    throw InputError("upload " + u.upload_id + ": a chunk of vehicle '" + c.vehicle_id + "', sortie '" + c.sortie_name +
                     "', " + std::to_string(c.chunk.count) + " chunks in an upload of vehicle '" + u.vehicle_id +
                     "', sortie '" + u.sortie_name + "', " + std::to_string(u.chunk_count) + " chunks");
  }
  // The assembler checks it against the chunks held before anything is written, so a chunk that
  // contradicts them never replaces a good one on disk.
  const bool added = e.chunks.Add(c.chunk);
  if (added) WriteChunk(Folder(u.upload_id) / "chunks" / std::to_string(c.chunk.index), c.chunk);
  if (!e.chunks.complete()) return added;
  std::vector<uint8_t> sortie;
  try {
    sortie = e.chunks.Take();
  } catch (const InputError&) {
    // Each chunk matched its CRC but the whole does not: the vehicle's file changed between
    // chunks. Nothing of it can be trusted; the upload starts again.
    fs::remove_all(Folder(u.upload_id) / "chunks");
    fs::create_directories(Folder(u.upload_id) / "chunks");
    throw;
  }
  WriteWhole(Folder(u.upload_id) / u.sortie_name, sortie.data(), sortie.size());
  fs::remove_all(Folder(u.upload_id) / "chunks");
  u.state = msg::UploadState::kIngesting;
  Save(u);
  return true;
}

msg::UploadStatus UploadSpool::Status(const std::string& upload_id) const {
  const Entry& e = Get(upload_id);
  const SpooledUpload& u = e.upload;
  msg::UploadStatus s;
  s.upload_id = u.upload_id;
  s.vehicle_id = u.vehicle_id;
  s.state = u.state;
  s.chunk_count = u.chunk_count;
  if (u.state == msg::UploadState::kReceiving) {
    s.chunks_received = e.chunks.received();
    s.missing = e.chunks.Missing(msg::UploadStatus::kMaxListedMissing);
    // Before the first chunk is back (a restart that lost them all) every chunk is missing.
    if (e.chunks.count() == 0) {
      for (uint32_t i = 0; i < std::min<uint32_t>(u.chunk_count, msg::UploadStatus::kMaxListedMissing); ++i) {
        s.missing.push_back(i);
      }
    }
  } else if (u.state == msg::UploadState::kFailed) {
    s.error = u.error;
    // A failed upload's chunks are gone; it starts again with its next chunk.
    s.chunk_count = 0;
  } else {
    s.chunks_received = u.chunk_count;
  }
  if (u.state == msg::UploadState::kCommitted) s.result_json = u.result_json;
  return s;
}

const SpooledUpload* UploadSpool::Find(const std::string& upload_id) const {
  const auto it = uploads_.find(upload_id);
  return it == uploads_.end() ? nullptr : &it->second.upload;
}

std::vector<std::string> UploadSpool::UploadIds() const {
  std::vector<std::string> ids;
  for (const auto& [id, e] : uploads_) ids.push_back(id);
  return ids;
}

std::vector<std::string> UploadSpool::Ingesting() const {
  std::vector<std::string> ids;
  for (const auto& [id, e] : uploads_) {
    if (e.upload.state == msg::UploadState::kIngesting) ids.push_back(id);
  }
  return ids;
}

fs::path UploadSpool::SortiePath(const std::string& upload_id) const {
  return Folder(upload_id) / Get(upload_id).upload.sortie_name;
}

void UploadSpool::SetSentSession(const std::string& upload_id, const SentSession& session) {
  SpooledUpload& u = Get(upload_id).upload;
  u.sent_session = session;
  Save(u);
}

void UploadSpool::SetCommitted(const std::string& upload_id, const std::string& result_json, bool keep_sortie) {
  SpooledUpload& u = Get(upload_id).upload;
  u.state = msg::UploadState::kCommitted;
  u.result_json = result_json;
  Save(u);
  if (!keep_sortie) fs::remove(Folder(upload_id) / u.sortie_name);
}

void UploadSpool::SetFailed(const std::string& upload_id, const std::string& error) {
  Entry& e = Get(upload_id);
  e.upload.state = msg::UploadState::kFailed;
  e.upload.error = error.empty() ? "failed" : error;
  e.chunks.Reset();
  Save(e.upload);
  fs::remove_all(Folder(upload_id) / "chunks");
  fs::remove(Folder(upload_id) / e.upload.sortie_name);
}

}  // namespace perennial::services
