# The generated Protobuf code of the map's payloads (snapshots, deltas, commits): a library of its
# own, so that it compiles without the project's warnings-as-errors, and whose headers only
# libs/map sees (perennial_map links it privately; its public API is functions on map types and
# byte strings). The .proto paths mirror the package, so they import one another as
# "perennial/map/pb/<name>.proto" and the generated headers are "perennial/map/pb/<name>.pb.h".
add_library(perennial_map_pb STATIC)
protobuf_generate(TARGET perennial_map_pb LANGUAGE cpp
  PROTOS perennial/map/pb/payload.proto perennial/map/pb/map.proto perennial/map/pb/commit.proto
  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
# SYSTEM: libs/map compiles with -Werror, and the generated headers are not ours to fix.
target_include_directories(perennial_map_pb SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(perennial_map_pb PUBLIC protobuf::libprotobuf)
