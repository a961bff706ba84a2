cmake_minimum_required(VERSION 3.25)
project(perennial VERSION 0.1.0 LANGUAGES C CXX)

# Lifelong visual localization: a multi-session map, appearance-based landmark selection and map
# summarization, as libraries (libs/) and thin Cyclone DDS services (services/).

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(PERENNIAL_BUILD_TESTS "Build the tests" ON)
option(PERENNIAL_BUILD_BENCH "Build the benchmarks" ON)
option(PERENNIAL_WERROR "Treat warnings in project code as errors" ON)
# libFuzzer targets fuzz_* (tests/fuzz/) of every parser of untrusted bytes. Needs clang; the
# project is then compiled with ASan and UBSan (and libFuzzer's coverage), so configure it in its
# own build folder and build only the fuzz targets (tests/fuzz/README.md). Off: the same targets
# are plain executables that replay the seed corpus and the regression inputs as tests.
option(PERENNIAL_FUZZ "Build the libFuzzer targets fuzz_* with clang, ASan and UBSan" OFF)

# The one setting through which code and tests find the shared real recordings.
set(PERENNIAL_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder of the shared real recordings (KITTI 07, EuRoC V1_01, Nordland, MCAP, trajectories)")

# ---- dependencies ------------------------------------------------------------------------------
# Every third-party dependency is found here, once, and exposed as an imported target.
find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CycloneDDS REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d flann)
find_package(Ceres REQUIRED)
find_package(opengv REQUIRED)
find_package(Protobuf REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
pkg_check_modules(CBC REQUIRED IMPORTED_TARGET cbc)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
# Descriptor matching uses FLANN's LSH index as OpenCV bundles it (opencv_flann), not Debian's
# libflann: libflann 1.9 draws its LSH hash functions from std::random_device
# (flann/util/lsh_table.h), so two indexes of the same descriptors differ and a relocalization
# could not be repeated; OpenCV's copy draws from cv::theRNG, which libs/features seeds.
find_package(yaml-cpp REQUIRED)

# ---- target helpers ----------------------------------------------------------------------------
# One helper per target kind. Project code compiles with warnings as errors; third-party headers
# are included as SYSTEM so their warnings do not fail our build.
#
#   perennial_add_library(NAME SOURCES ... [PUBLIC_LINK ...] [PRIVATE_LINK ...])
#       -> target perennial_<NAME>, alias perennial::<NAME>; public headers under libs/<NAME>/include
#   perennial_add_service(NAME SOURCES ... [LINK ...])      -> executable build/bin/<NAME>
#   perennial_add_test(NAME SOURCES ... [LINK ...] [LABELS label])  -> gtest executable test_<NAME>,
#       discovered by ctest, labelled <label> (default <NAME>); in CI (CI=true) a skip fails it
#   perennial_add_benchmark(NAME SOURCES ... [LINK ...])    -> build/bin/bench_<NAME> (opt-in, not a test)

function(perennial_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                           -Wno-missing-field-initializers)
  if(PERENNIAL_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

function(perennial_add_library NAME)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_LINK;PRIVATE_LINK" ${ARGN})
  set(target perennial_${NAME})
  # The layer order (PERENNIAL_LIBS) holds: a library links only libraries before it.
  list(FIND PERENNIAL_LIBS ${NAME} own_layer)
  foreach(dependency IN LISTS ARG_PUBLIC_LINK ARG_PRIVATE_LINK)
    if(own_layer GREATER_EQUAL 0 AND dependency MATCHES "^perennial::(.+)$")
      list(FIND PERENNIAL_LIBS ${CMAKE_MATCH_1} layer)
      if(layer GREATER_EQUAL own_layer)
        message(FATAL_ERROR "perennial::${NAME} links ${dependency}, which is not before it in "
                            "the layer order (PERENNIAL_LIBS)")
      endif()
    endif()
  endforeach()
  if(ARG_SOURCES)
    add_library(${target} STATIC ${ARG_SOURCES})
    target_include_directories(${target} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                         PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
    target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_LINK} PRIVATE ${ARG_PRIVATE_LINK})
    perennial_warnings(${target})
  else()
    add_library(${target} INTERFACE)
    target_include_directories(${target} INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
    target_link_libraries(${target} INTERFACE ${ARG_PUBLIC_LINK})
  endif()
  add_library(perennial::${NAME} ALIAS ${target})
endfunction()

function(perennial_add_service NAME)
  cmake_parse_arguments(ARG "" "" "SOURCES;LINK" ${ARGN})
  add_executable(${NAME} ${ARG_SOURCES})
  target_link_libraries(${NAME} PRIVATE ${ARG_LINK})
  perennial_warnings(${NAME})
endfunction()

function(perennial_add_test NAME)
  cmake_parse_arguments(ARG "" "" "SOURCES;LINK;LABELS" ${ARGN})
  set(target test_${NAME})
  add_executable(${target} ${ARG_SOURCES})
  # perennial::testing brings the main (not GTest::gtest_main): in CI a skipped test fails the run.
  target_link_libraries(${target} PRIVATE ${ARG_LINK} perennial::testing GTest::gtest GTest::gmock)
  perennial_warnings(${target})
  include(GoogleTest)
  # The build's binaries and sources are compiled in (perennial/testing/data.h), so a test runs the
  # same from ctest and by hand; the data folder is the one setting of libs/common (DataDir()).
  target_compile_definitions(${target} PRIVATE PERENNIAL_TEST_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
                                               PERENNIAL_TEST_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  # One label per test (default: the executable's name), so `ctest -L <label>` selects it; an
  # empty value would swallow the next property.
  set(labels ${NAME})
  if(ARG_LABELS)
    list(GET ARG_LABELS 0 labels)
  endif()
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${labels}")
endfunction()

function(perennial_add_benchmark NAME)
  cmake_parse_arguments(ARG "" "" "SOURCES;LINK" ${ARGN})
  set(target bench_${NAME})
  add_executable(${target} ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE ${ARG_LINK})
  perennial_warnings(${target})
endfunction()

# ---- fuzzing (PERENNIAL_FUZZ) ---------------------------------------------------------------------
# Every target of the build gets the sanitizers and libFuzzer's instrumentation; only the fuzz_*
# executables link libFuzzer's main (tests/fuzz/CMakeLists.txt). UB aborts rather than being
# reported and continued, so libFuzzer counts it as a crash.
if(PERENNIAL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "PERENNIAL_FUZZ needs clang: -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -gline-tables-only)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---- the project -------------------------------------------------------------------------------

# Layer order: each library may depend only on those before it (see libs/CMakeLists.txt).
set(PERENNIAL_LIBS common geometry msg map eval io datasets features localization mapping
                   summarization ingest sim dds)

add_subdirectory(idl)
add_subdirectory(libs)
add_subdirectory(services)
if(PERENNIAL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PERENNIAL_BUILD_BENCH)
  add_subdirectory(bench)
endif()
# tests/ adds tests/fuzz itself; a fuzz build without the other tests still needs it.
if(PERENNIAL_FUZZ AND NOT PERENNIAL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
