# What a vehicle's downlink would carry under the encodings a vehicle-side landmark cache allows,
# measured on the selections of real runs (issue 11: the design study before the protocol).
perennial_add_benchmark(downlink SOURCES downlink_bench.cc
  LINK perennial::localization perennial::features perennial::msg nlohmann_json::nlohmann_json CLI11::CLI11)
