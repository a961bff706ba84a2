#include "perennial/map/vertex_grid.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "perennial/common/error.h"

namespace perennial::map {
namespace {

// Cell coordinates are packed 21 bits per axis; with 10 m cells this spans +-10,000 km, far beyond
// any map, and coordinates outside wrap harmlessly (a collision only costs distance checks).
constexpr int64_t kAxisBits = 21;
constexpr uint64_t kAxisMask = (uint64_t{1} << kAxisBits) - 1;

}  // namespace

VertexGrid::VertexGrid(const std::vector<Eigen::Vector3d>& points, double cell_size_m)
    : cell_size_(cell_size_m) {
  if (!(cell_size_m > 0.0) || !std::isfinite(cell_size_m)) {
    throw InputError("VertexGrid: cell size must be a positive finite number, got " +
                     std::to_string(cell_size_m));
  }
  std::vector<std::pair<CellKey, uint32_t>> keyed;
  keyed.reserve(points.size());
  for (uint32_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d& p = points[i];
    if (!p.allFinite()) continue;
    keyed.emplace_back(KeyOf(CellCoordinate(p.x()), CellCoordinate(p.y()), CellCoordinate(p.z())),
                       i);
  }
  std::sort(keyed.begin(), keyed.end());
  points_.reserve(keyed.size());
  original_index_.reserve(keyed.size());
  for (uint32_t i = 0; i < keyed.size(); ++i) {
    points_.push_back(points[keyed[i].second]);
    original_index_.push_back(keyed[i].second);
    if (i == 0 || keyed[i].first != keyed[i - 1].first) {
      cells_[keyed[i].first] = Range{i, i + 1};
    } else {
      cells_[keyed[i].first].end = i + 1;
    }
  }
}

int64_t VertexGrid::CellCoordinate(double v) const {
  // Clamped before the conversion, which is undefined beyond int64's range: maps decoded from a
  // payload may hold any finite coordinate. 2^52 cells is beyond any real map and keeps
  // differences of cell coordinates far from overflow.
  constexpr double kMaxCell = 0x1.0p52;
  return static_cast<int64_t>(std::clamp(std::floor(v / cell_size_), -kMaxCell, kMaxCell));
}

VertexGrid::CellKey VertexGrid::KeyOf(int64_t ix, int64_t iy, int64_t iz) const {
  return (static_cast<uint64_t>(ix) & kAxisMask) |
         ((static_cast<uint64_t>(iy) & kAxisMask) << kAxisBits) |
         ((static_cast<uint64_t>(iz) & kAxisMask) << (2 * kAxisBits));
}

void VertexGrid::Query(const Eigen::Vector3d& center, double radius_m,
                       std::vector<uint32_t>* out) const {
  if (!(radius_m >= 0.0) || !center.allFinite() || points_.empty()) return;
  const size_t first = out->size();
  const double r2 = radius_m * radius_m;
  const int64_t x0 = CellCoordinate(center.x() - radius_m);
  const int64_t x1 = CellCoordinate(center.x() + radius_m);
  const int64_t y0 = CellCoordinate(center.y() - radius_m);
  const int64_t y1 = CellCoordinate(center.y() + radius_m);
  const int64_t z0 = CellCoordinate(center.z() - radius_m);
  const int64_t z1 = CellCoordinate(center.z() + radius_m);
  // A huge radius would visit more empty cells than there are points: scan everything instead.
  const double cells = static_cast<double>(x1 - x0 + 1) * static_cast<double>(y1 - y0 + 1) *
                       static_cast<double>(z1 - z0 + 1);
  if (cells > static_cast<double>(cells_.size())) {
    for (uint32_t i = 0; i < points_.size(); ++i) {
      if ((points_[i] - center).squaredNorm() <= r2) out->push_back(original_index_[i]);
    }
  } else {
    for (int64_t ix = x0; ix <= x1; ++ix) {
      for (int64_t iy = y0; iy <= y1; ++iy) {
        for (int64_t iz = z0; iz <= z1; ++iz) {
          const auto it = cells_.find(KeyOf(ix, iy, iz));
          if (it == cells_.end()) continue;
          for (uint32_t i = it->second.begin; i < it->second.end; ++i) {
            if ((points_[i] - center).squaredNorm() <= r2) out->push_back(original_index_[i]);
          }
        }
      }
    }
  }
  std::sort(out->begin() + static_cast<std::ptrdiff_t>(first), out->end());
}

}  // namespace perennial::map
