# Nordland summer/winter: how many summer landmarks the winter frames re-observe at the same places.
perennial_add_benchmark(nordland SOURCES nordland_bench.cc
  LINK perennial::features perennial::common nlohmann_json::nlohmann_json CLI11::CLI11 ${OpenCV_LIBS})
