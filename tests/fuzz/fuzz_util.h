#pragma once
// What the fuzz targets share: the scratch files through which they feed parsers that read only
// from a path, and the split of one input into several files.
//
// A target's LLVMFuzzerTestOneInput either returns 0 or crashes: a parser may return a value or
// throw perennial::InputError for any input, and anything else (another exception, a sanitizer
// report, a leak, a hang) is a finding. Each target catches InputError and nothing else.
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

namespace perennial::fuzz {

// A private folder under the system's temporary folder, removed at exit. Several fuzzer
// processes (libFuzzer's -jobs, CI running targets side by side) each get their own.
inline const std::filesystem::path& ScratchDir(std::string_view target) {
  static const std::filesystem::path dir = [&] {
    std::filesystem::path d = std::filesystem::temp_directory_path() /
                              ("perennial-" + std::string(target) + "-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  static const bool cleanup = [] {
    std::atexit([] {
      std::error_code ignored;
      std::filesystem::remove_all(dir, ignored);
    });
    return true;
  }();
  (void)cleanup;
  return dir;
}

// Writes `bytes` to `path` (creating its folder), replacing what was there.
inline void WriteFile(const std::filesystem::path& path, std::string_view bytes) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// The parts of `input` between NUL bytes: one input carries several text files this way (the
// files of a dataset folder). Text files hold no NUL, so nothing of interest is lost.
inline std::vector<std::string_view> SplitParts(std::string_view input) {
  std::vector<std::string_view> parts;
  for (size_t start = 0;;) {
    const size_t end = input.find('\0', start);
    parts.push_back(input.substr(start, end == std::string_view::npos ? std::string_view::npos : end - start));
    if (end == std::string_view::npos) break;
    start = end + 1;
  }
  return parts;
}

inline std::string_view AsText(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

}  // namespace perennial::fuzz
