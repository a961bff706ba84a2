# The vehicle's odometry: wheel increments checked and republished for the pose solver.
perennial_add_library(odometry_service SOURCES odometry_service.cc PUBLIC_LINK perennial::service)
target_include_directories(perennial_odometry_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
perennial_add_service(perennial-odometry SOURCES main.cc LINK perennial::odometry_service)
