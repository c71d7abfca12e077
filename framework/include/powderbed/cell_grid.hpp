// A hash grid of ids by the cells of edge h their bounding boxes touch, keyed by the
// cell's integer coordinates (21 bits each, so +-2^20 cells around the origin), for
// the overlap searches outside the engine (the generator's placement). The engine keeps
// its own grid: a list sorted by cell, periodic, rebuilt every few steps, where a pair
// is taken once in the lowest cell the two share (fibres.cpp), which a hash map cannot
// do as fast.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace powderbed {

class CellGrid {
 public:
  using V3 = std::array<double, 3>;
  explicit CellGrid(double h) : inv_(1.0 / h) {}
  void clear() { cells_.clear(); }
  /// Calls f(key) for every cell the box [lo, hi] touches.
  template <class F>
  void forCells(const V3& lo, const V3& hi, F&& f) const {
    const long long i0 = cell(lo[0]), i1 = cell(hi[0]), j0 = cell(lo[1]), j1 = cell(hi[1]),
                    k0 = cell(lo[2]), k1 = cell(hi[2]);
    for (long long k = k0; k <= k1; ++k)
      for (long long j = j0; j <= j1; ++j)
        for (long long i = i0; i <= i1; ++i)
          f(key(i, j, k));
  }
  /// Files `id` under every cell its box [lo, hi] touches.
  void insert(int id, const V3& lo, const V3& hi) {
    forCells(lo, hi, [&](std::uint64_t k) { cells_[k].push_back(id); });
  }
  /// The ids filed under cell `k`, in the order they were inserted; null when none.
  const std::vector<int>* at(std::uint64_t k) const {
    auto it = cells_.find(k);
    return it == cells_.end() ? nullptr : &it->second;
  }

 private:
  long long cell(double x) const { return static_cast<long long>(std::floor(x * inv_)); }
  static std::uint64_t key(long long i, long long j, long long k) {
    const auto u = [](long long v) {
      return static_cast<std::uint64_t>(v + (1LL << 20)) & 0x1FFFFF;
    };
    return (u(i) << 42) | (u(j) << 21) | u(k);
  }
  double inv_;
  std::unordered_map<std::uint64_t, std::vector<int>> cells_;
};

}  // namespace powderbed
