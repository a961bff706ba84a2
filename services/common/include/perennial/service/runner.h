#pragma once
// The main of a service executable (build/bin/perennial-<service>): the command line, the
// options file, the DDS domain, the lifecycle and the loop. It holds no service logic:
//
//   int main(int argc, char** argv) {
//     return perennial::service::ServiceMain(argc, argv, "landmark-selector", MakeLandmarkSelector);
//   }
//
// Command line: --name NAME (default: the service's kind), --options FILE (YAML; absent: the
// defaults), --dds PROFILE (a built-in Cyclone DDS profile: loopback, vehicle, cloud; or a path
// to an XML file), --domain-id N, --tag TAG (Discovery/Tag; default $PERENNIAL_DDS_TAG),
// --status-period S.
//
// Start: configure (bad options: the message and exit 2), print the effective options to stdout
// as YAML, activate, publish the status. Loop: wait at most 20 ms for data on any reader, spin,
// tick, republish the status every period. SIGINT and SIGTERM end the loop; the node is then shut
// down (deactivated, flushed, finalized), the final status published, and the exit code is 0.
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "perennial/service/node.h"

namespace perennial::service {

using NodeFactory = std::function<std::unique_ptr<Node>(const dds::Participant& participant, const std::string& name)>;

int ServiceMain(int argc, char** argv, std::string_view kind, const NodeFactory& make);

// Reads an options file as YAML; InputError naming the path when it is missing or not YAML.
YAML::Node LoadOptionsFile(const std::string& path);

}  // namespace perennial::service
