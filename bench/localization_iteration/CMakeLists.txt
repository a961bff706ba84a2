# One whole localization iteration (candidates, ranking and selection, guided matching, RANSAC and
# refinement, feedback) through the LandmarkSelector and PoseTracker on a synthetic road scene at the paper's scale,
# against the 100 Hz bar; also the same iteration split into its public pieces.
perennial_add_benchmark(localization_iteration SOURCES localization_iteration_bench.cc
  LINK perennial::localization perennial::sim nlohmann_json::nlohmann_json CLI11::CLI11)
