# The map store: the single writer of the SQLite map, its versions, snapshots and deltas.
perennial_add_library(map_store_service SOURCES map_store_service.cc PUBLIC_LINK perennial::service perennial::map)
target_include_directories(perennial_map_store_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
perennial_add_service(perennial-map-store SOURCES main.cc LINK perennial::map_store_service)
