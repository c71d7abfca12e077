#include "bed_analyser/bed_analysis.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <numeric>

#include <openvdb/math/Ray.h>
#include <openvdb/tools/RayIntersector.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "powderbed/geometry.hpp"
#include "powderbed/quantile.hpp"

namespace powderbed::vdb {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kUm = 1e6;

// Fraction of [a, b] covered by [lo, hi].
double overlap1(double a, double b, double lo, double hi) {
  const double o = std::min(b, hi) - std::max(a, lo);
  return o > 0.0 ? o / (b - a) : 0.0;
}
}  // namespace

std::vector<ParticleSolid> particleSolids(const BodyStore& b, const MaterialTable& materials,
                                          const PeriodicFrame& frame) {
  std::vector<ParticleSolid> out;
  for (auto& p : bedPrimitives(b, frame)) {
    ParticleSolid s;
    const auto i = static_cast<std::size_t>(p.body);
    if (p.fibre >= 0) {
      // Straight-capsule volume: cylinders plus one sphere for the two end caps (exact for
      // a straight fibre; bent joints overlap by a sliver of order r^3 theta).
      const double r = p.prims.front().r;
      double len = 0.0;
      for (const auto& q : p.prims)
        len += std::sqrt((q.b[0] - q.a[0]) * (q.b[0] - q.a[0]) +
                         (q.b[1] - q.a[1]) * (q.b[1] - q.a[1]) +
                         (q.b[2] - q.a[2]) * (q.b[2] - q.a[2]));
      s.volume_um3 = kPi * r * r * len + 4.0 / 3.0 * kPi * r * r * r;
    } else if (b.kind[i] == BodyKind::kClump) {
      const double rho = materials[b.material[i]].density;
      if (!(rho > 0.0))
        throw std::runtime_error("body id " + std::to_string(b.id[i]) +
                                 ": its material has no density, so its volume is unknown");
      s.volume_um3 = b.mass[i] / rho * 1e18;
    } else {
      const double r = p.prims.front().r;
      s.volume_um3 = 4.0 / 3.0 * kPi * r * r * r;
      s.sphere = true;
    }
    s.prims = std::move(p.prims);
    out.push_back(std::move(s));
  }
  return out;
}

namespace {

// Volume of one particle (one image) inside the box.
double particleInBox(const ParticleSolid& p, const std::array<double, 3>& shift, const BoxUm& box,
                     bool& cut) {
  std::array<double, 3> lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (const auto& q : p.prims)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], std::min(q.a[k], q.b[k]) - q.r + shift[k]);
      hi[k] = std::max(hi[k], std::max(q.a[k], q.b[k]) + q.r + shift[k]);
    }
  bool inside = true;
  for (int k = 0; k < 3; ++k) {
    if (hi[k] <= box.lo[k] || lo[k] >= box.hi[k]) return 0.0;
    inside = inside && lo[k] >= box.lo[k] && hi[k] <= box.hi[k];
  }
  if (inside) return p.volume_um3;
  cut = true;
  if (p.sphere) {
    const auto& q = p.prims.front();
    Box bx{box.lo, box.hi};
    return sphereBoxVolume({q.a[0] + shift[0], q.a[1] + shift[1], q.a[2] + shift[2]}, q.r, bx);
  }
  // Midpoint lattice over the particle's bounding box; the ratio of samples in the box to
  // samples in the particle scales its exact volume.
  constexpr int kN = 64;
  std::size_t in_solid = 0, in_box = 0;
  std::array<double, 3> step{};
  for (int k = 0; k < 3; ++k)
    step[k] = (hi[k] - lo[k]) / kN;
  for (int a = 0; a < kN; ++a)
    for (int c = 0; c < kN; ++c)
      for (int d = 0; d < kN; ++d) {
        const std::array<double, 3> x{lo[0] + (a + 0.5) * step[0], lo[1] + (c + 0.5) * step[1],
                                      lo[2] + (d + 0.5) * step[2]};
        const std::array<double, 3> xs{x[0] - shift[0], x[1] - shift[1], x[2] - shift[2]};
        bool solid = false;
        for (const auto& q : p.prims)
          if (signedDistance(q, xs) < 0.0) {
            solid = true;
            break;
          }
        if (!solid) continue;
        ++in_solid;
        in_box += x[0] >= box.lo[0] && x[0] < box.hi[0] && x[1] >= box.lo[1] && x[1] < box.hi[1] &&
                  x[2] >= box.lo[2] && x[2] < box.hi[2];
      }
  return in_solid ? p.volume_um3 * static_cast<double>(in_box) / static_cast<double>(in_solid)
                  : 0.0;
}

}  // namespace

