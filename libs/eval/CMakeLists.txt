# Trajectories: the TUM and KITTI text formats, association, alignment (SE(3), Sim(3)) and the
# absolute and relative pose errors, as evaluation tools compute them.
perennial_add_library(eval
  SOURCES src/trajectory.cc src/trajectory_metrics.cc
  PUBLIC_LINK perennial::geometry perennial::common Eigen3::Eigen)
