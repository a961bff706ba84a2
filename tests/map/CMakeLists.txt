perennial_add_test(map SOURCES map_test.cc LINK perennial::map LABELS map)
perennial_add_test(map_store SOURCES map_store_test.cc LINK perennial::map SQLite::SQLite3 LABELS map)
# Faults of the file under a commit (read-only, disk full); some need root for their mounts.
perennial_add_test(map_store_faults SOURCES map_store_faults_test.cc LINK perennial::map LABELS map)
perennial_add_test(map_cli SOURCES map_cli_test.cc LINK perennial::map nlohmann_json::nlohmann_json LABELS map)
# The CLI test drives the real binary.
add_dependencies(test_map_cli perennial)
# The Protobuf payloads: snapshots, deltas and commits (zlib: the tests reseal damaged bodies).
foreach(payload IN ITEMS snapshot delta commit)
  perennial_add_test(map_${payload} SOURCES ${payload}_test.cc LINK perennial::map ZLIB::ZLIB
                     LABELS map)
endforeach()
