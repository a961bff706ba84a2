#pragma once
// Helpers of the map payload tests (snapshot, delta, commit): a small map with the awkward cases
// (binary text, conditions, -0.0, several descriptors, marks), maps from the synthetic generator
// through a real store, and corruption of payloads (truncation, byte flips, and flips behind a
// recomputed checksum, which reach the body's decoder).
#include <gtest/gtest.h>
#include <zlib.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <string_view>

#include "perennial/common/error.h"
#include "perennial/map/map_store.h"
#include "perennial/map/synthetic.h"
#include "perennial/map/types.h"

namespace perennial::map::payload_test {

// Two rich sessions (1, 2) and one observation session (3); landmark 1000 + l at x = 10 l.
inline MapData SmallMapData() {
  MapData d;
  d.sessions = {{SessionId(1),
                 std::string("r1\0\xff", 4),
                 SessionKind::kRich,
                 -5,
                 10,
                 {{"daylight", "noon"}, {"weather", "rain"}},
                 R"({"rms_m": 0.31})"},
                {SessionId(2), "r2", SessionKind::kRich, 20, 30, {{"daylight", "night"}}, ""},
                {SessionId(3), "o1", SessionKind::kObservation, 40, 50, {}, "{}"}};
  for (int i = 0; i < 6; ++i) {
    Vertex v;
    v.id = VertexId(100 + i);
    v.session = SessionId(i < 3 ? 1 : 2);
    v.stamp_ns = 1000 * i;
    v.map_from_body.rotation =
        Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * i, Eigen::Vector3d(0.0, 0.6, 0.8)));
    v.map_from_body.translation = Eigen::Vector3d(10.0 * (i % 3), i < 3 ? -0.0 : 3.0, 0.125);
    d.vertices.push_back(v);
  }
  for (int l = 0; l < 3; ++l) {
    Landmark lm;
    lm.id = LandmarkId(1000 + l);
    lm.position_in_map = Eigen::Vector3d(10.0 * l, 8.0, l == 0 ? -0.0 : 1e-300);
    lm.descriptor_count = static_cast<uint32_t>(l + 1);
    for (int b = 0; b < 32 * (l + 1); ++b) lm.descriptors.push_back(static_cast<uint8_t>(b * 37));
    lm.created_by = SessionId(1);
    d.landmarks.push_back(lm);
  }
  const auto observe = [&](int vertex, int camera, int landmark, float x) {
    d.observations.push_back({VertexId(vertex), LandmarkId(landmark), CameraIndex(camera),
                              static_cast<uint32_t>(7 * d.observations.size()), x, -2.5f});
    ++d.landmarks[static_cast<size_t>(landmark - 1000)].observation_count;
  };
  observe(100, 0, 1000, 1.5f);
  observe(100, 3, 1000, -0.0f);
  observe(101, 0, 1001, 639.75f);
  observe(102, 1, 1002, 0.0f);
  observe(104, 0, 1001, 3.0e-40f);  // a subnormal float
  d.marks = {{LandmarkId(1001), SessionId(3), 1}, {LandmarkId(1002), SessionId(3), 4000000000u}};
  return d;
}

// Commits synthetic sessions to a real store, in the generator's order.
class SyntheticStore {
 public:
  SyntheticStore(const std::filesystem::path& path, const SyntheticMapOptions& options)
      : generator_(options), store_(MapStore::Open(path, OpenMode::kCreate)) {}

  MapStore& store() { return store_; }
  const SyntheticMapGenerator& generator() const { return generator_; }
  void AddRich(uint32_t k) {
    generator_.Committed(k, store_.AddRichSession(generator_.RichSession(k)));
  }
  void AddObservation(uint32_t k) {
    store_.AddObservationSession(generator_.ObservationSession(k));
  }
  Map Load() { return store_.Load(); }

 private:
  SyntheticMapGenerator generator_;
  MapStore store_;
};

// The envelope's fixed layout (payload.proto): 0x0D magic(4) 0x10 format(1) 0x18 kind(1)
// 0x25 crc32(4) 0x2A length(varint) body.
constexpr size_t kCrcOffset = 10;
constexpr size_t kLengthOffset = 15;

inline std::string_view Body(std::string_view payload) {
  size_t pos = kLengthOffset;
  uint64_t length = 0;
  for (int shift = 0;; shift += 7) {
    const auto byte = static_cast<uint8_t>(payload.at(pos++));
    length |= uint64_t{byte & 0x7Fu} << shift;
    if ((byte & 0x80u) == 0) break;
  }
  EXPECT_EQ(length, payload.size() - pos);
  return payload.substr(pos);
}

