#include "perennial/common/yaml_fields.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "perennial/common/error.h"

namespace perennial {

std::string DescribeYaml(const YAML::Node& node) {
  if (node.IsScalar()) return "'" + node.Scalar() + "'";
  if (node.IsSequence()) return "a list";
  if (node.IsMap()) return "a mapping";
  return "nothing";
}

YamlFields::YamlFields(const YAML::Node& node, std::string path, std::string subject)
    : node_(node), path_(std::move(path)), subject_(std::move(subject)) {
  if (!node.IsMap()) Fail(path_.empty() ? "the document" : path_, "must be a mapping, not " + DescribeYaml(node));
}

void YamlFields::Fail(const std::string& field, const std::string& why) const {
  throw InputError(subject_ + ": " + field + " " + why);
}

std::string YamlFields::Path(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

const YAML::Node* YamlFields::Find(std::string_view key) {
  known_.insert(std::string(key));
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    if (it->first.Scalar() == key) {
      found_.push_back(it->second);
      return &found_.back();
    }
  }
  return nullptr;
}

double YamlFields::Number(const YAML::Node& n, const std::string& field, double lo, double hi) const {
  if (!n.IsScalar()) Fail(field, "must be a number, not " + DescribeYaml(n));
  double value = 0.0;
  try {
    std::size_t used = 0;
    value = std::stod(n.Scalar(), &used);
    if (used != n.Scalar().size()) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    Fail(field, "must be a number, not '" + n.Scalar() + "'");
  }
  if (!std::isfinite(value) || value < lo || value > hi) {
    std::ostringstream s;
    s << "= " << n.Scalar() << " is out of range [" << lo << ", " << hi << "]";
    Fail(field, s.str());
  }
  return value;
}

void YamlFields::GetNumber(std::string_view key, double lo, double hi, double* out) {
  if (const YAML::Node* n = Find(key)) *out = Number(*n, Path(key), lo, hi);
}

void YamlFields::GetInt(std::string_view key, int lo, int hi, int* out) {
  if (const YAML::Node* n = Find(key)) {
    const double v = Number(*n, Path(key), lo, hi);
    if (v != std::floor(v)) Fail(Path(key), "= " + n->Scalar() + " must be a whole number");
    *out = static_cast<int>(v);
  }
}

void YamlFields::GetUint64(std::string_view key, uint64_t lo, uint64_t hi, uint64_t* out) {
  const YAML::Node* n = Find(key);
  if (n == nullptr) return;
  const std::string field = Path(key);
  if (!n->IsScalar()) Fail(field, "must be a whole number, not " + DescribeYaml(*n));
  const std::string& s = n->Scalar();
  uint64_t value = 0;
  try {
    std::size_t used = 0;
    if (s.empty() || s[0] == '-') throw std::invalid_argument("sign");
    value = std::stoull(s, &used);
    if (used != s.size()) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    Fail(field, "must be a whole number, not '" + s + "'");
  }
  if (value < lo || value > hi) {
    Fail(field, "= " + s + " is out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  *out = value;
}

void YamlFields::GetString(std::string_view key, std::string* out) {
  if (const YAML::Node* n = Find(key)) {
    if (!n->IsScalar()) Fail(Path(key), "must be text, not " + DescribeYaml(*n));
    *out = n->Scalar();
  }
}

void YamlFields::GetBool(std::string_view key, bool* out) {
  if (const YAML::Node* n = Find(key)) {
    const std::string s = n->IsScalar() ? n->Scalar() : "";
    if (s == "true") {
      *out = true;
    } else if (s == "false") {
      *out = false;
    } else {
      Fail(Path(key), "must be true or false, not " + DescribeYaml(*n));
    }
  }
}

void YamlFields::Finish() const {
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    const std::string key = it->first.IsScalar() ? it->first.Scalar() : "?";
    if (!known_.contains(key)) Fail(Path(key), "is an unknown field (value " + DescribeYaml(it->second) + ")");
  }
}

}  // namespace perennial
