#include "shape_library.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "powderbed/mass_properties.hpp"

namespace powderbed {
namespace {

using V3 = Eigen::Vector3d;
V3 toV(const std::array<double, 3>& a) {
  return {a[0], a[1], a[2]};
}

bool encloses(const std::vector<ClumpMember>& m, const V3& c, double R) {
  for (const auto& s : m)
    if ((toV(s.offset) - c).norm() + s.radius > R * (1 + 1e-12) + 1e-15) return false;
  return true;
}

// Balls of `m` indexed by `idx`, all touching the enclosing sphere from inside, centre in
// the affine hull of their centres. Appends candidate (centre, R) pairs.
void supportCandidates(const std::vector<ClumpMember>& m, const std::vector<int>& idx,
                       std::vector<std::pair<V3, double>>& out) {
  const int k = static_cast<int>(idx.size());
  const V3 c1 = toV(m[idx[0]].offset);
  const double r1 = m[idx[0]].radius;
  if (k == 1) {
    out.emplace_back(c1, r1);
    return;
  }
  Eigen::MatrixXd U(3, k - 1);
  Eigen::VectorXd b0(k - 1), b1(k - 1);
  for (int j = 1; j < k; ++j) {
    const V3 u = toV(m[idx[j]].offset) - c1;
    const double rj = m[idx[j]].radius;
    U.col(j - 1) = u;
    b0(j - 1) = 0.5 * (u.squaredNorm() - rj * rj + r1 * r1);
    b1(j - 1) = rj - r1;
  }
  const Eigen::MatrixXd G = U.transpose() * U;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(G);
  if (lu.rank() < k - 1) return;  // degenerate: covered by smaller subsets
  const Eigen::VectorXd A = lu.solve(b0), B = lu.solve(b1);
  const V3 X0 = U * A, X1 = U * B;
  // |X0 + R X1|^2 = (R - r1)^2
  const double qa = X1.squaredNorm() - 1.0, qb = 2.0 * (X0.dot(X1) + r1),
               qc = X0.squaredNorm() - r1 * r1;
  std::vector<double> roots;
  if (std::abs(qa) < 1e-14) {
    if (std::abs(qb) > 1e-300) roots.push_back(-qc / qb);
  } else {
    const double disc = qb * qb - 4 * qa * qc;
    if (disc >= 0) {
      roots.push_back((-qb + std::sqrt(disc)) / (2 * qa));
      roots.push_back((-qb - std::sqrt(disc)) / (2 * qa));
    }
  }
  double rmax = 0;
  for (int i : idx)
    rmax = std::max(rmax, m[i].radius);
  for (double R : roots)
    if (R >= rmax * (1 - 1e-12)) out.emplace_back(c1 + X0 + R * X1, R);
}

std::string trim(std::string s) {
  s.erase(0, s.find_first_not_of(" \t\r"));
  s.erase(s.find_last_not_of(" \t\r") + 1);
  return s;
}

}  // namespace

Ball minimalEnclosingBall(const std::vector<ClumpMember>& m) {
  if (m.empty()) throw std::invalid_argument("no members to enclose");
  const int n = static_cast<int>(m.size());
  double bestR = std::numeric_limits<double>::infinity();
  V3 best = V3::Zero();
  std::vector<std::pair<V3, double>> cand;
  std::vector<int> idx;
  // Enumerate subsets of size 1..4 (n is small for a shape template).
  for (int a = 0; a < n; ++a) {
    for (int size = 1; size <= std::min(4, n); ++size) {
      std::vector<int> rest(size - 1);
      // combinations of size-1 indices above a
      std::function<void(int, int)> rec = [&](int start, int depth) {
        if (depth == size - 1) {
          idx.assign(1, a);
          idx.insert(idx.end(), rest.begin(), rest.end());
          cand.clear();
          supportCandidates(m, idx, cand);
          for (const auto& [c, R] : cand)
            if (R < bestR && encloses(m, c, R)) bestR = R, best = c;
          return;
        }
        for (int i = start; i < n; ++i) {
          rest[depth] = i;
          rec(i + 1, depth + 1);
        }
      };
      rec(a + 1, 0);
    }
  }
  if (!std::isfinite(bestR)) throw std::runtime_error("enclosing sphere not found");
  return {{best.x(), best.y(), best.z()}, bestR};
}

ShapeTemplate makeShapeTemplate(std::string name, std::string source,
                                std::vector<ClumpMember> members, int resolution) {
  if (members.empty())
    throw std::invalid_argument(source + ": a shape template needs at least one member");
  for (std::size_t i = 0; i < members.size(); ++i)
    if (!(members[i].radius > 0) || !std::isfinite(members[i].radius))
      throw std::invalid_argument(source + ": member " + std::to_string(i + 1) +
                                  " has a radius that is not positive");
  const Ball b = minimalEnclosingBall(members);
  const double scale = 1.0 / (2.0 * b.radius);
  ShapeTemplate t;
  t.name = std::move(name);
  t.source = std::move(source);
  t.min_member_radius = std::numeric_limits<double>::infinity();
  for (auto& m : members) {
    for (int k = 0; k < 3; ++k)
      m.offset[k] = (m.offset[k] - b.centre[k]) * scale;
    m.radius *= scale;
    t.min_member_radius = std::min(t.min_member_radius, m.radius);
  }
  t.members = members;
  const ClumpMassProperties p = clumpMassProperties(members, 1.0, resolution);
  t.volume = p.volume;
  t.centre_of_mass = p.centre_of_mass;
  t.principal_inertia = p.principal_inertia;
  t.orientation = p.orientation;
  t.principal_members = p.principal_members;
  return t;
}

std::vector<ClumpMember> readShapeMembers(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw std::invalid_argument(file.string() + ": cannot open the shape file");
  std::string line;
  int lineno = 0;
  bool header = false;
  std::vector<ClumpMember> members;
  while (std::getline(in, line)) {
    ++lineno;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    if (trim(line).empty()) continue;
    std::vector<std::string> cols;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ','))
      cols.push_back(trim(c));
    const std::string where = file.string() + ":" + std::to_string(lineno);
    if (!header) {
      if (cols != std::vector<std::string>{"x", "y", "z", "r"})
        throw std::invalid_argument(where + ": the header must be 'x, y, z, r'");
      header = true;
      continue;
    }
    if (cols.size() != 4)
      throw std::invalid_argument(where + ": expected 4 columns (x, y, z, r), found " +
                                  std::to_string(cols.size()));
    double v[4];
    for (int k = 0; k < 4; ++k) {
      std::size_t used = 0;
      try {
        v[k] = std::stod(cols[k], &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != cols[k].size() || !std::isfinite(v[k]))
        throw std::invalid_argument(where + ": '" + cols[k] + "' is not a number");
    }
    if (v[3] <= 0)
      throw std::invalid_argument(where + ": member radius " + cols[3] + " is not positive");
    members.push_back({{v[0], v[1], v[2]}, v[3]});
  }
  if (!header) throw std::invalid_argument(file.string() + ": the header 'x, y, z, r' is missing");
  if (members.empty())
    throw std::invalid_argument(file.string() + ": the shape file holds no members");
  return members;
}

