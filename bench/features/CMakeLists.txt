# Detector/descriptor choice on the shared real data (prints the table of bench/features/README.md).
perennial_add_benchmark(features_choice SOURCES feature_choice_bench.cc
  LINK perennial::features perennial::common CLI11::CLI11 yaml-cpp)
target_include_directories(bench_features_choice PRIVATE ${CMAKE_SOURCE_DIR}/tests/features)
# Extraction per image and matching 2000 keypoints against 1800 landmarks (FLANN, brute force,
# guided) on the shared real data.
perennial_add_benchmark(features_matching SOURCES matching_bench.cc
  LINK perennial::features perennial::common benchmark::benchmark)
# Descriptor aliasing on the shared real data and on simulated sorties: the share of true matches
# that the ratio test refuses (bench/features/README.md, libs/sim/scenarios/README.md).
perennial_add_benchmark(features_aliasing SOURCES aliasing_bench.cc
  LINK perennial::features perennial::io perennial::msg perennial::common CLI11::CLI11 yaml-cpp nlohmann_json::nlohmann_json)
target_include_directories(bench_features_aliasing PRIVATE ${CMAKE_SOURCE_DIR}/tests/features)
