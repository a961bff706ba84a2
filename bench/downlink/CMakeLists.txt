# One vehicle's downlink under the landmark cache and its byte budget, measured on real runs
# (issue 11): the payload sent, what the budget deferred, and the localization it left.
perennial_add_benchmark(downlink SOURCES downlink_bench.cc
  LINK perennial::localization perennial::features perennial::msg nlohmann_json::nlohmann_json CLI11::CLI11)
