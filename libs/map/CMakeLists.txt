# The multi-session map (sessions, vertices, landmarks, observations, Z_l), its SQLite store, a
# synthetic map generator shared by tests and benchmarks, and its Protobuf payloads (snapshots and
# deltas for replicas, commits for writers).
add_subdirectory(proto)
perennial_add_library(map
  SOURCES src/types.cc src/vertex_grid.cc src/map.cc src/invariants.cc src/sqlite_db.cc
          src/map_store.cc src/synthetic.cc src/payload.cc src/records_pb.cc src/checked_map.cc
          src/snapshot.cc src/delta.cc src/commit.cc
  PUBLIC_LINK perennial::common perennial::geometry Eigen3::Eigen
  PRIVATE_LINK SQLite::SQLite3 perennial_map_pb ZLIB::ZLIB)
