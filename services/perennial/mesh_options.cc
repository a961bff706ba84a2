// The DDS connection of the commands that talk to the mesh (commands.h: MeshArgs).
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "commands.h"
#include "perennial/common/error.h"

namespace perennial::cli {

void AddMeshOptions(CLI::App* cmd, MeshArgs* args) {
  cmd->add_option("--dds", args->dds_profile, "Cyclone DDS profile (loopback, vehicle, cloud) or a Cyclone DDS *.xml file")->capture_default_str();
  cmd->add_option("--domain-id", args->domain_id, "DDS domain id")->capture_default_str();
  cmd->add_option("--tag", args->tag, "Discovery/Tag of the mesh (default $PERENNIAL_DDS_TAG)");
}

dds::DomainOptions MeshDomainOptions(const MeshArgs& args) {
  dds::DomainOptions options;
  options.domain_id = args.domain_id;
  const char* env_tag = std::getenv("PERENNIAL_DDS_TAG");
  options.tag = !args.tag.empty() ? args.tag : (env_tag != nullptr ? env_tag : "");
  // A profile name, or a Cyclone DDS configuration file (as the services take --dds).
  if (args.dds_profile.ends_with(".xml")) {
    std::ifstream in(args.dds_profile);
    if (!in) throw InputError("--dds: cannot read " + args.dds_profile);
    std::ostringstream text;
    text << in.rdbuf();
    options.config = text.str();
  } else {
    options.config = args.dds_profile;
  }
  return options;
}

}  // namespace perennial::cli
