# The ingest of sorties (map update, then summarization to the budget) on the simulator's quick
# scenario, and `perennial ingest` against it (runs simulate and ingest).
perennial_add_test(ingest SOURCES ingest_test.cc
  LINK perennial::ingest perennial::testing nlohmann_json::nlohmann_json LABELS ingest)
add_dependencies(test_ingest perennial)
# The ingest service's spool of uploads (no DDS).
perennial_add_test(ingest_spool SOURCES upload_spool_test.cc LINK perennial::ingest_service LABELS ingest)
# The ingest and summarizer services with the map store on loopback DDS, and `perennial upload`.
perennial_add_test(ingest_service SOURCES ingest_service_test.cc
  LINK perennial::ingest_service perennial::summarizer_service perennial::map_store_service
       nlohmann_json::nlohmann_json LABELS ingest)
add_dependencies(test_ingest_service perennial)
# A commit sent until answered and applied once: the map file's record of applied commit ids
# (map::ApplyCommit) and the commit writer's resends (service::CommitSender), on loopback DDS.
perennial_add_test(ingest_commit_once SOURCES commit_once_test.cc LINK perennial::service perennial::map LABELS ingest)
