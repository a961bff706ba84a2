# Building sessions of the map from keyframes with known poses: feature tracks, triangulation and
# Ceres refinement of the landmarks; the map update (offline localization, rich or observation
# session, bundle adjustment against the fixed map) in two phases: prepared on a map snapshot,
# committed with map::ApplyCommit on the version it was computed on.
perennial_add_library(mapping
  SOURCES src/triangulation.cc src/session_builder.cc src/session_adjustment.cc src/map_update.cc
  PUBLIC_LINK perennial::map perennial::io perennial::msg perennial::geometry perennial::features perennial::localization
  PRIVATE_LINK Ceres::ceres nlohmann_json::nlohmann_json)
