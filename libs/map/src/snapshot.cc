#include "perennial/map/snapshot.h"

#include "checked_map.h"
#include "payload.h"
#include "records_pb.h"

namespace perennial::map {

std::string EncodeSnapshot(const Map& map) {
  pb::Snapshot snapshot;
  snapshot.set_version(map.version());
  internal::ToPb(map.data(), snapshot.mutable_records());
  return internal::Wrap(pb::PAYLOAD_KIND_SNAPSHOT, snapshot);
}

MapData DecodeSnapshot(std::string_view bytes, MapVersion* version) {
  constexpr std::string_view kContext = "map snapshot";
  MapData data;
  MapVersion decoded_version = 0;
  {
    pb::Snapshot snapshot;
    internal::Unwrap(bytes, pb::PAYLOAD_KIND_SNAPSHOT, &snapshot);
    decoded_version = snapshot.version();
    if (decoded_version < 0) {
      internal::FailPayload(kContext, "negative version " + std::to_string(decoded_version));
    }
    data = internal::FromPb(snapshot.records(), kContext);
  }  // the message's memory goes before the map's indices are built
  data = internal::CheckedMapData(std::move(data), decoded_version, kContext);
  if (version != nullptr) *version = decoded_version;
  return data;
}

}  // namespace perennial::map
