# Integration tests of the mesh: the real service executables on DDS over loopback, each test
# with a discovery tag of its own.
file(GLOB MESH_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
list(FILTER MESH_TESTS EXCLUDE REGEX "/kitti_camera_test\\.cc$")  # below, with the real-data tests
foreach(src IN LISTS MESH_TESTS)
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "_test$" "" name ${name})
  perennial_add_test(mesh_${name} SOURCES ${src}
    LINK perennial::dds perennial::io perennial::localization perennial::common perennial_idl nlohmann_json::nlohmann_json
    LABELS mesh)
  add_dependencies(test_mesh_${name} perennial perennial-map-store perennial-landmark-selector
                   perennial-pose-solver perennial-odometry perennial-ingest perennial-summarizer
                   perennial-camera-frontend)
endforeach()

# KITTI 07's images through the camera front-end against `perennial localize`: a real-data test
# (skips without the shared data, fails in CI), labelled so that both `ctest -L real_data` and
# `ctest -L mesh` select it (-L is a regular expression).
perennial_add_test(mesh_kitti_camera SOURCES kitti_camera_test.cc
  LINK perennial::localization nlohmann_json::nlohmann_json LABELS mesh_real_data)
add_dependencies(test_mesh_kitti_camera perennial perennial-map-store perennial-landmark-selector
                 perennial-pose-solver perennial-odometry perennial-camera-frontend)