ShapeTemplate loadShapeFile(const std::filesystem::path& file, int resolution) {
  return makeShapeTemplate(file.stem().string(), file.string(), readShapeMembers(file), resolution);
}

std::vector<ShapeTemplate> loadShapeLibrary(const std::filesystem::path& dir, int resolution) {
  std::vector<std::filesystem::path> files;
  if (!std::filesystem::is_directory(dir))
    throw std::invalid_argument(dir.string() + ": shape library folder not found");
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".csv") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw std::invalid_argument(dir.string() + ": no shape files (*.csv)");
  std::vector<ShapeTemplate> out;
  for (const auto& f : files)
    out.push_back(loadShapeFile(f, resolution));
  return out;
}

double superquadricVolume(const SuperquadricSpec& s) {
  const double n = s.exponent;
  return 8.0 * s.semi_axes[0] * s.semi_axes[1] * s.semi_axes[2] *
         std::pow(std::tgamma(1 + 1 / n), 3) / std::tgamma(1 + 3 / n);
}

namespace {

// 1-D squared distance transform (Felzenszwalb and Huttenlocher 2012), f in voxel units.
void dt1d(const std::vector<double>& f, std::vector<double>& d, std::vector<int>& v,
          std::vector<double>& z) {
  const int n = static_cast<int>(f.size());
  const double inf = std::numeric_limits<double>::infinity();
  int k = 0;
  v[0] = 0;
  z[0] = -inf;
  z[1] = inf;
  for (int q = 1; q < n; ++q) {
    if (f[q] == inf) continue;
    while (true) {
      if (f[v[k]] == inf) {  // only possible when k == 0 and the first entry was inf
        v[k] = q;
        break;
      }
      const double s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2.0 * q - 2.0 * v[k]);
      if (s <= z[k]) {
        if (k == 0) {
          v[0] = q;
          break;
        }
        --k;
        continue;
      }
      ++k;
      v[k] = q;
      z[k] = s;
      z[k + 1] = inf;
      break;
    }
  }
  k = 0;
  for (int q = 0; q < n; ++q) {
    while (z[k + 1] < q)
      ++k;
    const double dq = q - v[k];
    d[q] = f[v[k]] == inf ? inf : dq * dq + f[v[k]];
  }
}

}  // namespace

