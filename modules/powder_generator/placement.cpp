#include "placement.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "powderbed/cell_grid.hpp"
#include "powderbed/geometry.hpp"
#include "powderbed/mass_properties.hpp"
#include "powderbed/vec3.hpp"

namespace powderbed {
namespace {

using V3 = Vec3;
using vec::add;

void bounds(const Primitive& p, V3& lo, V3& hi) {
  for (int k = 0; k < 3; ++k) {
    lo[k] = std::min(p.a[k], p.b[k]) - p.r;
    hi[k] = std::max(p.a[k], p.b[k]) + p.r;
  }
}

Primitive shifted(const Primitive& p, const V3& x) {
  return {add(p.a, x), add(p.b, x), p.r};
}

}  // namespace

double Region::volume() const {
  const double w = hi[0] - lo[0], d = hi[1] - lo[1], h = hi[2] - lo[2];
  if (heap_angle <= 0) return w * d * h;
  // Cross-section: the box clipped by two slopes rising from the bottom corners.
  const double t = std::tan(heap_angle);
  const double peak = t * 0.5 * w;  // height of the triangle's apex
  if (h >= peak) return d * 0.5 * w * peak;
  const double run = h / t;  // horizontal run of each slope up to the top
  return d * h * (w - run);
}

double Region::violation(const V3& c, double r, V3* push) const {
  double worst = -1e300;
  auto face = [&](double v, V3 n) {
    if (v > worst) {
      worst = v;
      if (push) *push = n;
    }
  };
  face(lo[0] - (c[0] - r), {-1, 0, 0});
  face(c[0] + r - hi[0], {1, 0, 0});
  face(lo[1] - (c[1] - r), {0, -1, 0});
  face(c[1] + r - hi[1], {0, 1, 0});
  face(lo[2] - (c[2] - r), {0, 0, -1});
  face(c[2] + r - hi[2], {0, 0, 1});
  if (heap_angle > 0) {
    const double sn = std::sin(heap_angle), cs = std::cos(heap_angle);
    // Left slope through (lo.x, lo.z), outward normal (-sin, 0, cos); right mirrored.
    face(-sn * (c[0] - lo[0]) + cs * (c[2] - lo[2]) + r, {-sn, 0, cs});
    face(sn * (c[0] - hi[0]) + cs * (c[2] - lo[2]) + r, {sn, 0, cs});
  }
  return worst;
}

Region Region::stretched(double s) const {
  Region r = *this;
  r.hi[2] = lo[2] + s * (hi[2] - lo[2]);
  if (heap_angle > 0) r.heap_angle = std::atan(s * std::tan(heap_angle));
  return r;
}

namespace {

double itemViolation(const PlacementItem& item, const V3& x, const Region& region, V3* push) {
  double worst = -1e300;
  for (const auto& p : item.prims) {
    V3 n{0, 0, 0};
    for (const V3& e : {p.a, p.b}) {
      const double v = region.violation(add(e, x), p.r, &n);
      if (v > worst) {
        worst = v;
        if (push) *push = n;
      }
    }
  }
  return worst;
}

}  // namespace

PlacementResult placeItems(const std::vector<PlacementItem>& items, const Region& region,
                           const std::vector<Primitive>& obstacles, std::mt19937_64& rng,
                           const PlacementOptions& opt,
                           const std::function<void(double)>& progress) {
  PlacementResult res;
  res.positions.assign(items.size(), V3{0, 0, 0});
  res.rotations.assign(items.size(), {1, 0, 0, 0});
  std::vector<std::vector<Primitive>> placed_prims(items.size());
  if (items.empty()) return res;
  double rmax = 0.0, rmin = 1e300;
  std::size_t nprim = 0;
  for (const auto& it : items) {
    nprim += it.prims.size();
    for (const auto& p : it.prims) {
      rmax = std::max(rmax, p.r);
      rmin = std::min(rmin, p.r);
    }
  }
  const double h = 2.0 * rmax;
  const double margin = 1e-5 * rmin;  // separation kept between placed surfaces
  // Obstacles near the region only.
  std::vector<Primitive> fixed;
  double reach = 0.0;
  for (const auto& it : items)
    reach = std::max(reach, it.bounding_radius);
  const Region tallest = region.stretched(opt.max_stretch);
  for (const auto& o : obstacles) {
    V3 lo, hi;
    bounds(o, lo, hi);
    bool near = true;
    for (int k = 0; k < 3; ++k)
      near = near && hi[k] >= tallest.lo[k] - reach && lo[k] <= tallest.hi[k] + reach;
    if (near) fixed.push_back(o);
  }
  // Bulkier bodies first: they are the hard ones to fit (fibres, thin, come late).
  std::vector<int> order(items.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return items[a].volume > items[b].volume; });

