# SIGKILLs at random instants of `perennial ingest` (issue 12): the map opens at a version the
# uninterrupted run went through, with its content, and every run resumes to its final map.
perennial_add_benchmark(chaos SOURCES chaos_bench.cc
  LINK perennial::map nlohmann_json::nlohmann_json CLI11::CLI11)
