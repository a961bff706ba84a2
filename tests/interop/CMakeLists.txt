# Interoperability over standard RTPS: a subscriber built with eProsima Fast DDS (the default DDS
# of ROS 2), on types that fastddsgen generates from our IDL at build time, receives what the
# Cyclone DDS mesh publishes (issue 10).
#
# Fast DDS is optional for a user's clone (the rest of the project does not need it): without it
# the test is not built and configure says so. In CI (CI=true) a test that did not run is a
# failure, so there its absence stops the configure instead.
find_package(fastcdr CONFIG QUIET)
find_package(fastrtps CONFIG QUIET)
find_program(PERENNIAL_FASTDDSGEN fastddsgen)
if(NOT fastcdr_FOUND OR NOT fastrtps_FOUND OR NOT PERENNIAL_FASTDDSGEN)
  set(_interop_missing "")
  if(NOT fastrtps_FOUND OR NOT fastcdr_FOUND)
    list(APPEND _interop_missing "Fast DDS (fastrtps/fastcdr CMake packages: libfastrtps-dev)")
  endif()
  if(NOT PERENNIAL_FASTDDSGEN)
    list(APPEND _interop_missing "fastddsgen")
  endif()
  list(JOIN _interop_missing " and " _interop_missing)
  if("$ENV{CI}" STREQUAL "true")
    message(FATAL_ERROR "tests/interop: ${_interop_missing} not found; in CI (CI=true) the Fast DDS "
                        "interoperability test must run: deploy/install-deps.sh installs them")
  endif()
  message(STATUS "tests/interop: ${_interop_missing} not found: the Fast DDS interoperability test "
                 "(test_interop) is not built; deploy/install-deps.sh installs them")
  return()
endif()

# ---- Fast DDS types from our IDL ---------------------------------------------------------------
# The same files idlc compiles for Cyclone (idl/CMakeLists.txt), so both sides share one contract.
# fastddsgen follows the includes: the two topic files bring geometry.idl and chunk.idl with them,
# and it writes every file flat into the output folder ("geometry.h", ...).
get_property(_idl_base GLOBAL PROPERTY PERENNIAL_IDL_BASE_DIR)
set(_fastdds_idl ${_idl_base}/perennial/msg/localization.idl ${_idl_base}/perennial/msg/map.idl)
set(_fastdds_idl_deps ${_fastdds_idl} ${_idl_base}/perennial/msg/geometry.idl
                      ${_idl_base}/perennial/msg/chunk.idl)
set(_fastdds_dir ${CMAKE_CURRENT_BINARY_DIR}/fastdds_types)
set(_fastdds_sources "")
foreach(stem IN ITEMS geometry chunk localization map)
  list(APPEND _fastdds_sources ${_fastdds_dir}/${stem}.cxx ${_fastdds_dir}/${stem}PubSubTypes.cxx)
  list(APPEND _fastdds_headers ${_fastdds_dir}/${stem}.h ${_fastdds_dir}/${stem}PubSubTypes.h)
endforeach()
# -cs: the IDL is case sensitive (fields such as `version` next to types); -t: fastddsgen's
# preprocessor output stays in the build folder.
add_custom_command(
  OUTPUT ${_fastdds_sources} ${_fastdds_headers}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_fastdds_dir}/tmp
  COMMAND ${PERENNIAL_FASTDDSGEN} -replace -cs -I ${_idl_base} -d ${_fastdds_dir} -t ${_fastdds_dir}/tmp
          ${_fastdds_idl}
  DEPENDS ${_fastdds_idl_deps}
  COMMENT "fastddsgen: Fast DDS types of localization.idl and map.idl"
  VERBATIM)

# Generated code is not ours: no -Werror, and its headers are SYSTEM for our code.
add_library(interop_fastdds_types STATIC ${_fastdds_sources})
target_include_directories(interop_fastdds_types SYSTEM PUBLIC ${_fastdds_dir})
target_link_libraries(interop_fastdds_types PUBLIC fastrtps fastcdr)

# build/bin/interop_fastdds_subscriber: the Fast DDS side, one JSON line per sample on stdout.
add_executable(interop_fastdds_subscriber fastdds_subscriber.cc)
target_link_libraries(interop_fastdds_subscriber PRIVATE interop_fastdds_types
                      nlohmann_json::nlohmann_json CLI11::CLI11 Threads::Threads)
perennial_warnings(interop_fastdds_subscriber)

perennial_add_test(interop SOURCES interop_test.cc
  LINK perennial::dds perennial_idl nlohmann_json::nlohmann_json LABELS interop)
add_dependencies(test_interop interop_fastdds_subscriber perennial perennial-map-store
                 perennial-landmark-selector perennial-pose-solver perennial-odometry)
