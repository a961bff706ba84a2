# The vehicle's pose solver: localization::PoseTracker on the vehicle's topics.
perennial_add_library(pose_solver_service SOURCES pose_solver_service.cc
  PUBLIC_LINK perennial::service perennial::localization)
target_include_directories(perennial_pose_solver_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
perennial_add_service(perennial-pose-solver SOURCES main.cc LINK perennial::pose_solver_service)
