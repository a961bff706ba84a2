# Integration tests of the mesh: the real service executables on DDS over loopback, each test
# with a discovery tag of its own.
file(GLOB MESH_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
foreach(src IN LISTS MESH_TESTS)
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "_test$" "" name ${name})
  perennial_add_test(mesh_${name} SOURCES ${src}
    LINK perennial::dds perennial::localization perennial_idl nlohmann_json::nlohmann_json LABELS mesh)
  add_dependencies(test_mesh_${name} perennial perennial-map-store perennial-landmark-selector
                   perennial-pose-solver perennial-odometry)
endforeach()
