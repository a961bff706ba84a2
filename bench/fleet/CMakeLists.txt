# The cloud side under a fleet (issue 11): N vehicles' recorded requests against a running mesh's
# landmark selector and map store; selection latency and the cloud's CPU (run.sh drives it).
perennial_add_benchmark(fleet SOURCES fleet_bench.cc
  LINK perennial::dds perennial::io perennial::localization perennial::msg nlohmann_json::nlohmann_json CLI11::CLI11)
