# Offline map summarization: the landmark-budget ILP and its back-ends (CBC exact MILP, Ipopt
# relaxation with rounding and repair), and CBC on spatial blocks for fleet-scale maps.
perennial_add_library(summarization
  SOURCES src/problem.cc src/summarizer.cc src/cbc_backend.cc src/decomposition.cc
          src/ipopt_backend.cc
  PUBLIC_LINK perennial::common perennial::map nlohmann_json::nlohmann_json
  PRIVATE_LINK PkgConfig::CBC PkgConfig::IPOPT)
