#pragma once
// Checks every message codec test applies: round trips, truncations, and patched bytes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <span>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/msg/message_traits.h"

namespace perennial::msg::testing {

using Bytes = std::vector<std::uint8_t>;

// Encode, Decode and Encode again give the message and the same bytes back.
template <typename T>
void ExpectRoundTrip(const T& message) {
  const Bytes bytes = Encode(message);
  ASSERT_EQ(bytes.size() % 4, 0u);
  const T decoded = Decode<T>(bytes);
  EXPECT_TRUE(decoded == message) << MessageTraits<T>::kTypeName;
  EXPECT_EQ(Encode(decoded), bytes);
}

// No proper prefix of the message's bytes decodes.
template <typename T>
void ExpectEveryTruncationRejected(const T& message) {
  const Bytes bytes = Encode(message);
  for (std::size_t length = 0; length < bytes.size(); ++length) {
    const std::span<const std::uint8_t> prefix(bytes.data(), length);
    EXPECT_THROW(Decode<T>(prefix), InputError)
        << MessageTraits<T>::kTypeName << " truncated to " << length << " of " << bytes.size();
  }
}

// Replaces the one occurrence of `from`'s bytes in `bytes` by `to`'s: how a test makes bytes
// that Encode() would refuse to produce. Fails the test when `from` is absent or not unique.
template <typename V>
void Patch(Bytes* bytes, V from, V to) {
  std::uint8_t pattern[sizeof(V)];
  std::memcpy(pattern, &from, sizeof(V));
  const auto at = std::search(bytes->begin(), bytes->end(), pattern, pattern + sizeof(V));
  ASSERT_NE(at, bytes->end()) << "pattern not found";
  ASSERT_EQ(std::search(at + 1, bytes->end(), pattern, pattern + sizeof(V)), bytes->end())
      << "pattern not unique";
  std::memcpy(&*at, &to, sizeof(V));
}

// Decode of `bytes` throws InputError whose message contains `what`.
template <typename T>
void ExpectDecodeRejects(const Bytes& bytes, const std::string& what) {
  try {
    Decode<T>(bytes);
    ADD_FAILURE() << MessageTraits<T>::kTypeName << " decoded; expected an error with '" << what
                  << "'";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

// Encode of `message` throws InputError whose message contains `what`.
template <typename T>
void ExpectEncodeRejects(const T& message, const std::string& what) {
  try {
    Encode(message);
    ADD_FAILURE() << MessageTraits<T>::kTypeName << " encoded; expected an error with '" << what
                  << "'";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

}  // namespace perennial::msg::testing
