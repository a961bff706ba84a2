# Malformed samples on every topic of a recorded mesh run, at its rate, for run.sh's soak of the
# services (issue 12): no crash, no leak, no missed valid sample.
perennial_add_benchmark(malformed SOURCES malformed_bench.cc
  LINK perennial::io perennial::msg perennial::dds nlohmann_json::nlohmann_json CLI11::CLI11)