PackingExact packingDensityExact(const std::vector<ParticleSolid>& particles,
                                 const PeriodicFrame& frame, const BoxUm& box) {
  // Images -L, 0, +L on the periodic axes (particles are wrapped into [lo, hi)); with a
  // box no wider than the period each piece of solid is counted once.
  std::vector<std::array<double, 3>> shifts{{0, 0, 0}};
  for (int k = 0; k < 3; ++k) {
    if (!frame.periodic[k]) continue;
    const double L = (frame.hi[k] - frame.lo[k]) * kUm;
    if (!(L > 0.0)) continue;
    if (box.hi[k] - box.lo[k] > L * (1 + 1e-12))
      throw std::runtime_error("the analysis box is wider than the periodic domain along " +
                               std::string(1, "xyz"[k]));
    const std::size_t n = shifts.size();
    for (std::size_t s = 0; s < n; ++s) {
      auto m = shifts[s], p = shifts[s];
      m[k] -= L, p[k] += L;
      shifts.push_back(m);
      shifts.push_back(p);
    }
  }
  std::vector<double> vol(particles.size(), 0.0);
  std::vector<char> cut(particles.size(), 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, particles.size()), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      bool c = false;
      for (const auto& s : shifts)
        vol[i] += particleInBox(particles[i], s, box, c);
      cut[i] = c;
    }
  });
  PackingExact out;
  out.solid_volume_um3 = std::accumulate(vol.begin(), vol.end(), 0.0);  // fixed order
  out.particles_cut = static_cast<std::size_t>(std::count(cut.begin(), cut.end(), 1));
  out.packing_density = out.solid_volume_um3 / box.volume();
  return out;
}

