#pragma once
// Every message type of perennial::msg by its IDL name (MessageTraits<T>::kTypeName), for code
// that holds a sample's bytes and only the name of its type: a recording's channel, a fuzz input.
#include <cstdint>
#include <span>
#include <string_view>

namespace perennial::msg {

// Whether `type_name` names a message type ("perennial::msg::FeatureFrame").
bool IsMessageType(std::string_view type_name);

// Decodes `bytes` as the message type named `type_name` and drops the value: throws what
// Decode<T> throws (InputError for bytes that do not decode or do not validate), NotFoundError
// for a name that is no message type.
void DecodeAs(std::string_view type_name, std::span<const std::uint8_t> bytes);

}  // namespace perennial::msg