// `payload` with its body replaced and the length and checksum made to fit it: corruption that
// the envelope cannot see, which only the body's decoder can refuse.
inline std::string Resealed(std::string_view payload, std::string_view body) {
  std::string out(payload.substr(0, kLengthOffset - 1));
  const auto crc =
      static_cast<uint32_t>(crc32_z(0L, reinterpret_cast<const Bytef*>(body.data()), body.size()));
  for (int i = 0; i < 4; ++i) out[kCrcOffset + i] = static_cast<char>((crc >> (8 * i)) & 0xFF);
  out.push_back(0x2A);
  for (uint64_t n = body.size();; n >>= 7) {
    out.push_back(static_cast<char>((n & 0x7F) | (n >= 0x80 ? 0x80 : 0)));
    if (n < 0x80) break;
  }
  out.append(body);
  return out;
}

using Decoder = std::function<void(std::string_view)>;

// Fails the test unless `decode` throws InputError (and nothing else) on `bytes`.
inline void ExpectRejected(const Decoder& decode, std::string_view bytes, const std::string& what) {
  try {
    decode(bytes);
    ADD_FAILURE() << what << ": accepted";
  } catch (const InputError&) {
  } catch (const std::exception& e) {
    ADD_FAILURE() << what << ": threw something other than InputError: " << e.what();
  }
}

// What became of the damage behind a recomputed checksum.
struct ResealedOutcomes {
  size_t decoded = 0;  // still a valid payload (e.g. a flipped descriptor byte)
  size_t refused = 0;  // InputError from the body's decoder or the map's checks
};

// Every cut of `payload` (each offset up to `max_cuts`, then evenly spread ones), every single-byte
// flip (likewise), random multi-byte damage and random bytes are refused with InputError; damage
// behind a recomputed checksum (reaching the body's decoder) either decodes or throws InputError.
inline ResealedOutcomes ExpectCorruptionRejected(const std::string& payload, const Decoder& decode,
                                                 size_t max_cuts = 4096) {
  ResealedOutcomes outcomes;
  EXPECT_NO_THROW(decode(payload));
  const size_t n = payload.size();
  const size_t step = n <= max_cuts ? 1 : n / max_cuts;
  for (size_t cut = 0; cut < n; cut += step) {
    ExpectRejected(decode, std::string_view(payload).substr(0, cut),
                   "cut at " + std::to_string(cut));
  }
  for (size_t i = 0; i < n; i += step) {
    for (const uint8_t mask : {0x01, 0x80, 0xFF}) {
      std::string damaged = payload;
      damaged[i] = static_cast<char>(damaged[i] ^ mask);
      ExpectRejected(decode, damaged, "byte " + std::to_string(i) + " ^ " + std::to_string(mask));
    }
  }
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    std::string damaged = payload;
    for (int k = 0; k < 1 + trial % 8; ++k) {
      damaged[rng() % n] = static_cast<char>(rng());
    }
    if (damaged != payload)
      ExpectRejected(decode, damaged, "random damage " + std::to_string(trial));
    std::string noise(rng() % 64, '\0');
    for (char& c : noise) c = static_cast<char>(rng());
    ExpectRejected(decode, noise, "random bytes " + std::to_string(trial));
    ExpectRejected(decode, payload.substr(0, kLengthOffset) + noise, "a header and random bytes");
  }
  const std::string body(Body(payload));
  const auto decode_or_refuse = [&](const std::string& b, const std::string& what) {
    try {
      decode(Resealed(payload, b));
      ++outcomes.decoded;
    } catch (const InputError&) {
      ++outcomes.refused;
    } catch (const std::exception& e) {
      ADD_FAILURE() << what << " behind a valid checksum threw " << e.what();
    }
  };
  const size_t body_step = body.size() <= max_cuts ? 1 : body.size() / max_cuts;
  for (size_t cut = 0; cut < body.size(); cut += body_step) {
    decode_or_refuse(body.substr(0, cut), "body cut at " + std::to_string(cut));
  }
  for (size_t i = 0; i < body.size(); i += body_step) {
    std::string damaged = body;
    damaged[i] = static_cast<char>(damaged[i] ^ (1 << (i % 8)));
    decode_or_refuse(damaged, "body byte " + std::to_string(i));
  }
  for (int trial = 0; trial < 200; ++trial) {
    std::string damaged = body;
    for (int k = 0; k < 1 + trial % 8; ++k) damaged[rng() % body.size()] = static_cast<char>(rng());
    decode_or_refuse(damaged, "random body damage " + std::to_string(trial));
  }
  return outcomes;
}

// The message of the InputError that `f` throws, or a test failure.
template <typename F>
std::string InputErrorOf(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "threw something other than InputError: " << e.what();
    return "";
  }
  ADD_FAILURE() << "did not throw";
  return "";
}

}  // namespace perennial::map::payload_test