PorosityResult porosityFields(const openvdb::FloatGrid& fraction, double h, const BoxUm& box,
                              int window) {
  if (window < 1) throw std::invalid_argument("porosity window must be at least one voxel");
  // Fine voxels that overlap the box, and their overlap weight per axis (separable).
  std::array<int, 3> i0{}, n{};
  std::array<std::vector<double>, 3> w;
  for (int k = 0; k < 3; ++k) {
    i0[k] = static_cast<int>(std::floor(box.lo[k] / h + 0.5));
    const int i1 = static_cast<int>(std::ceil(box.hi[k] / h - 0.5));
    n[k] = std::max(0, i1 - i0[k] + 1);
    w[k].resize(static_cast<std::size_t>(n[k]));
    for (int i = 0; i < n[k]; ++i) {
      const double c = (i0[k] + i) * h;
      w[k][static_cast<std::size_t>(i)] = overlap1(c - 0.5 * h, c + 0.5 * h, box.lo[k], box.hi[k]);
    }
  }
  const std::array<int, 3> nc{(n[0] + window - 1) / window, (n[1] + window - 1) / window,
                              (n[2] + window - 1) / window};
  std::vector<double> block_solid(static_cast<std::size_t>(nc[0]) * nc[1] * nc[2], 0.0);
  std::vector<double> z_solid(static_cast<std::size_t>(n[2]), 0.0);
  std::vector<double> x_solid(static_cast<std::size_t>(n[0]), 0.0);
  const double v1 = h * h * h;
  // Serial over leaves in tree order: the sums do not depend on the thread count.
  for (auto leaf = fraction.tree().cbeginLeaf(); leaf; ++leaf)
    for (auto it = leaf->cbeginValueOn(); it; ++it) {
      const auto ijk = it.getCoord();
      const int a = ijk.x() - i0[0], b = ijk.y() - i0[1], c = ijk.z() - i0[2];
      if (a < 0 || b < 0 || c < 0 || a >= n[0] || b >= n[1] || c >= n[2]) continue;
      const double s = static_cast<double>(*it) * w[0][static_cast<std::size_t>(a)] *
                       w[1][static_cast<std::size_t>(b)] * w[2][static_cast<std::size_t>(c)] * v1;
      z_solid[static_cast<std::size_t>(c)] += s;
      x_solid[static_cast<std::size_t>(a)] += s;
      block_solid[(static_cast<std::size_t>(c / window) * nc[1] + b / window) * nc[0] +
                  a / window] += s;
    }
  PorosityResult out;
  out.window_um = window * h;
  out.solid_x_um3 = x_solid;
  for (int a = 0; a < n[0]; ++a)
    out.x_lo_um.push_back(std::max(box.lo[0], (i0[0] + a - 0.5) * h));
  out.x_lo_um.push_back(box.hi[0]);
  for (double s : z_solid)
    out.solid_volume_um3 += s;
  out.packing_density = out.solid_volume_um3 / box.volume();
  const double area = (box.hi[0] - box.lo[0]) * (box.hi[1] - box.lo[1]);
  for (int c = 0; c < n[2]; ++c) {
    const double slab = area * h * w[2][static_cast<std::size_t>(c)];
    out.z_um.push_back((i0[2] + c) * h);
    out.porosity_z.push_back(1.0 - z_solid[static_cast<std::size_t>(c)] / slab);
  }
  // Coarse grid: voxel I covers fine voxels [i0 + I w, i0 + I w + w - 1]; its centre is
  // (i0 + I w + (w - 1) / 2) h.
  std::array<std::vector<double>, 3> wb;
  for (int k = 0; k < 3; ++k) {
    wb[k].assign(static_cast<std::size_t>(nc[k]), 0.0);
    for (int i = 0; i < n[k]; ++i)
      wb[k][static_cast<std::size_t>(i / window)] += w[k][static_cast<std::size_t>(i)];
  }
  out.porosity = openvdb::FloatGrid::create(1.0f);
  auto xf = openvdb::math::Transform::createLinearTransform(window * h);
  xf->postTranslate(openvdb::Vec3d((i0[0] + 0.5 * (window - 1)) * h,
                                   (i0[1] + 0.5 * (window - 1)) * h,
                                   (i0[2] + 0.5 * (window - 1)) * h));
  out.porosity->setTransform(xf);
  out.porosity->setName("porosity");
  out.porosity->setGridClass(openvdb::GRID_FOG_VOLUME);
  auto acc = out.porosity->getAccessor();
  for (int c = 0; c < nc[2]; ++c)
    for (int b = 0; b < nc[1]; ++b)
      for (int a = 0; a < nc[0]; ++a) {
        const double vol = wb[0][static_cast<std::size_t>(a)] * wb[1][static_cast<std::size_t>(b)] *
                           wb[2][static_cast<std::size_t>(c)] * v1;
        const double s = block_solid[(static_cast<std::size_t>(c) * nc[1] + b) * nc[0] + a];
        acc.setValueOn(openvdb::Coord(a, b, c), static_cast<float>(vol > 0 ? 1.0 - s / vol : 1.0));
      }
  return out;
}

