#pragma once
// OMG CDR (XCDR version 1, little-endian) as DDS puts it on the wire for @final types, and as
// MCAP recordings with message encoding "cdr" carry it:
//
//   bytes 0..1  encapsulation identifier, big-endian: 0x0001 = CDR_LE
//   bytes 2..3  options, big-endian; the two low bits count the padding bytes appended at the
//               end so that the payload is a multiple of 4 bytes long (as Cyclone DDS does)
//   bytes 4..   the members in declaration order; a primitive of size n (1, 2, 4, 8) starts at an
//               offset, counted from byte 4, that is a multiple of n. Strings are a uint32 length
//               that includes the terminating NUL, the characters, then the NUL. Sequences are a
//               uint32 element count then the elements; arrays are the elements only; enums are
//               uint32.
//
// CdrWriter builds such a buffer; CdrReader walks one, bounds-checked: every failure to read
// (truncated, inconsistent length, bad header) throws perennial::InputError whose message starts
// with "truncated/malformed CDR: " and names the field being read. The reader never reads out of
// the span it was given, and never allocates more than the span could hold.
#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace perennial::msg {

static_assert(std::endian::native == std::endian::little,
              "the CDR codec copies primitives as they are in memory: little-endian hosts only");

inline constexpr std::size_t kCdrHeaderBytes = 4;
// Encapsulation identifier of plain CDR (XCDR1), little-endian.
inline constexpr std::uint16_t kCdrLittleEndian = 0x0001;

// A primitive CDR type: bool, the fixed-width integers, float, double.
template <typename T>
concept CdrPrimitive = std::is_arithmetic_v<T> &&
    (sizeof(T) == 1 || sizeof(T) == 2 || sizeof(T) == 4 || sizeof(T) == 8);
// Primitives whose every bit pattern is a value, so arrays of them can be copied as memory.
template <typename T>
concept CdrBulk = CdrPrimitive<T> && !std::is_same_v<T, bool>;

class CdrWriter {
 public:
  // Starts a buffer with the CDR_LE encapsulation header; reserve_bytes is a capacity hint.
  explicit CdrWriter(std::size_t reserve_bytes = 256);

  template <CdrPrimitive T>
  void Write(T value) {
    Align(sizeof(T));
    const std::size_t at = buffer_.size();
    buffer_.resize(at + sizeof(T));
    std::memcpy(buffer_.data() + at, &value, sizeof(T));
  }

  // Throws InputError when `value` contains a NUL (CDR strings cannot) or is longer than 2^32-2.
  void WriteString(std::string_view value);

  // Fixed-length array: the elements only.
  template <CdrBulk T>
  void WriteArray(std::span<const T> values) {
    if (values.empty()) return;
    Align(sizeof(T));
    const std::size_t at = buffer_.size();
    buffer_.resize(at + values.size_bytes());
    std::memcpy(buffer_.data() + at, values.data(), values.size_bytes());
  }
  template <CdrBulk T, std::size_t N>
  void WriteArray(const std::array<T, N>& values) {
    WriteArray(std::span<const T>(values));
  }

  // Sequence of primitives: uint32 count, then the elements.
  template <CdrBulk T>
  void WriteSequence(std::span<const T> values) {
    WriteSequenceLength(values.size());
    WriteArray(values);
  }
  template <CdrBulk T>
  void WriteSequence(const std::vector<T>& values) {
    WriteSequence(std::span<const T>(values));
  }

  // The count of a sequence whose elements the caller writes next (e.g. a sequence of structs).
  // Throws InputError when `count` does not fit in uint32.
  void WriteSequenceLength(std::size_t count);

  // Bytes written so far, header included.
  std::size_t size() const { return buffer_.size(); }

  // Pads to a multiple of 4 bytes, records the padding in the options field and hands the
  // buffer over; the writer then starts a new message.
  std::vector<std::uint8_t> Finish();

 private:
  void Align(std::size_t alignment);

  std::vector<std::uint8_t> buffer_;
};

class CdrReader {
 public:
  // Checks the encapsulation header (CDR_LE only). `bytes` must outlive the reader.
  explicit CdrReader(std::span<const std::uint8_t> bytes);

  // `field` names what is being read, for the error message only.
  template <CdrPrimitive T>
  T Read(std::string_view field = "value") {
    Align(sizeof(T), field);
    Need(sizeof(T), field);
    if constexpr (std::is_same_v<T, bool>) {
      // Only 0 and 1 are booleans; anything else is a corrupt byte, not "true".
      const std::uint8_t raw = bytes_[position_++];
      if (raw > 1) Fail(field, "boolean byte is " + std::to_string(raw));
      return raw == 1;
    } else {
      T value;
      std::memcpy(&value, bytes_.data() + position_, sizeof(T));
      position_ += sizeof(T);
      return value;
    }
  }

  std::string ReadString(std::string_view field = "string");

  template <CdrBulk T>
  void ReadArray(std::span<T> out, std::string_view field = "array") {
    if (out.empty()) return;
    Align(sizeof(T), field);
    Need(out.size_bytes(), field);
    std::memcpy(out.data(), bytes_.data() + position_, out.size_bytes());
    position_ += out.size_bytes();
  }

  template <CdrBulk T>
  std::vector<T> ReadSequence(std::string_view field = "sequence") {
    const std::uint32_t count = ReadSequenceLength(sizeof(T), field);
    std::vector<T> values(count);
    ReadArray(std::span<T>(values), field);
    return values;
  }

  // The count of a sequence whose elements the caller reads next; rejects a count that could not
  // fit in the remaining bytes given that each element takes at least `min_element_bytes`.
  std::uint32_t ReadSequenceLength(std::size_t min_element_bytes, std::string_view field);

  // Throws unless only the end padding announced in the header (or, when the header announces
  // none, fewer than 4 zero bytes of alignment) is left.
  void ExpectEnd(std::string_view type_name);

  std::size_t position() const { return position_; }
  std::size_t remaining() const { return bytes_.size() - position_; }

 private:
  void Align(std::size_t alignment, std::string_view field);
  void Need(std::size_t count, std::string_view field) const;
  [[noreturn]] void Fail(std::string_view field, const std::string& why) const;

  std::span<const std::uint8_t> bytes_;
  std::size_t position_ = kCdrHeaderBytes;
  std::size_t end_padding_ = 0;
};

}  // namespace perennial::msg
