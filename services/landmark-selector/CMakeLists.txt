# The landmark selector: localization::LandmarkSelector over a replica of the map.
perennial_add_library(landmark_selector_service SOURCES landmark_selector_service.cc
  PUBLIC_LINK perennial::service perennial::localization)
target_include_directories(perennial_landmark_selector_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
perennial_add_service(perennial-landmark-selector SOURCES main.cc LINK perennial::landmark_selector_service)