PackingProfile packingProfileX(const PorosityResult& por, const BoxUm& box, double window_um) {
  if (!(window_um > 0.0)) throw std::invalid_argument("packing profile window must be positive");
  PackingProfile out;
  const std::size_t cols = por.solid_x_um3.size();
  if (cols == 0) return out;
  const double length = box.hi[0] - box.lo[0];
  const std::size_t windows =
      std::clamp<std::size_t>(static_cast<std::size_t>(std::lround(length / window_um)), 1, cols);
  const double section = (box.hi[1] - box.lo[1]) * (box.hi[2] - box.lo[2]);
  for (std::size_t k = 0; k < windows; ++k) {
    const std::size_t a0 = cols * k / windows, a1 = cols * (k + 1) / windows;
    double solid = 0.0;
    for (std::size_t a = a0; a < a1; ++a)
      solid += por.solid_x_um3[a];
    const double x0 = por.x_lo_um[a0], x1 = por.x_lo_um[a1];
    out.x0_um.push_back(x0);
    out.x1_um.push_back(x1);
    out.packing.push_back(x1 > x0 ? solid / (section * (x1 - x0)) : 0.0);
  }
  const auto [lo, hi] = std::minmax_element(out.packing.begin(), out.packing.end());
  out.min = *lo, out.max = *hi;
  double mean = 0.0, var = 0.0;
  for (double p : out.packing)
    mean += p / static_cast<double>(windows);
  for (double p : out.packing)
    var += (p - mean) * (p - mean) / static_cast<double>(windows);
  out.cv = mean > 0.0 ? std::sqrt(var) / mean : 0.0;
  out.median = quantile(out.packing, 0.5);
  if (windows >= 3 && out.min < 0.5 * out.median)
    out.thin = static_cast<int>(lo - out.packing.begin());
  return out;
}

HeightMap rayCastHeightMap(const openvdb::FloatGrid& sdf, const BoxUm& box, double spacing,
                           double floor_um) {
  if (!(spacing > 0.0)) throw std::invalid_argument("height map spacing must be positive");
  HeightMap m;
  m.nx = std::max(1, static_cast<int>(std::lround((box.hi[0] - box.lo[0]) / spacing)));
  m.ny = std::max(1, static_cast<int>(std::lround((box.hi[1] - box.lo[1]) / spacing)));
  const double dx = (box.hi[0] - box.lo[0]) / m.nx, dy = (box.hi[1] - box.lo[1]) / m.ny;
  m.dx = dx;
  m.dy = dy;
  m.x0 = box.lo[0] + 0.5 * dx;
  m.y0 = box.lo[1] + 0.5 * dy;
  m.z.assign(static_cast<std::size_t>(m.nx) * m.ny, floor_um);
  const openvdb::CoordBBox active = sdf.evalActiveVoxelBoundingBox();
  if (active.empty()) return m;
  const double h = sdf.voxelSize()[0];
  const double top = (active.max().z() + 2) * h;
  if (top <= floor_um) return m;
  using Intersector = openvdb::tools::LevelSetRayIntersector<openvdb::FloatGrid>;
  const Intersector proto(sdf);
  tbb::parallel_for(tbb::blocked_range<int>(0, m.ny), [&](const tbb::blocked_range<int>& r) {
    Intersector isect(proto);  // one per task: it holds tree accessors
    for (int j = r.begin(); j != r.end(); ++j)
      for (int i = 0; i < m.nx; ++i) {
        const double x = m.x0 + i * dx, y = m.y0 + j * dy;
        const openvdb::math::Ray<double> ray(openvdb::Vec3d(x, y, top), openvdb::Vec3d(0, 0, -1),
                                             0.0, top - floor_um);
        openvdb::Vec3d hit;
        if (isect.intersectsWS(ray, hit) && hit.z() > floor_um)
          m.z[static_cast<std::size_t>(j) * m.nx + i] = hit.z();
      }
  });
  return m;
}

std::vector<double> slabProfile(const HeightMap& map, double y0, double y1) {
  std::vector<double> p(static_cast<std::size_t>(map.nx), -1e300);
  bool any = false;
  for (int j = 0; j < map.ny; ++j) {
    const double y = map.y0 + j * map.dy;
    if (y < y0 || y > y1) continue;
    any = true;
    for (int i = 0; i < map.nx; ++i)
      p[static_cast<std::size_t>(i)] = std::max(p[static_cast<std::size_t>(i)], map.at(i, j));
  }
  if (!any) throw std::invalid_argument("the profile slab [y0, y1] holds no row of the height map");
  return p;
}

double roughness(const std::vector<double>& h) {
  if (h.size() < 2) return 0.0;
  const double mean = std::accumulate(h.begin(), h.end(), 0.0) / static_cast<double>(h.size());
  double s = 0.0;
  for (double v : h)
    s += (v - mean) * (v - mean);
  return std::sqrt(s / static_cast<double>(h.size() - 1));
}

