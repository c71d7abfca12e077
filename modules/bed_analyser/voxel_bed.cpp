#include "bed_analyser/voxel_bed.hpp"

#include "powderbed/mass_properties.hpp"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <tuple>

#include <openvdb/tools/Prune.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

namespace powderbed::vdb {

void ensureOpenVdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

double signedDistance(const SolidPrimitive& s, const std::array<double, 3>& p) {
  const double ux = s.b[0] - s.a[0], uy = s.b[1] - s.a[1], uz = s.b[2] - s.a[2];
  const double wx = p[0] - s.a[0], wy = p[1] - s.a[1], wz = p[2] - s.a[2];
  const double uu = ux * ux + uy * uy + uz * uz;
  double t = uu > 0.0 ? (wx * ux + wy * uy + wz * uz) / uu : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  const double dx = wx - t * ux, dy = wy - t * uy, dz = wz - t * uz;
  return std::sqrt(dx * dx + dy * dy + dz * dz) - s.r;
}

namespace {

constexpr double kUm = 1e6;

}  // namespace

std::vector<ParticlePrimitives> bedPrimitives(const BodyStore& b, const PeriodicFrame& frame) {
  return powderbed::particlePrimitives(b, frame, kUm);
}

std::vector<SolidPrimitive> solidPrimitives(const BodyStore& b, const PeriodicFrame& frame) {
  std::vector<SolidPrimitive> out;
  out.reserve(b.size() + b.memberCount());
  for (const auto& p : bedPrimitives(b, frame))
    for (const auto& s : p.prims) {
      // Images across the periodic faces the primitive crosses (all combinations).
      const std::size_t first = out.size();
      out.push_back(s);
      for (int k = 0; k < 3; ++k) {
        if (!frame.periodic[k]) continue;
        const double lo = frame.lo[k] * kUm, hi = frame.hi[k] * kUm, L = hi - lo;
        if (!(L > 0.0)) continue;
        const std::size_t n = out.size();
        for (std::size_t c = first; c < n; ++c) {
          const SolidPrimitive q = out[c];
          if (std::min(q.a[k], q.b[k]) - q.r < lo) {
            SolidPrimitive im = q;
            im.a[k] += L, im.b[k] += L;
            out.push_back(im);
          }
          if (std::max(q.a[k], q.b[k]) + q.r > hi) {
            SolidPrimitive im = q;
            im.a[k] -= L, im.b[k] -= L;
            out.push_back(im);
          }
        }
      }
    }
  return out;
}

namespace {

using openvdb::Coord;
using openvdb::FloatGrid;
using LeafT = FloatGrid::TreeType::LeafNodeType;

struct LeafEntry {
  std::int32_t x, y, z;  // leaf origin / 8
  std::int32_t prim;
  bool operator<(const LeafEntry& o) const {
    return std::tie(x, y, z, prim) < std::tie(o.x, o.y, o.z, o.prim);
  }
};

// Distance from p to the axis-aligned box [lo, hi] (0 inside).
double boxDistance(const std::array<double, 3>& p, const std::array<double, 3>& lo,
                   const std::array<double, 3>& hi) {
  double s = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double d = std::max({lo[k] - p[k], 0.0, p[k] - hi[k]});
    s += d * d;
  }
  return std::sqrt(s);
}

}  // namespace

