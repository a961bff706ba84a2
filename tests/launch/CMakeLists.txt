# `perennial launch`: the supervision policy stepped with fake processes and a fake clock, the
# POSIX process layer on shell children, and the command end to end with a stand-in service.

# The stand-in for every service executable. It stays in this folder (not build/bin), and the
# tests link it as perennial-<service> into a --bin-dir of their own, so real services are never
# shadowed.
add_executable(launch_stand_in_service stand_in_service.cc)
target_link_libraries(launch_stand_in_service PRIVATE yaml-cpp)
set_target_properties(launch_stand_in_service PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
perennial_warnings(launch_stand_in_service)

# The supervisor is compiled in from the tool's sources: it is small, DDS-free, and not a library
# of its own.
perennial_add_test(launch
  SOURCES supervisor_test.cc launch_cli_test.cc ${CMAKE_SOURCE_DIR}/services/perennial/supervisor.cc
  LINK perennial::common nlohmann_json::nlohmann_json LABELS launch)
target_include_directories(test_launch PRIVATE ${CMAKE_SOURCE_DIR}/services/perennial)
target_compile_definitions(test_launch PRIVATE
  PERENNIAL_LAUNCH_STAND_IN="$<TARGET_FILE:launch_stand_in_service>")
add_dependencies(test_launch perennial launch_stand_in_service)
