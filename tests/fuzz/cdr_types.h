#pragma once
// The message types that fuzz_cdr decodes, in the order of its first input byte (fuzz_cdr.cc)
// and of the seeds that fuzz_make_seeds writes for it. Appending keeps existing corpora valid.
#include <tuple>

#include "perennial/msg/any_message.h"

namespace perennial::fuzz {

using CdrTypes = msg::AllMessageTypes;

inline constexpr size_t kCdrTypeCount = std::tuple_size_v<CdrTypes>;
// The selector after the message types: msg::UnpackIds (packed id lists inside messages).
inline constexpr size_t kPackedIdsSelector = kCdrTypeCount;

}  // namespace perennial::fuzz