std::array<double, 2> arealRoughness(const std::vector<double>& z) {
  if (z.empty()) return {0.0, 0.0};
  const double mean = std::accumulate(z.begin(), z.end(), 0.0) / static_cast<double>(z.size());
  double sa = 0.0, sq = 0.0;
  for (double v : z)
    sa += std::abs(v - mean), sq += (v - mean) * (v - mean);
  return {sa / static_cast<double>(z.size()), std::sqrt(sq / static_cast<double>(z.size()))};
}

Coordination coordinationNumber(const BodyStore& b, const ContactList& contacts) {
  // Every particle is in an unbounded box: Z = 2 C / N (2 C is exact in a double).
  const double inf = std::numeric_limits<double>::infinity();
  return coordinationNumberInBox(b, contacts, BoxUm{{-inf, -inf, -inf}, {inf, inf, inf}}, {}, {},
                                 {});
}

Coordination coordinationNumberInBox(const BodyStore& b, const ContactList& contacts,
                                     const BoxUm& box, const std::array<bool, 3>& periodic,
                                     const std::array<double, 3>& domain_lo,
                                     const std::array<double, 3>& domain_hi) {
  const std::size_t nb = b.size(), nf = b.fibreCount();
  auto particle = [&](std::size_t i) -> std::size_t {
    return b.kind[i] == BodyKind::kFibreNode && b.fibre[i] >= 0
               ? nb + static_cast<std::size_t>(b.fibre[i])
               : i;
  };
  // Centres (m): bodies as they are; fibres as the mean of their nodes, each taken by the
  // minimum image from the fibre's first node, wrapped back into the domain.
  std::vector<std::array<double, 3>> centre(nb + nf), first(nf);
  std::vector<int> nodes(nf, 0);
  std::vector<char> alive(nb + nf, 0);
  for (std::size_t i = 0; i < nb; ++i) {
    if (b.flags[i] & kBodyRemoved) continue;
    const std::size_t p = particle(i);
    alive[p] = 1;
    const std::array<double, 3> x{b.px[i], b.py[i], b.pz[i]};
    if (p < nb) {
      centre[p] = x;
      continue;
    }
    const std::size_t f = p - nb;
    if (nodes[f] == 0) first[f] = x, centre[p] = {0, 0, 0};
    for (int k = 0; k < 3; ++k) {
      double d = x[k] - first[f][k];
      const double L = domain_hi[k] - domain_lo[k];
      if (periodic[k] && L > 0) d -= L * std::nearbyint(d / L);
      centre[p][k] += first[f][k] + d;
    }
    ++nodes[f];
  }
  for (std::size_t f = 0; f < nf; ++f) {
    if (!nodes[f]) continue;
    for (int k = 0; k < 3; ++k) {
      double& c = centre[nb + f][k];
      c /= nodes[f];
      const double L = domain_hi[k] - domain_lo[k];
      if (periodic[k] && L > 0) c -= L * std::floor((c - domain_lo[k]) / L);
    }
  }
  std::vector<char> in(nb + nf, 0);
  Coordination out;
  for (std::size_t p = 0; p < nb + nf; ++p) {
    if (!alive[p]) continue;
    bool inside = true;
    for (int k = 0; k < 3; ++k) {
      const double c = centre[p][k] * kUm;
      inside = inside && c >= box.lo[k] && c < box.hi[k];
    }
    in[p] = inside;
    out.particles += inside;
  }
  std::size_t ends = 0;
  for (std::size_t c = 0; c < contacts.size(); ++c) {
    const auto a = static_cast<std::size_t>(contacts.body_a[c]);
    const auto d = static_cast<std::size_t>(contacts.body_b[c]);
    if (a >= nb || d >= nb)
      throw std::runtime_error("contact " + std::to_string(c) + " names body index " +
                               std::to_string(std::max(a, d)) + ", but the bed holds " +
                               std::to_string(nb) + " bodies");
    const std::size_t pa = particle(a), pd = particle(d);
    if (pa == pd || !alive[pa] || !alive[pd] || !(in[pa] || in[pd])) continue;
    ++out.contacts;
    ends += static_cast<std::size_t>(in[pa]) + static_cast<std::size_t>(in[pd]);
  }
  out.coordination_number =
      out.particles ? static_cast<double>(ends) / static_cast<double>(out.particles) : 0.0;
  return out;
}

