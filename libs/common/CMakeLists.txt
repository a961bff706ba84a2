perennial_add_library(common
  SOURCES src/error.cc src/progress.cc src/data_dir.cc src/yaml_fields.cc src/pool.cc
  PUBLIC_LINK Threads::Threads yaml-cpp)
target_compile_definitions(perennial_common PRIVATE
  PERENNIAL_DEFAULT_DATA_DIR="${PERENNIAL_DATA_DIR}")
