#include "perennial/msg/cdr.h"

#include <cstdio>
#include <limits>

#include "perennial/common/error.h"

namespace perennial::msg {

CdrWriter::CdrWriter(std::size_t reserve_bytes) {
  buffer_.reserve(reserve_bytes < kCdrHeaderBytes ? kCdrHeaderBytes : reserve_bytes);
  buffer_ = {0x00, 0x01, 0x00, 0x00};  // CDR_LE, options 0 until Finish()
}

void CdrWriter::Align(std::size_t alignment) {
  const std::size_t offset = buffer_.size() - kCdrHeaderBytes;
  const std::size_t misalignment = offset % alignment;
  if (misalignment != 0) buffer_.resize(buffer_.size() + alignment - misalignment, 0);
}

void CdrWriter::WriteSequenceLength(std::size_t count) {
  if (count > std::numeric_limits<std::uint32_t>::max()) {
    throw InputError("CDR: sequence of " + std::to_string(count) +
                     " elements does not fit a uint32 length");
  }
  Write<std::uint32_t>(static_cast<std::uint32_t>(count));
}

void CdrWriter::WriteString(std::string_view value) {
  if (value.find('\0') != std::string_view::npos) {
    throw InputError("CDR: string contains a NUL character and cannot be encoded");
  }
  if (value.size() >= std::numeric_limits<std::uint32_t>::max()) {
    throw InputError("CDR: string of " + std::to_string(value.size()) + " bytes is too long");
  }
  Write<std::uint32_t>(static_cast<std::uint32_t>(value.size() + 1));
  buffer_.insert(buffer_.end(), value.begin(), value.end());
  buffer_.push_back(0);
}

std::vector<std::uint8_t> CdrWriter::Finish() {
  const std::size_t padding = (4 - buffer_.size() % 4) % 4;
  buffer_.resize(buffer_.size() + padding, 0);
  buffer_[3] = static_cast<std::uint8_t>(padding);
  std::vector<std::uint8_t> out = std::move(buffer_);
  buffer_ = {0x00, 0x01, 0x00, 0x00};
  return out;
}

CdrReader::CdrReader(std::span<const std::uint8_t> bytes) : bytes_(bytes) {
  if (bytes_.size() < kCdrHeaderBytes) {
    throw InputError("truncated/malformed CDR: " + std::to_string(bytes_.size()) +
                     " bytes, shorter than the 4-byte encapsulation header");
  }
  const std::uint16_t id = static_cast<std::uint16_t>((bytes_[0] << 8) | bytes_[1]);
  if (id != kCdrLittleEndian) {
    char hex[8];
    std::snprintf(hex, sizeof(hex), "0x%04x", static_cast<unsigned>(id));
    throw InputError(std::string("truncated/malformed CDR: encapsulation identifier ") + hex +
                     " is not CDR_LE (0x0001): only plain little-endian CDR of @final types "
                     "is supported");
  }
  end_padding_ = bytes_[3] & 0x3;
  if (bytes_.size() - kCdrHeaderBytes < end_padding_) {
    Fail("header", "announces " + std::to_string(end_padding_) + " padding bytes in a " +
                       std::to_string(bytes_.size()) + "-byte message");
  }
}

void CdrReader::Fail(std::string_view field, const std::string& why) const {
  throw InputError("truncated/malformed CDR: " + std::string(field) + " at offset " +
                   std::to_string(position_) + ": " + why);
}

void CdrReader::Need(std::size_t count, std::string_view field) const {
  if (count > remaining()) {
    Fail(field, "needs " + std::to_string(count) + " bytes, " + std::to_string(remaining()) +
                    " left of " + std::to_string(bytes_.size()));
  }
}

void CdrReader::Align(std::size_t alignment, std::string_view field) {
  const std::size_t misalignment = (position_ - kCdrHeaderBytes) % alignment;
  if (misalignment == 0) return;
  const std::size_t skip = alignment - misalignment;
  Need(skip, field);
  position_ += skip;
}

std::string CdrReader::ReadString(std::string_view field) {
  const std::uint32_t length = Read<std::uint32_t>(field);
  if (length == 0) Fail(field, "string length 0 (it must count the terminating NUL)");
  Need(length, field);
  const char* begin = reinterpret_cast<const char*>(bytes_.data() + position_);
  if (begin[length - 1] != '\0') Fail(field, "string is not NUL-terminated");
  std::string value(begin, length - 1);
  if (value.find('\0') != std::string::npos) Fail(field, "string contains a NUL character");
  position_ += length;
  return value;
}

std::uint32_t CdrReader::ReadSequenceLength(std::size_t min_element_bytes, std::string_view field) {
  const std::uint32_t count = Read<std::uint32_t>(field);
  const std::size_t per_element = min_element_bytes == 0 ? 1 : min_element_bytes;
  if (count > remaining() / per_element) {
    Fail(field, "sequence of " + std::to_string(count) + " elements of at least " +
                    std::to_string(per_element) + " bytes cannot fit in the " +
                    std::to_string(remaining()) + " bytes left");
  }
  return count;
}

void CdrReader::ExpectEnd(std::string_view type_name) {
  const std::size_t left = remaining();
  const bool announced = end_padding_ != 0;
  const bool ok = announced ? left == end_padding_ : left < 4;
  bool zero = true;
  for (std::size_t i = position_; i < bytes_.size(); ++i) zero = zero && bytes_[i] == 0;
  if (!ok || !zero) {
    Fail(type_name, std::to_string(left) + " bytes left after the last member (" +
                        std::to_string(end_padding_) + " padding bytes announced)");
  }
}

}  // namespace perennial::msg
