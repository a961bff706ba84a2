#include "perennial/io/frame_slice.h"

#include <algorithm>
#include <charconv>

#include "perennial/common/error.h"

namespace perennial::io {

namespace {

std::optional<int64_t> ParsePart(std::string_view part, std::string_view text) {
  if (part.empty()) return std::nullopt;
  int64_t value = 0;
  const char* first = part.data();
  const char* last = part.data() + part.size();
  if (*first == '+') ++first;
  const auto [ptr, ec] = std::from_chars(first, last, value);
  if (ec != std::errc() || ptr != last) {
    throw InputError("frame slice '" + std::string(text) + "': '" + std::string(part) +
                     "' is not an integer (expected START:END[:STEP])");
  }
  return value;
}

}  // namespace

FrameSlice ParseFrameSlice(std::string_view text) {
  FrameSlice slice;
  if (text.empty()) return slice;
  std::vector<std::string_view> parts;
  size_t begin = 0;
  while (true) {
    const size_t colon = text.find(':', begin);
    parts.push_back(text.substr(begin, colon == std::string_view::npos ? colon : colon - begin));
    if (colon == std::string_view::npos) break;
    begin = colon + 1;
  }
  if (parts.size() < 2 || parts.size() > 3) {
    throw InputError("frame slice '" + std::string(text) + "': expected START:END[:STEP]");
  }
  slice.start = ParsePart(parts[0], text);
  slice.end = ParsePart(parts[1], text);
  if (parts.size() == 3) {
    const std::optional<int64_t> step = ParsePart(parts[2], text);
    if (step) slice.step = *step;
  }
  if (slice.step == 0) throw InputError("frame slice '" + std::string(text) + "': step is 0");
  return slice;
}

std::vector<size_t> FrameSlice::Indices(size_t count) const {
  const auto n = static_cast<int64_t>(count);
  // Python's slice.indices: negative bounds count from the end, then clamp to the valid range,
  // which for a backward walk includes -1 as "before the first".
  auto resolve = [n](std::optional<int64_t> bound, int64_t fallback, int64_t lo, int64_t hi) {
    if (!bound) return fallback;
    int64_t v = *bound < 0 ? *bound + n : *bound;
    return std::clamp(v, lo, hi);
  };
  std::vector<size_t> out;
  if (step > 0) {
    const int64_t s = resolve(start, 0, 0, n);
    const int64_t e = resolve(end, n, 0, n);
    for (int64_t i = s; i < e; i += step) out.push_back(static_cast<size_t>(i));
  } else {
    const int64_t s = resolve(start, n - 1, -1, n - 1);
    const int64_t e = resolve(end, -1, -1, n - 1);
    for (int64_t i = s; i > e; i += step) out.push_back(static_cast<size_t>(i));
  }
  return out;
}

}  // namespace perennial::io
