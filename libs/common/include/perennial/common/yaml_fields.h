#pragma once
// Strict reading of YAML options: every key of a mapping must be asked for before Finish(),
// which names the first one nobody asked for (a misspelt option is an error, not a silent
// default), and every value is checked for its type and range. Errors are InputError
// "<subject>: <field path> <what is wrong>", e.g. "scenario city: camera.rate_hz = 0 is out of
// range [0.1, 1000]". Used by the simulator's scenario files and the services' options files.
#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <deque>
#include <set>
#include <string>
#include <string_view>

namespace perennial {

// "'text'", "a list", "a mapping" or "nothing": how a value is named in an error.
std::string DescribeYaml(const YAML::Node& node);

class YamlFields {
 public:
  // `node` must be a mapping (InputError otherwise). `path` is the field path of the mapping
  // ("" for the document); `subject` names the file in errors ("scenario city", "options
  // /etc/perennial/selector.yaml").
  YamlFields(const YAML::Node& node, std::string path, std::string subject);

  [[noreturn]] void Fail(const std::string& field, const std::string& why) const;
  // The path of `key` inside this mapping.
  std::string Path(std::string_view key) const;
  // The value of `key`, marked as asked for; nullptr when absent.
  const YAML::Node* Find(std::string_view key);

  // A finite number in [lo, hi].
  double Number(const YAML::Node& n, const std::string& field, double lo, double hi) const;
  // Each Get* leaves *out as it is when the key is absent.
  void GetNumber(std::string_view key, double lo, double hi, double* out);
  void GetInt(std::string_view key, int lo, int hi, int* out);
  void GetUint64(std::string_view key, uint64_t lo, uint64_t hi, uint64_t* out);
  void GetString(std::string_view key, std::string* out);
  void GetBool(std::string_view key, bool* out);

  // Throws for the first key that no Find/Get* asked for.
  void Finish() const;

  const std::string& subject() const { return subject_; }

 private:
  YAML::Node node_;
  std::string path_;
  std::string subject_;
  std::set<std::string> known_;
  std::deque<YAML::Node> found_;  // stable addresses for Find()
};

// Reads the sub-mapping `key` with `fn(YamlFields&)` and finishes it; `*present` tells whether
// the key was there.
template <typename Fn>
void YamlSection(YamlFields& parent, std::string_view key, bool* present, Fn&& fn) {
  const YAML::Node* n = parent.Find(key);
  if (present != nullptr) *present = n != nullptr;
  if (n == nullptr) return;
  YamlFields f(*n, parent.Path(key), parent.subject());
  fn(f);
  f.Finish();
}

}  // namespace perennial
