# The service framework: the Node lifecycle and counters every service has, and the main that
# runs one as a process. Services link it; libs/ never do.
perennial_add_library(service
  SOURCES src/node.cc src/runner.cc src/map_replica.cc src/commit_sender.cc
  PUBLIC_LINK perennial::dds perennial::map perennial::common nlohmann_json::nlohmann_json
  PRIVATE_LINK CLI11::CLI11)
