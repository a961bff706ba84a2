#pragma once
// MCAP schemas of the message types: OMG IDL text (schema encoding "omgidl") taken at build time
// from idl/perennial/msg/*.idl, the same files idlc compiles for DDS, so a recording describes
// its messages with the exact contract the services use. Messages are encoded "cdr"
// (perennial::msg::Encode).
#include <string>
#include <string_view>
#include <vector>

#include "perennial/msg/messages.h"

namespace perennial::msg {

inline constexpr std::string_view kSchemaEncoding = "omgidl";
inline constexpr std::string_view kMessageEncoding = "cdr";

struct MessageSchema {
  std::string name;      // "perennial::msg::Image"
  std::string encoding;  // "omgidl"
  std::string data;      // self-contained IDL text
};

// The IDL files embedded at build time, as "perennial/msg/<file>.idl".
std::vector<std::string> IdlFiles();

// The text of one embedded IDL file as written; throws NotFoundError for an unknown file.
std::string_view IdlText(std::string_view idl_file);

// `idl_file` and the files it includes, transitively, concatenated in dependency order (each
// file once, included files first) with every preprocessor line ('#include', include guards)
// removed: text that an IDL parser without a preprocessor or include path accepts.
std::string SelfContainedIdl(std::string_view idl_file);

// Throws NotFoundError when `type_name` is not a struct of `idl_file`.
MessageSchema SchemaFor(std::string_view type_name, std::string_view idl_file);

template <Message T>
MessageSchema SchemaFor() {
  return SchemaFor(MessageTraits<T>::kTypeName, MessageTraits<T>::kIdlFile);
}

}  // namespace perennial::msg
