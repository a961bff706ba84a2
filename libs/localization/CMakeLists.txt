# Online localization: candidate retrieval, ranking functions and the selection policy, the pose
# solver (OpenGV absolute pose inside RANSAC, Levenberg-Marquardt refinement), metrics. One .cc per header.
file(GLOB LOCALIZATION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
perennial_add_library(localization
  SOURCES ${LOCALIZATION_SOURCES}
  PUBLIC_LINK perennial::features perennial::map perennial::io perennial::eval perennial::msg perennial::geometry perennial::common Eigen3::Eigen
  PRIVATE_LINK opengv)
