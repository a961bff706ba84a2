#pragma once
// Map snapshots: one map version whole, as the map store serves it to replicas (a landmark
// selector) and late joiners. The bytes are a Protobuf payload: the Snapshot message of
// libs/map/proto/perennial/map/pb/map.proto inside the envelope of payload.proto (magic, format,
// kind, CRC-32). Descriptors travel as bytes, observations and marks as packed columns.
#include <string>
#include <string_view>

#include "perennial/map/map.h"
#include "perennial/map/types.h"

namespace perennial::map {

// Every record of map.data(), in its order, and map.version(). Faithful, not validating: a map
// that violates the invariants is encoded as it is (and refused by DecodeSnapshot). Throws
// InputError when the snapshot would exceed protobuf's 2 GiB limit (about 15x the paper's map).
std::string EncodeSnapshot(const Map& map);

// The records of a snapshot, in the order they were encoded (so == the encoded map's data()), and
// its version in `*version` (when not null). Throws InputError starting with "map snapshot:" and
// naming the problem: empty or not a Perennial map payload, another kind of payload (a delta, a
// commit), a newer format, truncated, damaged (checksum, trailing bytes), columns of unequal
// length, an unknown session kind, a condition given twice, a negative version, and every
// violation of the map invariants (see invariants.h: non-finite numbers, a landmark whose
// descriptor bytes are not a multiple of its count, references to missing ids, ...). Decoding
// indexes the map once to check it (linear in its size).
MapData DecodeSnapshot(std::string_view bytes, MapVersion* version);

}  // namespace perennial::map
