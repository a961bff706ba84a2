#pragma once
// What makes a type a message of perennial::msg: its IDL name and file (MessageTraits, which
// also name its MCAP schema) and its Decode<T>. Each message header declares its types with
// PERENNIAL_MSG_MESSAGE; libs/msg defines their Decode.
#include <cstdint>
#include <span>
#include <string_view>

namespace perennial::msg {

// Binds a message type to its IDL name and file.
template <typename T>
struct MessageTraits;

template <typename T>
concept Message = requires {
  MessageTraits<T>::kTypeName;
};

// Decodes the CDR bytes of one T (as Encode produces them and Cyclone DDS sends them). Throws
// InputError for truncated or malformed bytes and for a message that decodes but does not
// validate; never reads out of `bytes`. Declared for every message type by its header.
template <Message T>
T Decode(std::span<const std::uint8_t> bytes);

}  // namespace perennial::msg

// Declares `Type` (a struct of namespace perennial::msg) a message of `idl_file`: its
// MessageTraits and its Decode. Use at perennial::msg namespace scope, after the struct.
#define PERENNIAL_MSG_MESSAGE(Type, idl_file)                               \
  template <>                                                               \
  struct MessageTraits<Type> {                                              \
    static constexpr std::string_view kTypeName = "perennial::msg::" #Type; \
    static constexpr std::string_view kIdlFile = idl_file;                  \
  };                                                                        \
  template <>                                                               \
  Type Decode<Type>(std::span<const std::uint8_t> bytes)
