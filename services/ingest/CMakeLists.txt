# The ingest: chunked, resumable sortie uploads into a spool, then the map update (the ingest
# library) on a replica of the map, committed through the map store, and summarization requests.
perennial_add_library(ingest_service SOURCES upload_spool.cc ingest_service.cc
  PUBLIC_LINK perennial::service perennial::ingest)
target_include_directories(perennial_ingest_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
perennial_add_service(perennial-ingest SOURCES main.cc LINK perennial::ingest_service)
