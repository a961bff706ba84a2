# The scenario simulator: scenario parsing, determinism, appearance statistics, written files.
perennial_add_test(sim SOURCES scenario_test.cc simulator_test.cc simulate_cli_test.cc gnss_test.cc
                   LINK perennial::sim perennial::io nlohmann_json::nlohmann_json)
# Repeated structure: on the world, and against KITTI 07 through the front-end (shared data).
perennial_add_test(sim_aliasing SOURCES aliasing_test.cc
                   LINK perennial::sim perennial::features perennial::io)
target_include_directories(test_sim_aliasing PRIVATE ${CMAKE_SOURCE_DIR}/tests/features)