VoxelBed voxelise(const std::vector<SolidPrimitive>& solid, const VoxelOptions& opt) {
  ensureOpenVdb();
  if (!(opt.voxel_um > 0.0)) throw std::invalid_argument("voxel size must be positive");
  if (opt.supersample < 1) throw std::invalid_argument("supersample must be at least 1");
  const double h = opt.voxel_um;
  const double band_in = opt.band_voxels * h;
  const double band_out = std::max(band_in, opt.exterior_band_um + h);
  constexpr int kDim = static_cast<int>(LeafT::DIM);  // 8
  const double leaf_um = kDim * h;

  // Bin primitives into the leaf nodes their band can reach. A leaf is listed only if
  // the primitive's surface, widened by the band, comes nearer than the leaf's box.
  std::vector<std::vector<LeafEntry>> per(solid.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, solid.size()), [&](const auto& range) {
    for (std::size_t p = range.begin(); p != range.end(); ++p) {
      const SolidPrimitive& s = solid[p];
      const double reach = s.r + band_out;
      std::array<int, 3> l0{}, l1{};
      for (int k = 0; k < 3; ++k) {
        const double lo = std::min(s.a[k], s.b[k]) - reach, hi = std::max(s.a[k], s.b[k]) + reach;
        // voxel i covers [(i - 0.5) h, (i + 0.5) h]
        const int i0 = static_cast<int>(std::floor(lo / h + 0.5));
        const int i1 = static_cast<int>(std::floor(hi / h + 0.5));
        l0[k] = i0 >> 3;  // arithmetic shift: floor division for negatives
        l1[k] = i1 >> 3;
      }
      auto& v = per[p];
      for (int x = l0[0]; x <= l1[0]; ++x)
        for (int y = l0[1]; y <= l1[1]; ++y)
          for (int z = l0[2]; z <= l1[2]; ++z) {
            const std::array<double, 3> blo{(x * kDim - 0.5) * h, (y * kDim - 0.5) * h,
                                            (z * kDim - 0.5) * h};
            const std::array<double, 3> bhi{blo[0] + leaf_um, blo[1] + leaf_um, blo[2] + leaf_um};
            // Capsule: distance to the box from the segment is at least the distance from
            // the nearest of a few points minus the half length; use the exact bound for
            // spheres and a conservative one for capsules.
            const std::array<double, 3> mid{0.5 * (s.a[0] + s.b[0]), 0.5 * (s.a[1] + s.b[1]),
                                            0.5 * (s.a[2] + s.b[2])};
            const double half = 0.5 * std::sqrt((s.b[0] - s.a[0]) * (s.b[0] - s.a[0]) +
                                                (s.b[1] - s.a[1]) * (s.b[1] - s.a[1]) +
                                                (s.b[2] - s.a[2]) * (s.b[2] - s.a[2]));
            if (boxDistance(mid, blo, bhi) - half > reach) continue;
            v.push_back({x, y, z, static_cast<std::int32_t>(p)});
          }
    }
  });
  std::vector<LeafEntry> entries;
  {
    std::size_t n = 0;
    for (const auto& v : per)
      n += v.size();
    entries.reserve(n);
    for (auto& v : per) {
      entries.insert(entries.end(), v.begin(), v.end());
      std::vector<LeafEntry>().swap(v);
    }
  }
  tbb::parallel_sort(entries.begin(), entries.end());
  std::vector<std::size_t> starts;
  for (std::size_t e = 0; e < entries.size(); ++e)
    if (e == 0 || entries[e].x != entries[e - 1].x || entries[e].y != entries[e - 1].y ||
        entries[e].z != entries[e - 1].z)
      starts.push_back(e);
  starts.push_back(entries.size());
  const std::size_t n_leaves = starts.size() - 1;

  std::vector<LeafT*> sdf_leaves(n_leaves, nullptr), frac_leaves(n_leaves, nullptr);
  const double half_diag = 0.5 * std::sqrt(3.0) * h;
  const int n = opt.supersample;
  const double inv_n3 = 1.0 / (static_cast<double>(n) * n * n);

  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n_leaves), [&](const auto& range) {
    std::vector<const SolidPrimitive*> prims, near;
    for (std::size_t L = range.begin(); L != range.end(); ++L) {
      prims.clear();
      for (std::size_t e = starts[L]; e < starts[L + 1]; ++e)
        prims.push_back(&solid[static_cast<std::size_t>(entries[e].prim)]);
      const Coord origin(entries[starts[L]].x * kDim, entries[starts[L]].y * kDim,
                         entries[starts[L]].z * kDim);
      auto* sl = new LeafT(origin, static_cast<float>(band_out), false);
      LeafT* fl = opt.fraction ? new LeafT(origin, 0.0f, false) : nullptr;
      bool any_frac = false;
      for (int i = 0; i < kDim; ++i)
        for (int j = 0; j < kDim; ++j)
          for (int k = 0; k < kDim; ++k) {
            const Coord ijk = origin.offsetBy(i, j, k);
            const std::array<double, 3> c{ijk.x() * h, ijk.y() * h, ijk.z() * h};
            double d = band_out;
            // The primitives that can cover part of this voxel: only they are sampled.
            near.clear();
            for (const auto* s : prims) {
              const double ds = signedDistance(*s, c);
              d = std::min(d, ds);
              if (ds < half_diag) near.push_back(s);
            }
            // Level set: active within the band; inside deeper than the band the value is
            // the negative background, outside the positive one.
            if (d < band_out && d > -band_in)
              sl->setValueOn(ijk, static_cast<float>(d));
            else
              sl->setValueOff(ijk, static_cast<float>(d <= -band_in ? -band_out : band_out));
            if (!fl) continue;
            double f;
            if (d <= -half_diag) {
              f = 1.0;
            } else if (d >= half_diag) {
              f = 0.0;
            } else {
              int inside = 0;
              for (int a = 0; a < n; ++a)
                for (int bb = 0; bb < n; ++bb)
                  for (int cc = 0; cc < n; ++cc) {
                    const std::array<double, 3> q{c[0] + ((a + 0.5) / n - 0.5) * h,
                                                  c[1] + ((bb + 0.5) / n - 0.5) * h,
                                                  c[2] + ((cc + 0.5) / n - 0.5) * h};
                    for (const auto* s : near)
                      if (signedDistance(*s, q) < 0.0) {
                        ++inside;
                        break;
                      }
                  }
              f = inside * inv_n3;
            }
            if (f > 0.0) {
              fl->setValueOn(ijk, static_cast<float>(f));
              any_frac = true;
            }
          }
      sdf_leaves[L] = sl;
      if (fl && any_frac)
        frac_leaves[L] = fl;
      else
        delete fl;
    }
  });

  VoxelBed out;
  out.voxel_um = h;
  auto transform = openvdb::math::Transform::createLinearTransform(h);
  out.sdf = FloatGrid::create(static_cast<float>(band_out));
  out.sdf->setTransform(transform);
  out.sdf->setGridClass(openvdb::GRID_LEVEL_SET);
  out.sdf->setName("sdf");
  for (auto* l : sdf_leaves)
    out.sdf->tree().addLeaf(l);
  // Inactive leaves deep inside become inside tiles (-background); the sign of every
  // inactive value is right already (set per voxel above), so no flood fill is needed.
  openvdb::tools::pruneLevelSet(out.sdf->tree());
  if (opt.fraction) {
    out.fraction = FloatGrid::create(0.0f);
    out.fraction->setTransform(transform->copy());
    out.fraction->setGridClass(openvdb::GRID_FOG_VOLUME);
    out.fraction->setName("solid_fraction");
    for (auto* l : frac_leaves)
      if (l) out.fraction->tree().addLeaf(l);
  }
  return out;
}

}  // namespace powderbed::vdb