  // All primitives: fixed first (ids < nfixed), then the items' at their positions.
  const int nfixed = static_cast<int>(fixed.size());
  std::vector<Primitive> world;
  std::vector<int> prim_item;  // -1 for fixed
  auto collides = [&](const CellGrid& grid, const Primitive& p, int self) {
    V3 lo, hi;
    bounds(p, lo, hi);
    bool hit = false;
    grid.forCells(lo, hi, [&](std::uint64_t key) {
      if (hit) return;
      if (const auto* ids = grid.at(key))
        for (int q : *ids) {
          if (prim_item[q] == self) continue;
          if (primitiveGap(p, world[q], nullptr) < margin) {
            hit = true;
            return;
          }
        }
    });
    return hit;
  };

  // ---- random sequential addition, loosening the region until it works ------------
  double stretch = 1.0;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  while (true) {
    const Region reg = region.stretched(stretch);
    CellGrid grid(h);
    world.assign(fixed.begin(), fixed.end());
    prim_item.assign(fixed.size(), -1);
    for (int q = 0; q < nfixed; ++q) {
      V3 lo, hi;
      bounds(world[q], lo, hi);
      grid.insert(q, lo, hi);
    }
    auto tryPlace = [&](int i, int attempts) {
      const auto& item = items[i];
      PlacementItem turned;
      for (int a = 0; a < attempts; ++a) {
        // A fresh random orientation every attempt (Shoemake), when allowed.
        std::array<double, 4> q{1, 0, 0, 0};
        if (opt.reorient) {
          const double u1 = u(rng), u2 = 2 * M_PI * u(rng), u3 = 2 * M_PI * u(rng);
          const double sa = std::sqrt(1 - u1), sb = std::sqrt(u1);
          q = {sb * std::cos(u3), sa * std::sin(u2), sa * std::cos(u2), sb * std::sin(u3)};
          turned.prims.resize(item.prims.size());
          for (std::size_t m = 0; m < item.prims.size(); ++m)
            turned.prims[m] = {rotate(q, item.prims[m].a), rotate(q, item.prims[m].b),
                               item.prims[m].r};
        }
        const PlacementItem& it = opt.reorient ? turned : item;
        // The box of reference points for which the item's bounding box fits.
        V3 plo{1e300, 1e300, 1e300}, phi{-1e300, -1e300, -1e300};
        for (const auto& p : it.prims) {
          V3 lo, hi;
          bounds(p, lo, hi);
          for (int k = 0; k < 3; ++k)
            plo[k] = std::min(plo[k], lo[k]), phi[k] = std::max(phi[k], hi[k]);
        }
        V3 xlo, xhi;
        for (int k = 0; k < 3; ++k)
          xlo[k] = reg.lo[k] - plo[k], xhi[k] = reg.hi[k] - phi[k];
        if (xlo[0] > xhi[0] || xlo[1] > xhi[1] || xlo[2] > xhi[2]) continue;
        const V3 x{xlo[0] + u(rng) * (xhi[0] - xlo[0]), xlo[1] + u(rng) * (xhi[1] - xlo[1]),
                   xlo[2] + u(rng) * (xhi[2] - xlo[2])};
        if (itemViolation(it, x, reg, nullptr) > 0) continue;
        bool hit = false;
        for (const auto& p : it.prims)
          if ((hit = collides(grid, shifted(p, x), i))) break;
        if (hit) continue;
        res.positions[i] = x;
        res.rotations[i] = q;
        placed_prims[i] = it.prims;
        for (const auto& p : it.prims) {
          const int id = static_cast<int>(world.size());
          world.push_back(shifted(p, x));
          prim_item.push_back(i);
          V3 lo, hi;
          bounds(world[id], lo, hi);
          grid.insert(id, lo, hi);
        }
        return true;
      }
      return false;
    };
    // One pass with the normal number of attempts; the few that failed get twenty
    // times as many in the space left, before the region is loosened.
    std::vector<int> failed;
    for (std::size_t n = 0; n < order.size(); ++n) {
      if (!tryPlace(order[n], opt.attempts)) {
        failed.push_back(order[n]);
      }
      if (failed.size() > order.size() / 100 + 10) break;
      if (progress && n % 256 == 0) progress(0.5 * static_cast<double>(n) / order.size());
    }
    bool ok = failed.size() <= order.size() / 100 + 10;
    for (std::size_t n = 0; ok && n < failed.size(); ++n)
      ok = tryPlace(failed[n], 20 * opt.attempts);
    if (ok) break;
    stretch *= opt.loosen_factor;
    if (stretch > opt.max_stretch)
      throw std::runtime_error(
          "random insertion failed even in a region " + std::to_string(opt.max_stretch) +
          " times as tall: the bodies do not fit (region too small for the amount of powder)");
  }
  res.stretch = stretch;
  if (stretch == 1.0) {
    if (progress) progress(1.0);
    return res;
  }

