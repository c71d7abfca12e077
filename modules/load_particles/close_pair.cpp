// Close pairs by a grid of cells at least the largest radius wide: two centres closer
// than the smaller radius lie in the same or neighbouring cells.
#include "close_pair.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <set>

namespace powderbed {

namespace {

using Cell = std::array<std::int64_t, 3>;

}  // namespace

std::optional<ClosePair> findClosePair(const BodyStore& b, const std::array<bool, 3>& periodic,
                                       const std::array<double, 3>& lo,
                                       const std::array<double, 3>& hi) {
  const std::size_t n = b.size();
  if (n < 2) return std::nullopt;
  const std::vector<double>& r = b.radius;
  std::vector<std::array<double, 3>> p(n);
  for (std::size_t i = 0; i < n; ++i)
    p[i] = {b.px[i], b.py[i], b.pz[i]};
  const double h = *std::max_element(r.begin(), r.end());
  // Per axis: the origin, the cell width (>= h) and, on a periodic axis, the cell count.
  std::array<double, 3> origin{}, width{};
  std::array<std::int64_t, 3> count{};
  for (std::size_t a = 0; a < 3; ++a) {
    if (periodic[a]) {
      const double L = hi[a] - lo[a];
      count[a] = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::floor(L / h)));
      origin[a] = lo[a], width[a] = L / static_cast<double>(count[a]);
    } else {
      origin[a] = std::numeric_limits<double>::infinity();
      for (const auto& q : p)
        origin[a] = std::min(origin[a], q[a]);
      width[a] = h, count[a] = 0;
    }
  }
  auto cellOf = [&](const std::array<double, 3>& q) {
    Cell c{};
    for (std::size_t a = 0; a < 3; ++a) {
      const double f = std::floor((q[a] - origin[a]) / width[a]);
      c[a] = static_cast<std::int64_t>(std::clamp(f, 0.0, 1e15));
      if (count[a] > 0) c[a] = std::min(c[a], count[a] - 1);
    }
    return c;
  };
  std::vector<std::pair<Cell, std::size_t>> sorted(n);
  for (std::size_t i = 0; i < n; ++i)
    sorted[i] = {cellOf(p[i]), i};
  std::sort(sorted.begin(), sorted.end());

  std::optional<ClosePair> best;
  for (std::size_t i = 0; i < n; ++i) {
    const Cell c = cellOf(p[i]);
    std::set<Cell> around;  // neighbours, once each where a periodic axis has < 3 cells
    for (std::int64_t dx = -1; dx <= 1; ++dx)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dz = -1; dz <= 1; ++dz) {
          Cell m{c[0] + dx, c[1] + dy, c[2] + dz};
          bool inside = true;
          for (std::size_t a = 0; a < 3; ++a) {
            if (count[a] > 0)
              m[a] = ((m[a] % count[a]) + count[a]) % count[a];
            else
              inside = inside && m[a] >= 0;
          }
          if (inside) around.insert(m);
        }
    for (const Cell& m : around) {
      auto it = std::lower_bound(sorted.begin(), sorted.end(), std::make_pair(m, std::size_t{0}));
      for (; it != sorted.end() && it->first == m; ++it) {
        const std::size_t j = it->second;
        if (j <= i) continue;
        double d2 = 0.0;
        for (std::size_t a = 0; a < 3; ++a) {
          double d = p[j][a] - p[i][a];
          if (periodic[a]) {
            const double L = hi[a] - lo[a];
            d -= L * std::round(d / L);
          }
          d2 += d * d;
        }
        const double d = std::sqrt(d2);
        if (!(d < std::min(r[i], r[j]))) continue;
        if (!best || j < best->second || (j == best->second && i < best->first))
          best = ClosePair{i, j, d};
      }
    }
  }
  return best;
}

}  // namespace powderbed
