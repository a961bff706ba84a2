# The summarization ILP at the Parking Lot's scale: CBC, Ipopt + rounding, and lp_solve (the
# solver of the maplab peer) on the same formulation.
find_path(LPSOLVE_INCLUDE_DIR lp_lib.h PATH_SUFFIXES lpsolve)
find_library(LPSOLVE_LIBRARY NAMES lpsolve55 lpsolve55_pic)
find_library(COLAMD_LIBRARY NAMES colamd)
set(summarization_bench_link perennial::summarization CLI11::CLI11 nlohmann_json::nlohmann_json)
if(LPSOLVE_INCLUDE_DIR AND LPSOLVE_LIBRARY AND COLAMD_LIBRARY)
  perennial_add_benchmark(summarization SOURCES summarization_bench.cc
    LINK ${summarization_bench_link} ${LPSOLVE_LIBRARY} ${COLAMD_LIBRARY} ${CMAKE_DL_LIBS} m)
  target_include_directories(bench_summarization SYSTEM PRIVATE ${LPSOLVE_INCLUDE_DIR})
  target_compile_definitions(bench_summarization PRIVATE PERENNIAL_HAVE_LPSOLVE=1)
else()
  message(STATUS "lp_solve (liblpsolve55-dev) or colamd not found: bench_summarization runs without the peer")
  perennial_add_benchmark(summarization SOURCES summarization_bench.cc LINK ${summarization_bench_link})
endif()
