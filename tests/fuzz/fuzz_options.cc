// fuzz_options: the reading of the services' YAML options files: YAML::Load as the runner does it
// (services/common runner.cc, LoadOptionsFile), then libs/common's strict YamlFields, which every
// service's OnConfigure drives with its own keys (and the scenario files too, see fuzz_scenario).
//
// The services' OnConfigure cannot be called here: each reads its options and, in the same call,
// creates its DDS readers and writers, and some open the files the options name (the map store
// its SQLite map, the ingest its spool). So this target drives YamlFields the way they do, with
// each key of the input asked for through one of the getters (chosen by the key's hash, with the
// ranges the services use), sub-mappings through YamlSection, lists as the partitions options
// read them, and a key or two left unasked so that Finish() has something to refuse.
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>

#include "fuzz_util.h"
#include "perennial/common/error.h"
#include "perennial/common/yaml_fields.h"

namespace {

using perennial::YamlFields;

void Read(YamlFields& f, const YAML::Node& node, int depth) {
  for (auto it = node.begin(); it != node.end(); ++it) {
    if (!it->first.IsScalar()) continue;  // no service asks for a key that is not text
    const std::string key = it->first.Scalar();
    const size_t h = std::hash<std::string>{}(key);
    switch (h % 11) {
      case 0: {
        double v = 0.0;
        f.GetNumber(key, 1e-6, 100.0, &v);
        break;
      }
      case 1: {
        double v = 0.0;
        f.GetNumber(key, 0.0, 1e12, &v);
        break;
      }
      case 2: {
        int v = 0;
        f.GetInt(key, 1, 1000000, &v);
        break;
      }
      case 3: {
        uint64_t v = 0;
        f.GetUint64(key, 0, uint64_t{1} << 40, &v);
        break;
      }
      case 4: {
        uint64_t v = 0;
        f.GetUint64(key, 1024, 1 << 20, &v);
        break;
      }
      case 5: {
        std::string v;
        f.GetString(key, &v);
        break;
      }
      case 6: {
        bool v = false;
        f.GetBool(key, &v);
        break;
      }
      case 7:
        if (depth < 8) {
          bool present = false;
          perennial::YamlSection(f, key, &present, [&](YamlFields& sub) { Read(sub, (*f.Find(key)), depth + 1); });
        }
        break;
      case 8:
        if (const YAML::Node* p = f.Find(key)) {
          if (!p->IsSequence() || p->size() == 0) f.Fail(key, "must be a non-empty list of partition names");
          for (const YAML::Node& n : *p) {
            if (!n.IsScalar()) f.Fail(key, "must list partition names, not " + perennial::DescribeYaml(n));
          }
        }
        break;
      case 9: {
        int v = 0;
        f.GetInt(key, -1000, 1000, &v);
        break;
      }
      default:
        break;  // unknown to the service: Finish() refuses it
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  YAML::Node document;
  try {
    document = YAML::Load(std::string(perennial::fuzz::AsText(data, size)));
  } catch (const YAML::Exception&) {
    return 0;  // LoadOptionsFile: InputError "not valid YAML"
  }
  try {
    // Node::Configure: an empty file is no options.
    const YAML::Node options = document.IsNull() ? YAML::Node(YAML::NodeType::Map) : document;
    YamlFields fields(options, "", "options fuzz.yaml");
    if (options.IsMap()) Read(fields, options, 0);
    fields.Finish();
  } catch (const perennial::InputError&) {
  }
  return 0;
}
