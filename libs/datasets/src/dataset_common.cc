#include "dataset_common.h"

#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "perennial/common/error.h"

namespace perennial::datasets::internal {

void RequireFile(const std::filesystem::path& path, const std::string& what) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    throw InputError(what + ": " + path.string() + " is missing");
  }
}

std::vector<TextRow> ReadRows(const std::filesystem::path& path, const std::string& separators) {
  std::ifstream in(path);
  if (!in) throw InputError("cannot open " + path.string());
  std::vector<TextRow> rows;
  std::string text;
  for (int line = 1; std::getline(in, text); ++line) {
    if (!text.empty() && text.back() == '\r') text.pop_back();
    const auto first = text.find_first_not_of(" \t");
    if (first == std::string::npos || text[first] == '#') continue;
    TextRow row{line, {}};
    size_t pos = 0;
    while (pos <= text.size()) {
      const size_t end = text.find_first_of(separators, pos);
      std::string field = text.substr(pos, end == std::string::npos ? std::string::npos : end - pos);
      const auto a = field.find_first_not_of(" \t");
      const auto b = field.find_last_not_of(" \t");
      field = a == std::string::npos ? std::string() : field.substr(a, b - a + 1);
      // Runs of white space separate one field; other separators (',') may delimit empty fields.
      if (!field.empty() || separators.find_first_not_of(" \t") != std::string::npos) {
        row.fields.push_back(std::move(field));
      }
      if (end == std::string::npos) break;
      pos = end + 1;
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

double ParseDouble(const std::string& field, const std::filesystem::path& path, int line) {
  double value = 0.0;
  const auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), value);
  if (ec != std::errc() || ptr != field.data() + field.size() || !std::isfinite(value)) {
    throw InputError(path.string() + ":" + std::to_string(line) + ": '" + field +
                     "' is not a finite number");
  }
  return value;
}

int64_t ParseInt64(const std::string& field, const std::filesystem::path& path, int line) {
  int64_t value = 0;
  const auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), value);
  if (ec != std::errc() || ptr != field.data() + field.size()) {
    throw InputError(path.string() + ":" + std::to_string(line) + ": '" + field +
                     "' is not an integer");
  }
  return value;
}

msg::Image LoadImage(const std::filesystem::path& path) {
  RequireFile(path, "image");
  const cv::Mat mat = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (mat.empty()) throw InputError("image " + path.string() + " does not decode");
  msg::Image image;
  if (mat.type() == CV_8UC1) {
    image.encoding = "mono8";
  } else if (mat.type() == CV_8UC3) {
    image.encoding = "bgr8";
  } else {
    throw InputError("image " + path.string() + " has an unsupported pixel type (" +
                     std::to_string(mat.channels()) + " channels of depth " +
                     std::to_string(mat.depth()) + "); expected 8-bit grey or colour");
  }
  image.width = static_cast<uint32_t>(mat.cols);
  image.height = static_cast<uint32_t>(mat.rows);
  image.step = static_cast<uint32_t>(mat.cols * mat.elemSize());
  image.data.resize(static_cast<size_t>(image.step) * image.height);
  for (int r = 0; r < mat.rows; ++r) {
    std::memcpy(image.data.data() + static_cast<size_t>(r) * image.step, mat.ptr(r), image.step);
  }
  return image;
}

}  // namespace perennial::datasets::internal

namespace perennial::datasets::internal {

void RemovePartialRecording(const std::filesystem::path& out) {
  std::error_code ec;
  std::filesystem::remove(std::filesystem::path(out.string() + ".tmp"), ec);
}

}  // namespace perennial::datasets::internal
