#include "payload.h"

#include <zlib.h>

#include <cstdint>
#include <limits>

#include "perennial/common/error.h"

namespace perennial::map::internal {
namespace {

constexpr uint32_t kMagic = 0x4C4E5250;  // "PRNL" in little-endian byte order
constexpr uint32_t kFormat = 1;
// Protobuf parses at most 2 GiB; the envelope's own fields take 20 bytes at most.
constexpr size_t kMaxBodyBytes = std::numeric_limits<int32_t>::max() - 64;

// Tags (field number << 3 | wire type) of the envelope's fields, in the order Wrap writes them.
constexpr uint8_t kMagicTag = (1 << 3) | 5;   // fixed32
constexpr uint8_t kFormatTag = (2 << 3) | 0;  // varint
constexpr uint8_t kKindTag = (3 << 3) | 0;    // varint
constexpr uint8_t kCrcTag = (4 << 3) | 5;     // fixed32
constexpr uint8_t kBodyTag = (5 << 3) | 2;    // length-delimited

uint32_t Crc32(std::string_view bytes) {
  return static_cast<uint32_t>(
      crc32_z(0L, reinterpret_cast<const Bytef*>(bytes.data()), bytes.size()));
}

// Reads the envelope field by field; every error names the payload and where it went wrong.
class EnvelopeReader {
 public:
  EnvelopeReader(std::string_view bytes, std::string_view name) : bytes_(bytes), name_(name) {}

  size_t remaining() const { return bytes_.size() - pos_; }
  std::string_view Take(size_t n) {
    const std::string_view out = bytes_.substr(pos_, n);
    pos_ += n;
    return out;
  }

  void Tag(uint8_t tag, const char* field) {
    if (remaining() == 0) Truncated(field);
    if (static_cast<uint8_t>(bytes_[pos_]) != tag) {
      Fail("damaged: byte " + std::to_string(pos_) + " is not the tag of the envelope's " + field);
    }
    ++pos_;
  }
  uint32_t Fixed32(const char* field) {
    if (remaining() < 4) Truncated(field);
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= uint32_t{static_cast<uint8_t>(bytes_[pos_ + i])} << (8 * i);
    pos_ += 4;
    return v;
  }
  uint64_t Varint(const char* field) {
    uint64_t v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (remaining() == 0) Truncated(field);
      const auto byte = static_cast<uint8_t>(bytes_[pos_++]);
      v |= uint64_t{byte & 0x7Fu} << shift;
      if ((byte & 0x80u) == 0) return v;
    }
    Fail(std::string("damaged: the envelope's ") + field + " is not a valid varint");
  }

  [[noreturn]] void Truncated(const char* field) const {
    Fail("truncated: the input ends after " + std::to_string(bytes_.size()) +
         " bytes, inside the envelope's " + field);
  }
  [[noreturn]] void Fail(const std::string& what) const { FailPayload(name_, what); }

 private:
  std::string_view bytes_;
  std::string_view name_;
  size_t pos_ = 0;
};

}  // namespace

std::string_view PayloadName(pb::PayloadKind kind) {
  switch (kind) {
    case pb::PAYLOAD_KIND_SNAPSHOT:
      return "map snapshot";
    case pb::PAYLOAD_KIND_DELTA:
      return "map delta";
    case pb::PAYLOAD_KIND_COMMIT:
      return "map commit";
    default:
      return "map payload";
  }
}

void FailPayload(std::string_view context, std::string_view what) {
  throw InputError(std::string(context) + ": " + std::string(what));
}

std::string Wrap(pb::PayloadKind kind, const google::protobuf::MessageLite& body) {
  const size_t size = body.ByteSizeLong();
  if (size > kMaxBodyBytes) {
    FailPayload(PayloadName(kind), "too large: " + std::to_string(size) +
                                       " bytes, beyond protobuf's 2 GiB limit of one message");
  }
  pb::Envelope envelope;
  envelope.set_magic(kMagic);
  envelope.set_format(kFormat);
  envelope.set_kind(kind);
  body.SerializeToString(envelope.mutable_body());
  envelope.set_crc32(Crc32(envelope.body()));
  return envelope.SerializeAsString();
}

void Unwrap(std::string_view bytes, pb::PayloadKind kind, google::protobuf::MessageLite* body) {
  const std::string_view name = PayloadName(kind);
  EnvelopeReader in(bytes, name);
  if (bytes.empty()) in.Fail("the input is empty");
  const auto not_ours = [&] {
    in.Fail("not a Perennial map payload (it does not start with 0x0D \"PRNL\")");
  };
  if (static_cast<uint8_t>(bytes[0]) != kMagicTag) not_ours();
  in.Tag(kMagicTag, "magic");
  if (in.remaining() < 4) {
    // A prefix of the magic is a cut-off payload; anything else is not one of ours.
    if (bytes.substr(1) != std::string_view("PRNL").substr(0, in.remaining())) not_ours();
    in.Truncated("magic");
  }
  if (in.Fixed32("magic") != kMagic) not_ours();
  in.Tag(kFormatTag, "format");
  const uint64_t format = in.Varint("format");
  if (format == 0) in.Fail("damaged: the envelope's format is 0");
  if (format > kFormat) {
    in.Fail("format " + std::to_string(format) + " is newer than format " +
            std::to_string(kFormat) + ", the newest this build reads: use a newer Perennial");
  }
  in.Tag(kKindTag, "kind");
  const uint64_t got = in.Varint("kind");
  if (got != static_cast<uint64_t>(kind)) {
    const bool known = got == pb::PAYLOAD_KIND_SNAPSHOT || got == pb::PAYLOAD_KIND_DELTA ||
                       got == pb::PAYLOAD_KIND_COMMIT;
    in.Fail(known ? "the payload is a " +
                        std::string(PayloadName(static_cast<pb::PayloadKind>(got))) + ", not a " +
                        std::string(name)
                  : "the payload is of unknown kind " + std::to_string(got));
  }
  in.Tag(kCrcTag, "crc32");
  const uint32_t crc = in.Fixed32("crc32");
  in.Tag(kBodyTag, "body");
  const uint64_t length = in.Varint("body length");
  if (length > kMaxBodyBytes) {
    in.Fail("damaged: the body declares " + std::to_string(length) +
            " bytes, beyond protobuf's 2 GiB limit");
  }
  if (length > in.remaining()) {
    in.Fail("truncated: the body has " + std::to_string(in.remaining()) + " of its " +
            std::to_string(length) + " bytes");
  }
  const std::string_view content = in.Take(static_cast<size_t>(length));
  if (in.remaining() > 0) {
    in.Fail("damaged: " + std::to_string(in.remaining()) + " bytes follow the body");
  }
  const uint32_t actual = Crc32(content);
  if (actual != crc) {
    in.Fail("damaged: the body's CRC-32 is " + std::to_string(actual) + ", the envelope says " +
            std::to_string(crc));
  }
  if (!body->ParseFromArray(content.data(), static_cast<int>(content.size()))) {
    in.Fail("damaged: the body does not parse as a " + body->GetTypeName() +
            " (its checksum is right: written by an incompatible encoder?)");
  }
}

}  // namespace perennial::map::internal