std::vector<Void> findVoids(const openvdb::FloatGrid& sdf, double h, const BoxUm& box,
                            double r_void, double min_volume, double floor_um) {
  // Voxel centres inside the box.
  std::array<int, 3> i0{}, n{};
  for (int k = 0; k < 3; ++k) {
    i0[k] = static_cast<int>(std::ceil(box.lo[k] / h));
    const int i1 = static_cast<int>(std::floor(box.hi[k] / h));
    n[k] = std::max(0, i1 - i0[k] + 1);
  }
  const std::size_t total = static_cast<std::size_t>(n[0]) * n[1] * n[2];
  auto idx = [&](int a, int b, int c) {
    return (static_cast<std::size_t>(c) * n[1] + b) * n[0] + a;
  };
  std::vector<float> d(total);
  tbb::parallel_for(tbb::blocked_range<int>(0, n[2]), [&](const tbb::blocked_range<int>& r) {
    auto acc = sdf.getConstAccessor();
    for (int c = r.begin(); c != r.end(); ++c)
      for (int b = 0; b < n[1]; ++b)
        for (int a = 0; a < n[0]; ++a)
          d[idx(a, b, c)] =
              std::min(acc.getValue(openvdb::Coord(i0[0] + a, i0[1] + b, i0[2] + c)),
                       static_cast<float>(std::min(1e30, (i0[2] + c) * h - floor_um)));
  });
  // Core: centres at least r_void from the solid. Label the core by faces (BFS in index
  // order, so labels are deterministic).
  std::vector<std::int32_t> label(total, -1);
  std::vector<std::vector<std::size_t>> cores;
  for (std::size_t s = 0; s < total; ++s) {
    if (label[s] >= 0 || d[s] < r_void) continue;
    const auto id = static_cast<std::int32_t>(cores.size());
    cores.emplace_back();
    std::deque<std::size_t> q{s};
    label[s] = id;
    while (!q.empty()) {
      const std::size_t v = q.front();
      q.pop_front();
      cores.back().push_back(v);
      const int a = static_cast<int>(v % n[0]), b = static_cast<int>((v / n[0]) % n[1]),
                c = static_cast<int>(v / (static_cast<std::size_t>(n[0]) * n[1]));
      const int nbr[6][3] = {{a - 1, b, c}, {a + 1, b, c}, {a, b - 1, c},
                             {a, b + 1, c}, {a, b, c - 1}, {a, b, c + 1}};
      for (const auto& m : nbr) {
        if (m[0] < 0 || m[1] < 0 || m[2] < 0 || m[0] >= n[0] || m[1] >= n[1] || m[2] >= n[2])
          continue;
        const std::size_t u = idx(m[0], m[1], m[2]);
        if (label[u] < 0 && d[u] >= r_void) {
          label[u] = id;
          q.push_back(u);
        }
      }
    }
  }
  // Opening: every empty voxel within r_void of a core voxel joins that core's void
  // (cores in label order claim first). Stamping from the core's boundary voxels suffices:
  // a point within r_void of an inner core voxel is within r_void of the boundary voxel
  // where the segment between them leaves the core.
  const int rv = static_cast<int>(std::floor(r_void / h));
  std::vector<std::int32_t> owner(label);
  for (std::size_t id = 0; id < cores.size(); ++id)
    for (std::size_t v : cores[id]) {
      const int a = static_cast<int>(v % n[0]), b = static_cast<int>((v / n[0]) % n[1]),
                c = static_cast<int>(v / (static_cast<std::size_t>(n[0]) * n[1]));
      bool boundary = false;
      const int nbr[6][3] = {{a - 1, b, c}, {a + 1, b, c}, {a, b - 1, c},
                             {a, b + 1, c}, {a, b, c - 1}, {a, b, c + 1}};
      for (const auto& m : nbr)
        boundary = boundary || m[0] < 0 || m[1] < 0 || m[2] < 0 || m[0] >= n[0] || m[1] >= n[1] ||
                   m[2] >= n[2] || label[idx(m[0], m[1], m[2])] < 0;
      if (!boundary) continue;
      for (int z = std::max(0, c - rv); z <= std::min(n[2] - 1, c + rv); ++z)
        for (int y = std::max(0, b - rv); y <= std::min(n[1] - 1, b + rv); ++y)
          for (int x = std::max(0, a - rv); x <= std::min(n[0] - 1, a + rv); ++x) {
            const double r2 = h * h * ((x - a) * (x - a) + (y - b) * (y - b) + (z - c) * (z - c));
            if (r2 > r_void * r_void) continue;
            const std::size_t u = idx(x, y, z);
            if (owner[u] < 0 && d[u] > 0.0f) owner[u] = static_cast<std::int32_t>(id);
          }
    }
  std::vector<Void> voids(cores.size());
  std::vector<std::size_t> count(cores.size(), 0);
  for (auto& v : voids)
    v.lo = {1e300, 1e300, 1e300}, v.hi = {-1e300, -1e300, -1e300};
  for (int c = 0; c < n[2]; ++c)
    for (int b = 0; b < n[1]; ++b)
      for (int a = 0; a < n[0]; ++a) {
        const std::int32_t o = owner[idx(a, b, c)];
        if (o < 0) continue;
        Void& v = voids[static_cast<std::size_t>(o)];
        const std::array<double, 3> x{(i0[0] + a) * h, (i0[1] + b) * h, (i0[2] + c) * h};
        ++count[static_cast<std::size_t>(o)];
        for (int k = 0; k < 3; ++k) {
          v.centroid[k] += x[k];
          v.lo[k] = std::min(v.lo[k], x[k] - 0.5 * h);
          v.hi[k] = std::max(v.hi[k], x[k] + 0.5 * h);
        }
        v.touches_top = v.touches_top || c == n[2] - 1;
        v.touches_bottom = v.touches_bottom || c == 0;
      }
  std::vector<Void> out;
  for (std::size_t id = 0; id < voids.size(); ++id) {
    Void v = voids[id];
    v.volume_um3 = static_cast<double>(count[id]) * h * h * h;
    if (v.volume_um3 < min_volume || count[id] == 0) continue;
    for (int k = 0; k < 3; ++k) {
      v.centroid[k] /= static_cast<double>(count[id]);
      v.lo[k] = std::max(v.lo[k], box.lo[k]);
      v.hi[k] = std::min(v.hi[k], box.hi[k]);
    }
    out.push_back(v);
  }
  return out;
}

