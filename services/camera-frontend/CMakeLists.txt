# The vehicle's camera front-end: images to feature frames.
perennial_add_library(camera_frontend_service SOURCES camera_frontend_service.cc
  PUBLIC_LINK perennial::service perennial::features)
target_include_directories(perennial_camera_frontend_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
perennial_add_service(perennial-camera-frontend SOURCES main.cc LINK perennial::camera_frontend_service)
