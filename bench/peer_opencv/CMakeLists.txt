# The peer a user reaches for first: a stock OpenCV pipeline (ORB, brute-force Hamming with a ratio
# test, pairwise triangulation from ground-truth poses, solvePnPRansac + LM refinement) on the
# shared KITTI 07 and EuRoC V1_01 excerpts. Prints its figures as JSON (see README.md).
perennial_add_benchmark(peer_opencv SOURCES peer_opencv_bench.cc
  LINK perennial::io perennial::eval perennial::geometry perennial::common ${OpenCV_LIBS}
       nlohmann_json::nlohmann_json CLI11::CLI11)
