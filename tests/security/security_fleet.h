#pragma once
// A fleet's DDS Security credentials for a test, made by deploy/security/make-fleet.sh into a
// folder of the test's own (certificates are never kept in the repository), and the Cyclone DDS
// configuration of one identity.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>

#include "perennial/testing/command.h"
#include "perennial/testing/data.h"

namespace perennial::testing {

// Whether openssl, which make-fleet.sh needs, is on the PATH (else the test skips, saying so).
inline bool HaveOpenssl() { return RunCommand("command -v openssl").exit_code == 0; }

// deploy/security/make-fleet.sh ARGS; throws with its stderr when it fails.
inline void MakeFleet(const std::string& args) {
  const std::filesystem::path script = SourceDir() / "deploy" / "security" / "make-fleet.sh";
  const CommandResult r = RunCommand(ShellQuote(script.string()) + " " + args);
  if (r.exit_code != 0) throw std::runtime_error("make-fleet.sh " + args + " failed: " + r.err);
}

inline std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// The configuration make-fleet.sh wrote for `identity`: the loopback profile with its Security.
inline std::string IdentityConfig(const std::filesystem::path& fleet, const std::string& identity) {
  return ReadText(fleet / (identity + ".xml"));
}

}  // namespace perennial::testing
