# Keypoints and binary descriptors from images (OpenCV), descriptor matching with a FLANN LSH index,
# projection-guided matching. OpenCV and FLANN stay private: the public API speaks msg:: types.
perennial_add_library(features
  SOURCES src/extractor.cc src/matching.cc src/guided_matching.cc src/hamming.cc src/sortie_features.cc
  PUBLIC_LINK perennial::io perennial::msg perennial::geometry Eigen3::Eigen
  PRIVATE_LINK opencv_core opencv_imgproc opencv_imgcodecs opencv_features2d opencv_flann)
