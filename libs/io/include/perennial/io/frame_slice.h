#pragma once
// A slice of a recording's frame indices, "START:END[:STEP]" with Python's slice meaning: either
// bound may be empty, negative bounds count from the end, bounds are clamped, and a negative step
// walks backwards ("::-1" is every frame, last first).
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace perennial::io {

struct FrameSlice {
  std::optional<int64_t> start;
  std::optional<int64_t> end;
  int64_t step = 1;  // never 0

  // The indices of a sequence of `count` frames that the slice selects, in slice order.
  std::vector<size_t> Indices(size_t count) const;
};

// Parses "START:END" or "START:END:STEP" (each part an optional integer). Throws InputError naming
// the text for anything else or a zero step. An empty text is the whole sequence.
FrameSlice ParseFrameSlice(std::string_view text);

}  // namespace perennial::io
