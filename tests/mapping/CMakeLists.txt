perennial_add_test(mapping
  SOURCES triangulation_test.cc session_builder_test.cc
  LINK perennial::mapping perennial::testing LABELS mapping)
perennial_add_test(mapping_cli SOURCES map_build_cli_test.cc ingest_kill_test.cc
  LINK perennial::mapping perennial::testing nlohmann_json::nlohmann_json LABELS mapping)
# The CLI test drives the real binary (simulate, map build, map info).
add_dependencies(test_mapping_cli perennial)
# The map update on simulated sorties, and `perennial ingest` (runs simulate and ingest).
perennial_add_test(mapping_update SOURCES map_update_test.cc
  LINK perennial::mapping perennial::sim perennial::testing nlohmann_json::nlohmann_json LABELS mapping)
add_dependencies(test_mapping_update perennial)
