#pragma once
// Pieces shared by the dataset importers (private to libs/datasets).
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "perennial/msg/messages.h"

namespace perennial::datasets::internal {

// Lines of a text file split into fields by `separators`, skipping blank lines and lines that
// start with '#'; each row keeps its 1-based line number for error messages.
struct TextRow {
  int line = 0;
  std::vector<std::string> fields;
};
std::vector<TextRow> ReadRows(const std::filesystem::path& path, const std::string& separators);

// Parses a field as a finite double / an int64, or throws InputError naming file, line and field.
double ParseDouble(const std::string& field, const std::filesystem::path& path, int line);
int64_t ParseInt64(const std::string& field, const std::filesystem::path& path, int line);

// Decodes an image file (PNG, ...) into an Image message: 8-bit grey → mono8, 8-bit colour →
// bgr8. Throws InputError naming the file when it is missing or does not decode.
msg::Image LoadImage(const std::filesystem::path& path);

// Throws InputError("<what>: <path> is missing") unless `path` exists.
void RequireFile(const std::filesystem::path& path, const std::string& what);

}  // namespace perennial::datasets::internal

namespace perennial::datasets::internal {

// An import that failed leaves nothing behind: McapWriter keeps what it wrote in `out.tmp`.
void RemovePartialRecording(const std::filesystem::path& out);

}  // namespace perennial::datasets::internal
