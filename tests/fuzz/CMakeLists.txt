# Fuzz targets of the parsers of untrusted bytes (README.md in this folder). One source per parser
# family; the same source is
#   - with PERENNIAL_FUZZ (clang): a libFuzzer target, with a smoke test that fuzzes it for
#     PERENNIAL_FUZZ_SMOKE_SECONDS on its seed corpus and regression inputs;
#   - otherwise: a plain executable (replay_main.cc) whose test replays the seed corpus and every
#     regression input, so that each input that once crashed a parser runs in every ctest run.
set(PERENNIAL_FUZZ_SMOKE_SECONDS 20 CACHE STRING "Seconds each fuzz_* smoke test fuzzes (PERENNIAL_FUZZ)")

set(_fuzz_seeds ${CMAKE_BINARY_DIR}/fuzz/seeds)
set(_fuzz_regressions ${CMAKE_CURRENT_SOURCE_DIR}/regressions)

# The generated seeds and the shared real files, made at test time (the data stay in ../shared).
add_executable(fuzz_make_seeds make_seeds.cc)
target_link_libraries(fuzz_make_seeds PRIVATE perennial::io perennial::map perennial::eval perennial::sim
                                              perennial::msg)
perennial_warnings(fuzz_make_seeds)
add_test(NAME fuzz_seed_corpus
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/seed_corpus.sh $<TARGET_FILE:fuzz_make_seeds> ${_fuzz_seeds})
set_tests_properties(fuzz_seed_corpus PROPERTIES FIXTURES_SETUP fuzz_seeds LABELS fuzz
                     ENVIRONMENT "PERENNIAL_DATA_DIR=${PERENNIAL_DATA_DIR}")

add_custom_target(fuzz_all)
add_dependencies(fuzz_all fuzz_make_seeds)

function(perennial_add_fuzzer NAME)
  cmake_parse_arguments(ARG "" "" "SOURCES;LINK" ${ARGN})
  set(target fuzz_${NAME})
  if(PERENNIAL_FUZZ)
    add_executable(${target} ${ARG_SOURCES})
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
    add_test(NAME fuzz_smoke_${NAME}
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/smoke.sh $<TARGET_FILE:${target}> ${PERENNIAL_FUZZ_SMOKE_SECONDS}
                     ${CMAKE_BINARY_DIR}/fuzz/smoke/${target} ${_fuzz_seeds}/${target} ${_fuzz_regressions}/${target})
    set_tests_properties(fuzz_smoke_${NAME} PROPERTIES FIXTURES_REQUIRED fuzz_seeds LABELS fuzz)
  else()
    add_executable(${target} ${ARG_SOURCES} replay_main.cc)
    add_test(NAME fuzz_replay_${NAME}
             COMMAND ${target} ${_fuzz_seeds}/${target} ${_fuzz_regressions}/${target})
    set_tests_properties(fuzz_replay_${NAME} PROPERTIES FIXTURES_REQUIRED fuzz_seeds LABELS fuzz)
  endif()
  target_link_libraries(${target} PRIVATE ${ARG_LINK})
  perennial_warnings(${target})
  add_dependencies(fuzz_all ${target})
endfunction()

perennial_add_fuzzer(cdr SOURCES fuzz_cdr.cc LINK perennial::msg)
perennial_add_fuzzer(mcap SOURCES fuzz_mcap.cc LINK perennial::io)
perennial_add_fuzzer(datasets SOURCES fuzz_datasets.cc LINK perennial::datasets)
perennial_add_fuzzer(trajectory SOURCES fuzz_trajectory.cc LINK perennial::eval)
perennial_add_fuzzer(scenario SOURCES fuzz_scenario.cc LINK perennial::sim)
perennial_add_fuzzer(snapshot SOURCES fuzz_snapshot.cc LINK perennial::map ZLIB::ZLIB)
perennial_add_fuzzer(options SOURCES fuzz_options.cc LINK perennial::common)