  std::vector<PlacementItem> placed(items.size());
  for (std::size_t i = 0; i < items.size(); ++i) {
    placed[i].prims = placed_prims[i];
    placed[i].bounding_radius = items[i].bounding_radius;
  }
  // ---- compression: squeeze heights step by step, projecting overlaps out ----------
  // Gauss-Seidel projection: each body in turn moves by the mean correction of its
  // overlaps (half of each for a movable partner, all of it against a fixed obstacle),
  // then back inside the region. The grid is rebuilt every sweep with a slack so that
  // moves within a sweep stay visible.
  res.compressed = true;
  std::vector<int> first(items.size() + 1, 0);
  for (std::size_t i = 0; i < items.size(); ++i)
    first[i + 1] = first[i] + static_cast<int>(placed[i].prims.size());
  std::vector<int> stamp;
  const double slack = 0.5 * rmin;
  const double omega = 1.8;  // over-relaxation: measured 2-3x fewer sweeps than 1.0
  // Intermediate steps only need to stay near overlap-free; the last one is resolved
  // to 1e-6 of the smallest radius.
  const double loose_tolerance = 1e-2 * rmin, final_tolerance = 1e-6 * rmin;
  const double z0 = region.lo[2];
  const double s_start = stretch;
  double s = stretch;
  while (s > 1.0) {
    const double s_new = std::max(1.0, s * opt.compress_step);
    for (auto& x : res.positions)
      x[2] = z0 + (x[2] - z0) * (s_new / s);
    s = s_new;
    ++res.compression_steps;
    const Region reg = region.stretched(s);
    bool clean = false;
    double left_overlap = 0, left_wall = 0;
    const bool last = s <= 1.0;
    const double tolerance = last ? final_tolerance : loose_tolerance;
    const int sweeps = last ? 10 * opt.relax_iterations : opt.relax_iterations;
    for (int sweep = 0; sweep < sweeps; ++sweep) {
      ++res.relax_sweeps;
      world.assign(fixed.begin(), fixed.end());
      prim_item.assign(fixed.size(), -1);
      for (std::size_t i = 0; i < items.size(); ++i)
        for (const auto& p : placed[i].prims) {
          world.push_back(shifted(p, res.positions[i]));
          prim_item.push_back(static_cast<int>(i));
        }
      CellGrid grid(h);
      for (int q = 0; q < static_cast<int>(world.size()); ++q) {
        V3 lo, hi;
        bounds(world[q], lo, hi);
        for (int k = 0; k < 3; ++k)
          lo[k] -= slack, hi[k] += slack;
        grid.insert(q, lo, hi);
      }
      stamp.assign(world.size(), -1);
      double worst = 0.0, worst_wall = 0.0;
      auto shiftItem = [&](int item, const V3& by) {
        V3& x = res.positions[item];
        for (int k = 0; k < 3; ++k)
          x[k] += by[k];
        for (int q = nfixed + first[item]; q < nfixed + first[item + 1]; ++q)
          world[q] = shifted(world[q], by);
      };
      for (std::size_t i = 0; i < items.size(); ++i) {
        const int self = static_cast<int>(i);
        for (int p = nfixed + first[i]; p < nfixed + first[i + 1]; ++p) {
          V3 lo, hi;
          bounds(world[p], lo, hi);
          grid.forCells(lo, hi, [&](std::uint64_t key) {
            const auto* ids = grid.at(key);
            if (!ids) return;
            for (int q : *ids) {
              const int iq = prim_item[q];
              if (iq == self || stamp[q] == p) continue;
              stamp[q] = p;
              V3 n{0, 0, 0};
              const double gap = primitiveGap(world[p], world[q], &n);
              // Push to a small positive gap, count only true overlaps: the projection
              // then ends in a finite number of sweeps instead of creeping up on zero.
              if (gap >= margin) continue;
              if (gap < 0) worst = std::max(worst, -gap);
              const double push = omega * (2.0 * margin - gap);
              if (iq < 0) {
                shiftItem(self, {push * n[0], push * n[1], push * n[2]});
              } else {
                shiftItem(self, {0.5 * push * n[0], 0.5 * push * n[1], 0.5 * push * n[2]});
                shiftItem(iq, {-0.5 * push * n[0], -0.5 * push * n[1], -0.5 * push * n[2]});
              }
            }
          });
        }
        // Back inside along the worst face, repeatedly (a wedge between a heap slope and
        // the floor needs several alternating pushes).
        for (int rep = 0; rep < 256; ++rep) {
          V3 n{0, 0, 0};
          const double v = itemViolation(placed[i], res.positions[i], reg, &n);
          if (v <= 0) break;
          if (rep == 0) worst_wall = std::max(worst_wall, v);
          const double m = v + margin;
          shiftItem(self, {-m * n[0], -m * n[1], -m * n[2]});
        }
      }
      left_overlap = worst, left_wall = worst_wall;
      if (worst <= tolerance && worst_wall <= tolerance) {
        clean = true;
        break;
      }
    }
    if (!clean && left_overlap <= tolerance) {
      double biggest = 0;
      for (const auto& it : items)
        biggest = std::max(biggest, 2 * it.bounding_radius);
      throw std::runtime_error(
          "some bodies do not fit inside the region at its target size (they stay up to " +
          std::to_string(left_wall * 1e6) + " um outside it; the largest body is " +
          std::to_string(biggest * 1e6) + " um across): enlarge the region or cap the sizes");
    }
    if (!clean)
      throw std::runtime_error(
          "the powder jammed while being compressed to the target solid fraction (height " +
          std::to_string(s) + " times the target's after " + std::to_string(res.compression_steps) +
          " steps; overlaps of up to " + std::to_string(left_overlap * 1e6) + " um and " +
          std::to_string(left_wall * 1e6) + " um outside the region remain); lower solid_fraction");
    if (progress) progress(0.5 + 0.5 * (s_start - s) / (s_start - 1.0));
  }
  return res;
}

}  // namespace powderbed
