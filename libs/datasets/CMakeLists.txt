# Importers of public datasets (EuRoC / ASL, KITTI odometry) into recordings.
perennial_add_library(datasets
  SOURCES src/dataset_common.cc src/dataset_euroc.cc src/dataset_kitti.cc
  PUBLIC_LINK perennial::io perennial::msg perennial::common
  PRIVATE_LINK perennial::eval opencv_core opencv_imgcodecs yaml-cpp)