SphereFillResult sphereFill(const std::string& name, const SuperquadricSpec& s) {
  for (double a : s.semi_axes)
    if (!(a > 0)) throw std::invalid_argument("superquadric semi-axes must be > 0");
  if (!(s.exponent >= 1.0)) throw std::invalid_argument("superquadric exponent must be >= 1");
  if (s.spheres < 1 || s.spheres > 64)
    throw std::invalid_argument("a sphere filling takes 1 to 64 spheres");
  if (s.resolution < 16 || s.resolution > 256)
    throw std::invalid_argument("sphere-filling resolution must lie in 16..256");
  const double amax = std::max({s.semi_axes[0], s.semi_axes[1], s.semi_axes[2]});
  const double h = 2.0 * amax / s.resolution;
  std::array<int, 3> n;
  for (int k = 0; k < 3; ++k)
    n[k] = 2 * static_cast<int>(std::ceil(s.semi_axes[k] / h)) + 8;  // outside layers
  auto centre = [&](int i, int k) { return (i + 0.5 - 0.5 * n[k]) * h; };
  auto inside = [&](double x, double y, double z) {
    return std::pow(std::abs(x / s.semi_axes[0]), s.exponent) +
               std::pow(std::abs(y / s.semi_axes[1]), s.exponent) +
               std::pow(std::abs(z / s.semi_axes[2]), s.exponent) <=
           1.0;
  };
  const std::size_t total = static_cast<std::size_t>(n[0]) * n[1] * n[2];
  auto at = [&](int i, int j, int k) {
    return (static_cast<std::size_t>(k) * n[1] + j) * n[0] + i;
  };
  std::vector<char> solid(total);
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i)
        solid[at(i, j, k)] = inside(centre(i, 0), centre(j, 1), centre(k, 2));
  // Squared distance (voxels) from each solid voxel to the nearest outside voxel.
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> edt(total);
  for (std::size_t q = 0; q < total; ++q)
    edt[q] = solid[q] ? inf : 0.0;
  const int nmax = std::max({n[0], n[1], n[2]});
  std::vector<double> f(nmax), d(nmax), z(nmax + 1);
  std::vector<int> v(nmax);
  for (int axis = 0; axis < 3; ++axis) {
    const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
    f.resize(n[axis]);
    d.resize(n[axis]);
    for (int p = 0; p < n[a1]; ++p)
      for (int r = 0; r < n[a2]; ++r) {
        std::array<int, 3> ijk{};
        ijk[a1] = p;
        ijk[a2] = r;
        for (int q = 0; q < n[axis]; ++q) {
          ijk[axis] = q;
          f[q] = edt[at(ijk[0], ijk[1], ijk[2])];
        }
        dt1d(f, d, v, z);
        for (int q = 0; q < n[axis]; ++q) {
          ijk[axis] = q;
          edt[at(ijk[0], ijk[1], ijk[2])] = d[q];
        }
      }
  }
  // Candidate centres: local maxima of the distance (the medial axis).
  struct Cand {
    int i, j, k;
    double r;  // inscribed radius (distance to the surface)
  };
  std::vector<Cand> cand;
  std::size_t solid_count = 0;
  for (int k = 1; k + 1 < n[2]; ++k)
    for (int j = 1; j + 1 < n[1]; ++j)
      for (int i = 1; i + 1 < n[0]; ++i) {
        const double e = edt[at(i, j, k)];
        if (e <= 0) continue;
        ++solid_count;
        // Ridge of the distance field along some axis: the medial surface.
        const double ex0 = edt[at(i - 1, j, k)], ex1 = edt[at(i + 1, j, k)];
        const double ey0 = edt[at(i, j - 1, k)], ey1 = edt[at(i, j + 1, k)];
        const double ez0 = edt[at(i, j, k - 1)], ez1 = edt[at(i, j, k + 1)];
        const bool ridge =
            (e >= ex0 && e >= ex1) || (e >= ey0 && e >= ey1) || (e >= ez0 && e >= ez1);
        // Every other voxel along each axis is enough to place a centre to within h.
        if (ridge && (i % 2 == 0) && (j % 2 == 0) && (k % 2 == 0))
          cand.push_back({i, j, k, (std::sqrt(e) - 0.5) * h});
      }
  std::vector<char> covered(total, 0);
  std::vector<ClumpMember> members;
  auto ballVoxels = [&](const Cand& q, auto&& visit) {
    const int rr = static_cast<int>(std::ceil(q.r / h));
    for (int k = std::max(0, q.k - rr); k <= std::min(n[2] - 1, q.k + rr); ++k)
      for (int j = std::max(0, q.j - rr); j <= std::min(n[1] - 1, q.j + rr); ++j)
        for (int i = std::max(0, q.i - rr); i <= std::min(n[0] - 1, q.i + rr); ++i) {
          const double dx = (i - q.i) * h, dy = (j - q.j) * h, dz = (k - q.k) * h;
          if (dx * dx + dy * dy + dz * dz <= q.r * q.r) visit(at(i, j, k));
        }
  };
  auto gainOf = [&](const Cand& q) {
    std::size_t g = 0;
    ballVoxels(q, [&](std::size_t id) { g += solid[id] && !covered[id]; });
    return g;
  };
  // Lazy greedy: a candidate's gain only falls as coverage grows, so a stale gain is an
  // upper bound; recompute the best stale one until it stays on top.
  std::vector<std::pair<std::size_t, int>> heap;  // (stale gain, candidate)
  for (int c = 0; c < static_cast<int>(cand.size()); ++c)
    heap.emplace_back(gainOf(cand[c]), c);
  std::make_heap(heap.begin(), heap.end());
  for (int step = 0; step < s.spheres && !heap.empty(); ++step) {
    while (true) {
      std::pop_heap(heap.begin(), heap.end());
      auto top = heap.back();
      heap.pop_back();
      top.first = gainOf(cand[top.second]);
      if (heap.empty() || top.first >= heap.front().first) {
        if (top.first == 0) {
          heap.clear();
          break;
        }
        const Cand& q = cand[top.second];
        ballVoxels(q, [&](std::size_t id) { covered[id] = 1; });
        members.push_back({{centre(q.i, 0), centre(q.j, 1), centre(q.k, 2)}, q.r});
        break;
      }
      heap.push_back(top);
      std::push_heap(heap.begin(), heap.end());
    }
  }
  if (members.empty()) throw std::runtime_error("sphere filling placed no sphere");
  SphereFillResult out;
  std::size_t cov = 0;
  for (std::size_t q = 0; q < total; ++q)
    cov += solid[q] && covered[q];
  out.coverage = static_cast<double>(cov) / static_cast<double>(solid_count);
  out.solid_volume = superquadricVolume(s);
  // Common radius offset so the union has the solid's volume.
  auto unionVolume = [&](double delta, int res) {
    std::vector<ClumpMember> m = members;
    for (auto& x : m)
      x.radius += delta;
    return clumpMassProperties(m, 1.0, res).volume;
  };
  double rmin = 1e300;
  for (const auto& m : members)
    rmin = std::min(rmin, m.radius);
  double lo = -0.5 * rmin, hi = 0.5 * amax;
  while (unionVolume(hi, 64) < out.solid_volume)
    hi *= 2;
  for (int it = 0; it < 24; ++it) {
    const double mid = 0.5 * (lo + hi);
    (unionVolume(mid, 64) < out.solid_volume ? lo : hi) = mid;
  }
  const double delta = 0.5 * (lo + hi);
  for (auto& m : members)
    m.radius += delta;
  out.clump_volume = unionVolume(0.0, 128);
  out.volume_error = (out.clump_volume - out.solid_volume) / out.solid_volume;
  // Shape error on the filling grid: solid voxels outside the clump plus clump voxels
  // outside the solid.
  std::size_t diff = 0;
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const double x = centre(i, 0), y = centre(j, 1), zc = centre(k, 2);
        bool in_clump = false;
        for (const auto& m : members) {
          const double dx = x - m.offset[0], dy = y - m.offset[1], dz = zc - m.offset[2];
          if (dx * dx + dy * dy + dz * dz <= m.radius * m.radius) {
            in_clump = true;
            break;
          }
        }
        diff += in_clump != static_cast<bool>(solid[at(i, j, k)]);
      }
  out.shape_error = static_cast<double>(diff) * h * h * h / out.solid_volume;
  std::ostringstream src;
  src << "superquadric a=" << s.semi_axes[0] << " b=" << s.semi_axes[1] << " c=" << s.semi_axes[2]
      << " n=" << s.exponent << ", " << members.size() << " spheres";
  out.shape = makeShapeTemplate(name, src.str(), members);
  return out;
}

}  // namespace powderbed
