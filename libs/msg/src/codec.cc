#include "codec.h"

#include <algorithm>
#include <cmath>

#include "perennial/common/error.h"

namespace perennial::msg::internal {

void Reject(std::string_view where, const std::string& why) {
  throw InputError(std::string(where) + ": " + why);
}

void RequireFinite(double value, std::string_view where, std::string_view field) {
  if (!std::isfinite(value)) {
    Reject(where, std::string(field) + " is not finite (" + std::to_string(value) + ")");
  }
}

void RequireFinite(const Eigen::Vector3d& v, std::string_view where, std::string_view field) {
  if (!v.allFinite()) Reject(where, std::string(field) + " has a component that is not finite");
}

void RequireNotEmpty(const std::string& value, std::string_view where, std::string_view field) {
  if (value.empty()) Reject(where, std::string(field) + " is empty");
}

void RequireCovariance(const PoseCovariance& c, std::string_view where, std::string_view field) {
  const std::string name(field);
  if (!c.allFinite()) Reject(where, name + " has an entry that is not finite");
  const double scale = c.diagonal().cwiseAbs().maxCoeff();
  for (int i = 0; i < 6; ++i) {
    if (c(i, i) < 0.0) {
      Reject(where, name + " diagonal entry " + std::to_string(i) + " is negative");
    }
    for (int j = i + 1; j < 6; ++j) {
      // J P J^T computed in double is symmetric up to a few ulps of the largest variance.
      if (std::abs(c(i, j) - c(j, i)) > 1e-9 * scale) {
        Reject(where, name + " is not symmetric at (" + std::to_string(i) + ", " +
                          std::to_string(j) + ")");
      }
    }
  }
}

void RequireLandmarkIds(std::span<const std::int64_t> ids, std::string_view where,
                        std::string_view field) {
  for (std::size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] < 0) {
      Reject(where, std::string(field) + "[" + std::to_string(i) + "] is " +
                        std::to_string(ids[i]) + ", not a landmark id (>= 0)");
    }
  }
  std::vector<std::int64_t> sorted(ids.begin(), ids.end());
  std::sort(sorted.begin(), sorted.end());
  const auto twice = std::adjacent_find(sorted.begin(), sorted.end());
  if (twice != sorted.end()) {
    Reject(where, std::string(field) + " holds landmark " + std::to_string(*twice) + " twice");
  }
}

void RequireJsonObject(const std::string& text, std::string_view where, std::string_view field) {
  if (text.empty()) return;
  const std::size_t first = text.find_first_not_of(" \t\r\n");
  const std::size_t last = text.find_last_not_of(" \t\r\n");
  if (first == std::string::npos || text[first] != '{' || text[last] != '}') {
    Reject(where, std::string(field) + " is not a JSON object");
  }
}

void Put(CdrWriter& w, const Header& h) {
  w.Write<std::int64_t>(h.stamp_ns);
  w.WriteString(h.frame_id);
}
void Get(CdrReader& r, Header* h) {
  h->stamp_ns = r.Read<std::int64_t>("Header.stamp_ns");
  h->frame_id = r.ReadString("Header.frame_id");
}

void Put(CdrWriter& w, const Eigen::Vector3d& v) {
  w.WriteArray(std::span<const double>(v.data(), 3));
}
void Get(CdrReader& r, Eigen::Vector3d* v, std::string_view field) {
  r.ReadArray(std::span<double>(v->data(), 3), field);
}

void Put(CdrWriter& w, const Pose& p) {
  Put(w, p.position);
  // Eigen stores quaternion coefficients as (x, y, z, w), the IDL order.
  w.WriteArray(std::span<const double>(p.orientation.coeffs().data(), 4));
}
void Get(CdrReader& r, Pose* p) {
  Get(r, &p->position, "Pose.position");
  r.ReadArray(std::span<double>(p->orientation.coeffs().data(), 4), "Pose.orientation");
}

void Put(CdrWriter& w, const PoseCovariance& c) {
  w.WriteArray(std::span<const double>(c.data(), 36));
}
void Get(CdrReader& r, PoseCovariance* c, std::string_view field) {
  r.ReadArray(std::span<double>(c->data(), 36), field);
}

void Put(CdrWriter& w, const Chunk& c) {
  w.Write<std::uint32_t>(c.index);
  w.Write<std::uint32_t>(c.count);
  w.Write<std::uint64_t>(c.offset);
  w.Write<std::uint64_t>(c.total_bytes);
  w.Write<std::uint32_t>(c.crc32);
  w.Write<std::uint32_t>(c.total_crc32);
  w.WriteSequence(c.data);
}
void Get(CdrReader& r, Chunk* c, std::string_view field) {
  const std::string f(field);
  c->index = r.Read<std::uint32_t>(f + ".index");
  c->count = r.Read<std::uint32_t>(f + ".count");
  c->offset = r.Read<std::uint64_t>(f + ".offset");
  c->total_bytes = r.Read<std::uint64_t>(f + ".total_bytes");
  c->crc32 = r.Read<std::uint32_t>(f + ".crc32");
  c->total_crc32 = r.Read<std::uint32_t>(f + ".total_crc32");
  c->data = r.ReadSequence<std::uint8_t>(f + ".data");
}

}  // namespace perennial::msg::internal
