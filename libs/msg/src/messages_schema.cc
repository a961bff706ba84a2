#include "perennial/msg/messages_schema.h"

#include <cstddef>
#include <functional>
#include <set>
#include <sstream>

#include "perennial/common/error.h"

namespace perennial::msg {

// Defined in the file CMake generates from idl/ (libs/msg/CMakeLists.txt).
struct EmbeddedIdlFile {
  const char* path;
  const char* text;
};
const EmbeddedIdlFile* EmbeddedIdlFiles(std::size_t* count);

namespace {

std::vector<std::string_view> Lines(std::string_view text) {
  std::vector<std::string_view> lines;
  while (!text.empty()) {
    const std::size_t end = text.find('\n');
    lines.push_back(text.substr(0, end));
    if (end == std::string_view::npos) break;
    text.remove_prefix(end + 1);
  }
  return lines;
}

std::string_view TrimLeft(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  return s;
}

// The quoted file of an '#include "..."' line, or empty.
std::string_view IncludedFile(std::string_view line) {
  line = TrimLeft(line);
  if (!line.starts_with('#')) return {};
  line = TrimLeft(line.substr(1));
  if (!line.starts_with("include")) return {};
  const std::size_t open = line.find('"');
  const std::size_t close = open == std::string_view::npos ? open : line.find('"', open + 1);
  if (close == std::string_view::npos) {
    throw InvariantError("embedded IDL: cannot parse include line '" + std::string(line) + "'");
  }
  return line.substr(open + 1, close - open - 1);
}

}  // namespace

std::vector<std::string> IdlFiles() {
  std::size_t count = 0;
  const EmbeddedIdlFile* files = EmbeddedIdlFiles(&count);
  std::vector<std::string> names;
  for (std::size_t i = 0; i < count; ++i) names.emplace_back(files[i].path);
  return names;
}

std::string_view IdlText(std::string_view idl_file) {
  std::size_t count = 0;
  const EmbeddedIdlFile* files = EmbeddedIdlFiles(&count);
  for (std::size_t i = 0; i < count; ++i) {
    if (idl_file == files[i].path) return files[i].text;
  }
  throw NotFoundError("IDL file '" + std::string(idl_file) + "' is not among the embedded files");
}

std::string SelfContainedIdl(std::string_view idl_file) {
  std::string out;
  std::set<std::string, std::less<>> done;
  std::set<std::string, std::less<>> in_progress;
  std::function<void(std::string_view)> append = [&](std::string_view file) {
    if (done.contains(file)) return;
    if (!in_progress.insert(std::string(file)).second) {
      throw InvariantError("embedded IDL: include cycle through '" + std::string(file) + "'");
    }
    const std::vector<std::string_view> lines = Lines(IdlText(file));
    for (std::string_view line : lines) {
      const std::string_view included = IncludedFile(line);
      if (!included.empty()) append(included);
    }
    out += "// ---- " + std::string(file) + "\n";
    for (std::string_view line : lines) {
      if (TrimLeft(line).starts_with('#')) continue;
      out += line;
      out += '\n';
    }
    done.insert(std::string(file));
  };
  append(idl_file);
  return out;
}

MessageSchema SchemaFor(std::string_view type_name, std::string_view idl_file) {
  const std::string_view prefix = "perennial::msg::";
  const std::string_view simple =
      type_name.starts_with(prefix) ? type_name.substr(prefix.size()) : type_name;
  // A cheap guard against a traits entry pointing at the wrong file.
  const std::string text(IdlText(idl_file));
  if (text.find("struct " + std::string(simple) + " {") == std::string::npos) {
    throw NotFoundError("struct " + std::string(simple) + " is not defined in " +
                        std::string(idl_file));
  }
  return MessageSchema{std::string(type_name), std::string(kSchemaEncoding),
                       SelfContainedIdl(idl_file)};
}

}  // namespace perennial::msg
