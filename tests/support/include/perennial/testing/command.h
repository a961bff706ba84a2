#pragma once
// Runs a shell command (a built binary, node, ...) for a test, capturing its exit code and output.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

namespace perennial::testing {

struct CommandResult {
  int exit_code = -1;  // -1: could not start, or ended by a signal
  std::string out;
  std::string err;
};

// Single-quoted for the shell (for paths and arguments without a single quote).
inline std::string ShellQuote(const std::string& text) { return "'" + text + "'"; }

inline CommandResult RunCommand(const std::string& command) {
  CommandResult result;
  const std::filesystem::path err_file = std::filesystem::temp_directory_path() /
                                         ("perennial_cmd_" + std::to_string(::getpid()) + ".err");
  std::FILE* pipe = ::popen((command + " 2>" + ShellQuote(err_file.string())).c_str(), "r");
  if (pipe == nullptr) return result;
  char buffer[65536];
  size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0) result.out.append(buffer, n);
  const int status = ::pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream err(err_file);
  result.err.assign(std::istreambuf_iterator<char>(err), {});
  std::error_code ec;
  std::filesystem::remove(err_file, ec);
  return result;
}

// The JSON a command printed; throws std::runtime_error naming `what`, the exit code and the
// command's stderr when it failed.
inline nlohmann::json CommandJson(const CommandResult& r, const std::string& what) {
  if (r.exit_code != 0) throw std::runtime_error(what + " failed (" + std::to_string(r.exit_code) + "): " + r.err);
  return nlohmann::json::parse(r.out);
}

}  // namespace perennial::testing