FibreOrientation fibreOrientation(const BodyStore& b, const PeriodicFrame& frame,
                                  const BoxUm& box) {
  FibreOrientation out;
  double wsum = 0.0;
  for (const auto& p : bedPrimitives(b, frame)) {
    if (p.fibre < 0) continue;
    const auto& mid = p.prims[p.prims.size() / 2].a;
    bool in = true;
    for (int k = 0; k < 3; ++k)
      in = in && mid[k] >= box.lo[k] && mid[k] <= box.hi[k];
    if (!in) continue;
    for (const auto& q : p.prims) {
      const double u[3] = {q.b[0] - q.a[0], q.b[1] - q.a[1], q.b[2] - q.a[2]};
      const double l = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
      if (!(l > 0.0)) continue;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
          out.tensor[static_cast<std::size_t>(3 * r + c)] += u[r] * u[c] / l;
      wsum += l;
    }
    const auto& a = p.prims.front().a;
    const auto& e = p.prims.back().b;
    const double t[3] = {e[0] - a[0], e[1] - a[1], e[2] - a[2]};
    const double tl = std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
    if (tl > 0.0)
      out.angle_to_x_deg.push_back(std::acos(std::min(1.0, std::abs(t[0]) / tl)) * 180.0 / kPi);
    ++out.fibres;
  }
  if (wsum > 0.0)
    for (auto& v : out.tensor)
      v /= wsum;
  return out;
}

}  // namespace powderbed::vdb
