# Building sessions of the map from keyframes with known poses: feature tracks, triangulation and
# Ceres refinement of the landmarks.
perennial_add_library(mapping
  SOURCES src/triangulation.cc src/session_builder.cc
  PUBLIC_LINK perennial::map perennial::io perennial::geometry perennial::features
  PRIVATE_LINK Ceres::ceres)
