#pragma once
// What the message codecs of libs/msg (messages*.cc) share: the checks their Validate()s are made
// of, the names of enums, the CDR of the building blocks (Header, Pose, covariances, enums,
// Chunk) and the Encode / Decode skeleton. Private to libs/msg.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/msg/cdr.h"
#include "perennial/msg/chunking.h"
#include "perennial/msg/messages.h"

namespace perennial::msg::internal {

// ---- checks: each throws InputError("<where>: <field> ...") ----

[[noreturn]] void Reject(std::string_view where, const std::string& why);
void RequireFinite(double value, std::string_view where, std::string_view field);
void RequireFinite(const Eigen::Vector3d& v, std::string_view where, std::string_view field);
void RequireNotEmpty(const std::string& value, std::string_view where, std::string_view field);
// Finite, symmetric up to 1e-9 of its largest variance, non-negative diagonal.
void RequireCovariance(const PoseCovariance& covariance, std::string_view where,
                       std::string_view field);
// map::LandmarkId values: >= 0, each once.
void RequireLandmarkIds(std::span<const std::int64_t> ids, std::string_view where,
                        std::string_view field);
// Empty, or text that looks like one JSON object ('{' ... '}'); libs/msg parses no JSON.
void RequireJsonObject(const std::string& text, std::string_view where, std::string_view field);

// ---- enums ----
// The C++ enums of libs/msg number their values from 0 like the IDL (a uint32 on the wire), so
// one table of names per enum, indexed by value, gives its names, its parser and its range.

template <std::size_t N>
std::string JoinNames(const std::array<std::string_view, N>& names) {
  std::string out;
  for (std::string_view name : names) out += (out.empty() ? "" : ", ") + std::string(name);
  return out;
}

// Throws InputError("<type>: <value> is not one of ...") for a value the enum does not have.
template <typename Enum, std::size_t N>
std::string_view EnumName(Enum value, const std::array<std::string_view, N>& names,
                          std::string_view type) {
  const auto i = static_cast<std::uint32_t>(value);
  if (i >= N) Reject(type, std::to_string(i) + " is not one of " + JoinNames(names));
  return names[i];
}

// Throws InputError("<what> '<name>' is not one of ...").
template <typename Enum, std::size_t N>
Enum ParseEnum(std::string_view name, const std::array<std::string_view, N>& names,
               std::string_view what) {
  for (std::size_t i = 0; i < N; ++i) {
    if (names[i] == name) return static_cast<Enum>(i);
  }
  throw InputError(std::string(what) + " '" + std::string(name) + "' is not one of " +
                   JoinNames(names));
}

template <typename Enum, std::size_t N>
void RequireEnum(Enum value, const std::array<std::string_view, N>& names, std::string_view where,
                 std::string_view field) {
  const auto i = static_cast<std::uint32_t>(value);
  if (i >= N) {
    Reject(where,
           std::string(field) + " " + std::to_string(i) + " is not one of " + JoinNames(names));
  }
}

// ---- CDR of the building blocks, in IDL member order; nested structs have no header ----

void Put(CdrWriter& w, const Header& h);
void Get(CdrReader& r, Header* h);
void Put(CdrWriter& w, const Eigen::Vector3d& v);
void Get(CdrReader& r, Eigen::Vector3d* v, std::string_view field);
void Put(CdrWriter& w, const Pose& p);
void Get(CdrReader& r, Pose* p);
// A double[36] array.
void Put(CdrWriter& w, const PoseCovariance& c);
void Get(CdrReader& r, PoseCovariance* c, std::string_view field);
void Put(CdrWriter& w, const Chunk& c);
void Get(CdrReader& r, Chunk* c, std::string_view field);

template <typename Enum>
void PutEnum(CdrWriter& w, Enum value) {
  w.Write<std::uint32_t>(static_cast<std::uint32_t>(value));
}
// Any uint32 decodes; Validate() rejects the values the enum does not have.
template <typename Enum>
Enum GetEnum(CdrReader& r, std::string_view field) {
  return static_cast<Enum>(r.Read<std::uint32_t>(field));
}

// ---- Encode and Decode of a top-level type, given its member writer and reader ----

template <typename T>
std::vector<std::uint8_t> EncodeMessage(const T& message, std::size_t reserve_bytes,
                                        void (*put)(CdrWriter&, const T&)) {
  Validate(message);
  CdrWriter w(reserve_bytes);
  put(w, message);
  return w.Finish();
}

template <typename T>
T DecodeMessage(std::span<const std::uint8_t> bytes, void (*get)(CdrReader&, T*)) {
  CdrReader r(bytes);
  T message;
  get(r, &message);
  r.ExpectEnd(MessageTraits<T>::kTypeName);
  Validate(message);
  return message;
}

}  // namespace perennial::msg::internal

namespace perennial::msg {

// The codecs of libs/msg call these unqualified, also from their unnamed namespaces: there
// argument-dependent lookup finds Put and Get through the CdrWriter / CdrReader argument.
using internal::EnumName;
using internal::Get;
using internal::GetEnum;
using internal::ParseEnum;
using internal::Put;
using internal::PutEnum;
using internal::Reject;
using internal::RequireCovariance;
using internal::RequireEnum;
using internal::RequireFinite;
using internal::RequireJsonObject;
using internal::RequireLandmarkIds;
using internal::RequireNotEmpty;

}  // namespace perennial::msg

// Defines Encode(const Type&) and Decode<Type> in namespace perennial::msg from the Put and Get of
// Type visible where it is used. `reserve_bytes` is an expression in `m`, the message: a capacity
// hint for the encoding.
#define PERENNIAL_MSG_DEFINE_CODEC(Type, reserve_bytes)                        \
  std::vector<std::uint8_t> Encode(const Type& m) {                            \
    return ::perennial::msg::internal::EncodeMessage(m, (reserve_bytes), Put); \
  }                                                                            \
  template <>                                                                  \
  Type Decode<Type>(std::span<const std::uint8_t> bytes) {                     \
    return ::perennial::msg::internal::DecodeMessage<Type>(bytes, Get);        \
  }
