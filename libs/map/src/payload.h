#pragma once
// The envelope of the map's Protobuf payloads (proto/perennial/map/pb/payload.proto): Wrap puts a
// serialized body behind the magic, format, kind and CRC-32; Unwrap checks all of them strictly
// before it parses the body.
#include <google/protobuf/message_lite.h>

#include <string>
#include <string_view>

#include "perennial/map/pb/payload.pb.h"

namespace perennial::map::internal {

// "map snapshot", "map delta", "map commit": the words every error about such a payload starts
// with.
std::string_view PayloadName(pb::PayloadKind kind);

// Throws InputError "<context>: <what>".
[[noreturn]] void FailPayload(std::string_view context, std::string_view what);

// The payload holding `body`. Throws InputError when the body exceeds protobuf's 2 GiB limit.
std::string Wrap(pb::PayloadKind kind, const google::protobuf::MessageLite& body);

// Parses the payload `bytes`, which must be of `kind`, into `body`. Throws InputError starting
// with PayloadName(kind) and naming the problem: empty, not a Perennial map payload, another kind
// of payload, a newer format, truncated, damaged (checksum, trailing bytes, a body that does not
// parse).
void Unwrap(std::string_view bytes, pb::PayloadKind kind, google::protobuf::MessageLite* body);

}  // namespace perennial::map::internal
