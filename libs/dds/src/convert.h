#pragma once
// Helpers shared by the convert_<idl file>.cc files: borrowing domain storage into C samples and
// copying C samples out. Private to libs/dds.
#include <cstdint>
#include <string>
#include <vector>

#include "perennial/dds/traits.h"

namespace perennial::dds::convert {

// C strings in generated structs are `char*` even on the write path; Cyclone only reads them.
inline char* Borrow(const std::string& s) { return const_cast<char*>(s.c_str()); }

inline std::string Copy(const char* s) { return s == nullptr ? std::string() : std::string(s); }

template <typename Sequence, typename T>
void Borrow(const std::vector<T>& values, Sequence* out) {
  out->_maximum = static_cast<std::uint32_t>(values.size());
  out->_length = static_cast<std::uint32_t>(values.size());
  out->_buffer = values.empty() ? nullptr : const_cast<T*>(values.data());
  out->_release = false;
}

template <typename T, typename Sequence>
std::vector<T> Copy(const Sequence& in) {
  if (in._length == 0 || in._buffer == nullptr) return {};
  return std::vector<T>(in._buffer, in._buffer + in._length);
}

// The C++ enums of libs/msg number their values like idlc's C enums (from 0, in IDL order; each
// convert_<file>.cc checks its enums with static_asserts). FromC leaves the range check to
// msg::Validate, which every FromC ends with.
template <typename CEnum, typename Enum>
CEnum EnumToC(Enum value) {
  return static_cast<CEnum>(static_cast<std::uint32_t>(value));
}
template <typename Enum, typename CEnum>
Enum EnumFromC(CEnum value) {
  return static_cast<Enum>(static_cast<std::uint32_t>(value));
}

// A PoseCovariance and a double[36] are both row-major.
void ToC(const msg::PoseCovariance& in, double (&out)[36]);
msg::PoseCovariance FromC(const double (&in)[36]);

void ToC(const msg::Chunk& in, perennial_msg_Chunk* out);
msg::Chunk FromC(const perennial_msg_Chunk& in);

void ToC(const msg::Header& in, perennial_msg_Header* out);
msg::Header FromC(const perennial_msg_Header& in);
void ToC(const Eigen::Vector3d& in, perennial_msg_Vector3* out);
Eigen::Vector3d FromC(const perennial_msg_Vector3& in);
void ToC(const msg::Pose& in, perennial_msg_Pose* out);
msg::Pose FromC(const perennial_msg_Pose& in);

}  // namespace perennial::dds::convert
