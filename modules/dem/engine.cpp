// The DEM engine: velocity Verlet over a structure-of-arrays body store, contact
// spheres ("elements": spheres, clump members, fibre nodes) found by a multi-level cell
// grid into a Verlet list with a skin, Hertz-Mindlin-DMT contact forces per pair, and
// an ordered per-body gather so that any thread count gives bit-identical results.
#include "dem/engine.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <limits>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include "dem/fibre_bond.hpp"
#include "dem/hertz_mindlin.hpp"
#include "dem/rigid_rotation.hpp"
#include "dem/thread_team.hpp"
#include "dem/wall_geometry.hpp"
#include "powderbed/geometry.hpp"

namespace powderbed::dem {

double stableTimeStep(const BodyStore& b, const MaterialTable& mats) {
  double dt = std::numeric_limits<double>::infinity();
  auto consider = [&](double r, std::int32_t m) {
    const Material& mat = mats[m];
    dt = std::min(dt, 0.3 * r * std::sqrt(mat.density / mat.youngs_modulus));  // Eq. (15)
  };
  for (std::size_t i = 0; i < b.size(); ++i) {
    if (b.kind[i] == BodyKind::kClump) {
      for (int k = b.member_first[i]; k < b.member_first[i] + b.member_count[i]; ++k)
        consider(b.member_r[k], b.material[i]);
    } else {
      consider(b.radius[i], b.material[i]);
    }
  }
  for (std::size_t f = 0; f < b.fibreCount(); ++f) {
    const Material& mat = mats[b.fibre_material[f]];
    // 0.25 x Eq. (16), with d the fibre diameter.
    dt = std::min(
        dt, 0.25 * 0.8165 * 2.0 * b.fibre_radius[f] * std::sqrt(mat.density / mat.youngs_modulus));
    for (int k = b.fibre_first_bond[f]; k < b.fibre_first_bond[f] + b.fibre_bond_count[f]; ++k)
      dt = std::min(dt, 0.25 * b.bond_rest_length[k] * std::sqrt(mat.density / mat.youngs_modulus));
  }
  return dt;
}

namespace {

inline std::uint64_t elementKey(std::int64_t body_id, int member) {
  return (static_cast<std::uint64_t>(body_id) << 16) | static_cast<std::uint64_t>(member);
}

struct PairKey {
  std::uint64_t a, b;
  bool operator<(const PairKey& o) const { return a < o.a || (a == o.a && b < o.b); }
  bool operator==(const PairKey& o) const { return a == o.a && b == o.b; }
};

}  // namespace

struct Engine::Impl {
  BodyStore b;
  MaterialTable mats;
  EngineSettings s;
  double dt = 0.0, time = 0.0, skin = 0.0;
  long long steps = 0, rebuilds = 0;
  int threads = 1;        // the team now: settings.threads, or fewer (see team)
  bool parallel = false;  // threads > 1 and enough bodies to pay for a parallel region
  ThreadTeam team{1};     // fewer threads while another process competes for the cores
  std::array<double, 3> box_len{};

  // Per body work arrays.
  // Force and torque sums, one 48-byte record per body: the pair loop adds to two bodies
  // at random, one cache line each instead of six.
  struct Acc {
    double fx, fy, fz, tx, ty, tz;
  };
  std::vector<Acc> acc;
  std::vector<double> efx, efy, efz;
  std::vector<double> etx, ety, etz;  // external torques
  std::vector<double> lx, ly, lz;     // clumps: world angular momentum

  // Elements (contact spheres), contiguous per body.
  std::vector<std::int32_t> e_body, e_member, e_level;
  std::vector<double> e_ox, e_oy, e_oz, e_r;  // body-frame offset, radius
  std::vector<double> ex, ey, ez;             // world position
  std::vector<double> ex0, ey0, ez0;          // at the last rebuild
  // What the pair loop reads of both elements, in one 128-byte record each: position,
  // radius, the body's velocity and spin, and the element's offset from the body's centre
  // of mass. Two cache lines per element instead of one per field.
  struct alignas(64) ElementState {
    double x, y, z, r;
    double vx, vy, vz, pad0;
    double wx, wy, wz, pad1;
    double ox, oy, oz, pad2;
  };
  std::vector<ElementState> es;
  std::vector<std::uint64_t> e_key;
  std::vector<std::int32_t> body_e_first, body_e_count;

  // Verlet pairs. One record per pair (what the pair loop reads and its history) and one
  // per pair for its result (what the gather reads, at random): each fits one or two
  // cache lines, where a field per array would cost a line per field.
  struct alignas(64) Pair {
    std::int32_t a, b;
    std::uint8_t touch;
    std::int8_t ix, iy, iz;  // periodic image of b: add (ix Lx, iy Ly, iz Lz) to its position
    std::uint8_t shared_a, shared_b;  // that side's body is shared between thread blocks
    double r_eff, m_eff;
    const MaterialPair* mp;
    double ux, uy, uz;  // tangential history
  };
  struct PairForce {
    double f[3];   // on a
    double ta[3];  // torque on a's body
    double tb[3];  // torque on b's body
    std::uint64_t touch;
  };
  std::vector<Pair> pairs;
  std::array<double, 3> shift(const Pair& P) const {
    return {P.ix * box_len[0], P.iy * box_len[1], P.iz * box_len[2]};
  }
  std::vector<PairForce> pforce;              // with threads: pairs with a shared body
  std::vector<std::array<double, 3>> pair_f;  // every pair's force, for snapshots
  bool record_pair_forces = true;             // on for the last step of each step(n) call
  // Body -> its pair refs (2 p for side a, 2 p + 1 for side b), in pair order: every body
  // sums its contacts in pair order, on one thread or many.
  std::vector<std::int32_t> bp_first, bp_ref;
  // With threads, the pair list is cut into one block per thread. A body all of whose
  // pairs lie in one block is that block's thread's alone, and it adds its forces there
  // directly, in pair order. A body with pairs in several blocks ("shared") gets them
  // through pforce, summed afterwards in pair order. Either way every body sums its pairs
  // in pair order, so one thread and many give the same bits.
  std::vector<std::int32_t> shared_bodies;
  // Block t is pairs [block_start[t], block_start[t + 1]). The cut balances estimated
  // work (a touching pair costs about four times a pair that only checks its distance);
  // where it falls never changes the results, only who computes what.
  std::vector<std::size_t> block_start;
  std::size_t blockStart(std::size_t, int t) const {
    return block_start[static_cast<std::size_t>(t)];
  }

  // Walls.
  struct WallState {
    WallSpec spec;
    std::array<double, 4> q{1, 0, 0, 0};  // orientation of the wall frame
    std::array<double, 3> force{}, torque{};
  };
  std::vector<WallFrame> wall_frames;  // world-frame geometry, refreshed every step
  std::vector<WallState> walls;
  std::vector<double> w_ux, w_uy, w_uz;  // per (element, wall) tangential history
  std::vector<double> w_f, w_t;          // per (element, wall) force, torque on the wall (x3)
  std::vector<std::uint8_t> w_touch;     // per (element, wall): touched at the last step

  // Neighbour grid levels.
  struct Level {
    double rmax = 0.0;
    std::array<double, 3> lo{}, cell{};
    std::array<int, 3> n{};
    std::vector<std::int32_t> start, items;
  };
  std::vector<Level> levels;
  std::vector<double> wx_, wy_, wz_;  // wrapped element positions at rebuild
  std::vector<int> nx_, ny_, nz_;     // image counts of elements at rebuild
  std::vector<std::vector<std::int32_t>> thread_pairs;

  BodyStore last_good;
  long long last_good_step = 0;
  double max_initial_overlap = 0.0;

  // ---------------------------------------------------------------------------
  // Runs f(i) for i in [0, n), on the engine's threads when there is enough work. Each
  // index writes only its own outputs, so the result is the same either way.
  template <class F>
  void forEach(std::size_t n, F&& f) const {
    if (parallel) {
      // Plain static halves: each thread then works on the same bodies, elements and
      // pairs in every loop of a step, and they stay in its core's cache. (Interleaved
      // or dynamic chunks measured 20-30 % slower on the benchmark bed.)
#pragma omp parallel for schedule(static) num_threads(threads)
      for (std::size_t i = 0; i < n; ++i)
        f(i);
    } else {
      for (std::size_t i = 0; i < n; ++i)
        f(i);
    }
  }

  void buildElements() {
    e_body.clear(), e_member.clear(), e_ox.clear(), e_oy.clear(), e_oz.clear(), e_r.clear();
    e_key.clear();
    body_e_first.assign(b.size(), 0);
    body_e_count.assign(b.size(), 0);
    for (std::size_t i = 0; i < b.size(); ++i) {
      body_e_first[i] = static_cast<std::int32_t>(e_body.size());
      if (b.kind[i] == BodyKind::kClump) {
        for (int k = 0; k < b.member_count[i]; ++k) {
          const int m = b.member_first[i] + k;
          e_body.push_back(static_cast<std::int32_t>(i));
          e_member.push_back(k);
          e_ox.push_back(b.member_ox[m]);
          e_oy.push_back(b.member_oy[m]);
          e_oz.push_back(b.member_oz[m]);
          e_r.push_back(b.member_r[m]);
          e_key.push_back(elementKey(b.id[i], k));
        }
      } else {
        e_body.push_back(static_cast<std::int32_t>(i));
        e_member.push_back(0);
        e_ox.push_back(0), e_oy.push_back(0), e_oz.push_back(0);
        e_r.push_back(b.radius[i]);
        e_key.push_back(elementKey(b.id[i], 0));
      }
      body_e_count[i] = static_cast<std::int32_t>(e_body.size()) - body_e_first[i];
    }
    const std::size_t ne = e_body.size();
    for (auto* v : {&ex, &ey, &ez, &ex0, &ey0, &ez0})
      v->assign(ne, 0.0);
    e_level.assign(ne, 0);
    // A fibre node with bonds meets particles through its segments (Eqs. 10-11); it
    // stays an element for the walls only.
    e_skip.assign(ne, 0);
    for (std::size_t e = 0; e < ne; ++e) {
      const std::int32_t i = e_body[e];
      if (b.kind[i] == BodyKind::kFibreNode && b.fibre[i] >= 0 &&
          b.fibre_bond_count[b.fibre[i]] > 0)
        e_skip[e] = 1;
    }
  }
  std::vector<std::uint8_t> e_skip;

  void updateElementPositions() {
    const std::size_t ne = e_body.size();
    const double *px = b.px.data(), *py = b.py.data(), *pz = b.pz.data();
    es.resize(ne);
    forEach(ne, [&](std::size_t e) {
      const std::int32_t i = e_body[e];
      double w[3] = {0, 0, 0};
      if (b.kind[i] == BodyKind::kClump) {
        const double q[4] = {b.qw[i], b.qx[i], b.qy[i], b.qz[i]};
        const double o[3] = {e_ox[e], e_oy[e], e_oz[e]};
        toWorld(q, o, w);
      }
      ex[e] = px[i] + w[0], ey[e] = py[i] + w[1], ez[e] = pz[i] + w[2];
      ElementState& st = es[e];
      st.x = ex[e], st.y = ey[e], st.z = ez[e], st.r = e_r[e];
      st.vx = b.vx[i], st.vy = b.vy[i], st.vz = b.vz[i];
      st.wx = b.wx[i], st.wy = b.wy[i], st.wz = b.wz[i];
      st.ox = w[0], st.oy = w[1], st.oz = w[2];
    });
  }

  double wrap(double x, int axis, int& image) const {
    const double lo = s.periodic_lo[axis], L = box_len[axis];
    const double k = std::floor((x - lo) / L);
    image = static_cast<int>(k);
    double w = x - k * L;
    if (w >= lo + L) w -= L, ++image;  // round-off at the upper edge
    return w;
  }

  // Spatially re-sorts bodies by the cell of their centre, so that neighbours are near
  // in memory. History survives: it is keyed by body id and member.
  void sortBodies() {
    const std::size_t n = b.size();
    if (n < 2) return;
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    for (std::size_t i = 0; i < n; ++i) {
      const double p[3] = {b.px[i], b.py[i], b.pz[i]};
      for (int k = 0; k < 3; ++k)
        lo[k] = std::min(lo[k], p[k]), hi[k] = std::max(hi[k], p[k]);
    }
    const double cell = std::max(levels.empty() ? 1e-3 : levels.back().cell[0], 1e-12);
    // Row-major cell keys (z, then y, then x). Measured against a Morton order on the
    // benchmark bed, this was 15 % faster on one thread and 2.5x on two.
    std::vector<std::uint64_t> key(n);
    for (std::size_t i = 0; i < n; ++i) {
      const auto cx = static_cast<std::uint64_t>((b.px[i] - lo[0]) / cell);
      const auto cy = static_cast<std::uint64_t>((b.py[i] - lo[1]) / cell);
      const auto cz = static_cast<std::uint64_t>((b.pz[i] - lo[2]) / cell);
      key[i] = (std::min<std::uint64_t>(cz, 0x1fffff) << 42) |
               (std::min<std::uint64_t>(cy, 0x1fffff) << 21) |
               std::min<std::uint64_t>(cx, 0x1fffff);
    }
    std::vector<std::int32_t> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](std::int32_t x, std::int32_t y) { return key[x] < key[y]; });
    bool identity = true;
    for (std::size_t i = 0; i < n && identity; ++i)
      identity = order[i] == static_cast<std::int32_t>(i);
    if (identity) return;
    // Element-keyed wall history, to be restored after the elements are rebuilt.
    const std::size_t nw = walls.size();
    std::vector<std::pair<std::uint64_t, std::size_t>> old_keys(e_key.size());
    for (std::size_t e = 0; e < e_key.size(); ++e)
      old_keys[e] = {e_key[e], e};
    std::sort(old_keys.begin(), old_keys.end());
    const auto ux = w_ux, uy = w_uy, uz = w_uz;
    b.permute(order);
    auto apply = [&](std::vector<double>& v) {
      const auto tmp = v;
      for (std::size_t i = 0; i < n; ++i)
        v[i] = tmp[order[i]];
    };
    for (auto* v : {&efx, &efy, &efz, &etx, &ety, &etz, &lx, &ly, &lz})
      apply(*v);
    {
      const auto tmp = acc;
      for (std::size_t i = 0; i < n; ++i)
        acc[i] = tmp[order[i]];
    }
    buildElements();
    setupLevels();
    w_ux.assign(e_body.size() * nw, 0.0), w_uy.assign(e_body.size() * nw, 0.0),
        w_uz.assign(e_body.size() * nw, 0.0);
    // Wall loads are recomputed next step; mark every slot for a reset check.
    w_f.assign(3 * e_body.size() * nw, 0.0), w_t.assign(3 * e_body.size() * nw, 0.0);
    w_touch.assign(e_body.size() * nw, 1);
    for (std::size_t e = 0; e < e_key.size(); ++e) {
      auto it = std::lower_bound(old_keys.begin(), old_keys.end(),
                                 std::make_pair(e_key[e], std::size_t{0}));
      if (it == old_keys.end() || it->first != e_key[e]) continue;
      for (std::size_t w = 0; w < nw; ++w) {
        w_ux[e * nw + w] = ux[it->second * nw + w];
        w_uy[e * nw + w] = uy[it->second * nw + w];
        w_uz[e * nw + w] = uz[it->second * nw + w];
      }
    }
  }

  void setupLevels() {
    // Levels by radius, a factor 2 apart, so 8 um fibre nodes and 100 um clump members
    // each search a grid matched to their size.
    const std::size_t ne = e_body.size();
    double rmin = 1e300, rmax = 0.0;
    for (double r : e_r)
      rmin = std::min(rmin, r), rmax = std::max(rmax, r);
    if (ne == 0) rmin = rmax = 1.0;
    int nlev = 1;
    while (rmin * std::pow(2.0, nlev) < rmax && nlev < std::max(1, s.max_grid_levels))
      ++nlev;
    levels.assign(nlev, Level{});
    for (std::size_t e = 0; e < ne; ++e) {
      int l = 0;
      while (l + 1 < nlev && e_r[e] > rmin * std::pow(2.0, l + 1))
        ++l;
      e_level[e] = l;
      levels[l].rmax = std::max(levels[l].rmax, e_r[e]);
    }
    for (int l = 0; l < nlev; ++l)
      if (levels[l].rmax == 0.0) levels[l].rmax = rmin * std::pow(2.0, l + 1);
  }

  double rebuild_seconds = 0.0;
  void rebuild() {
    const auto t0 = std::chrono::steady_clock::now();
    rebuildLists();
    rebuild_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }

  void rebuildLists() {
    ++rebuilds;
    const std::size_t n = b.size();
    if (s.sort_every > 0 && (rebuilds % s.sort_every) == 1) sortBodies();
    // Wrap bodies into the periodic box.
    for (int k = 0; k < 3; ++k) {
      if (!s.periodic[k]) continue;
      std::vector<double>& p = k == 0 ? b.px : k == 1 ? b.py : b.pz;
      for (std::size_t i = 0; i < n; ++i) {
        int img;
        p[i] = wrap(p[i], k, img);
      }
    }
    updateElementPositions();
    const std::size_t ne = e_body.size();
    wx_.resize(ne), wy_.resize(ne), wz_.resize(ne), nx_.resize(ne), ny_.resize(ne), nz_.resize(ne);
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    for (std::size_t e = 0; e < ne; ++e) {
      double* w[3] = {&wx_[e], &wy_[e], &wz_[e]};
      int* im[3] = {&nx_[e], &ny_[e], &nz_[e]};
      const double p[3] = {ex[e], ey[e], ez[e]};
      for (int k = 0; k < 3; ++k) {
        if (s.periodic[k]) {
          *w[k] = wrap(p[k], k, *im[k]);
        } else {
          *w[k] = p[k];
          *im[k] = 0;
        }
        lo[k] = std::min(lo[k], *w[k]);
        hi[k] = std::max(hi[k], *w[k]);
      }
    }
    // Grids.
    for (Level& L : levels) {
      const double want = 2.0 * L.rmax + skin;
      for (int k = 0; k < 3; ++k) {
        if (s.periodic[k]) {
          L.n[k] = static_cast<int>(std::floor(box_len[k] / want));
          if (L.n[k] < 3)
            throw std::invalid_argument("periodic box along " + std::string(1, "xyz"[k]) + " (" +
                                        std::to_string(box_len[k] * 1e6) +
                                        " um) is under 3 neighbour cells of " +
                                        std::to_string(want * 1e6) + " um: make it wider");
          L.lo[k] = s.periodic_lo[k];
          L.cell[k] = box_len[k] / L.n[k];
        } else {
          L.lo[k] = ne ? lo[k] : 0.0;
          const double extent = ne ? hi[k] - lo[k] : 0.0;
          L.n[k] = std::max(1, static_cast<int>(extent / want) + 1);
          L.cell[k] = want;
        }
      }
      // A far-flung particle must not blow the grid up: coarsen the open axes.
      while (static_cast<double>(L.n[0]) * L.n[1] * L.n[2] > 4e7) {
        for (int k = 0; k < 3; ++k)
          if (!s.periodic[k] && L.n[k] > 1) {
            L.cell[k] *= 2;
            L.n[k] = (L.n[k] + 1) / 2;
          }
      }
      const std::size_t cells = static_cast<std::size_t>(L.n[0]) * L.n[1] * L.n[2];
      L.start.assign(cells + 1, 0);
      L.items.clear();
    }
    std::vector<std::int64_t> e_cell(ne);
    for (std::size_t e = 0; e < ne; ++e) {
      Level& L = levels[e_level[e]];
      const double w[3] = {wx_[e], wy_[e], wz_[e]};
      int c[3];
      for (int k = 0; k < 3; ++k)
        c[k] = std::clamp(static_cast<int>((w[k] - L.lo[k]) / L.cell[k]), 0, L.n[k] - 1);
      e_cell[e] = (static_cast<std::int64_t>(c[2]) * L.n[1] + c[1]) * L.n[0] + c[0];
      ++L.start[e_cell[e] + 1];
    }
    for (Level& L : levels) {
      for (std::size_t c = 1; c < L.start.size(); ++c)
        L.start[c] += L.start[c - 1];
      L.items.assign(L.start.back(), 0);
    }
    {
      std::vector<std::vector<std::int32_t>> fill(levels.size());
      for (std::size_t l = 0; l < levels.size(); ++l)
        fill[l].assign(levels[l].start.begin(), levels[l].start.end() - 1);
      for (std::size_t e = 0; e < ne; ++e) {
        const int l = e_level[e];
        levels[l].items[fill[l][e_cell[e]]++] = static_cast<std::int32_t>(e);
      }
    }

    // Old history, keyed by element keys.
    std::vector<std::pair<PairKey, std::array<double, 3>>> old;
    for (const Pair& P : pairs) {
      if (!P.touch) continue;
      const std::uint64_t ka = e_key_old_[P.a], kb = e_key_old_[P.b];
      if (ka < kb)
        old.push_back({{ka, kb}, {P.ux, P.uy, P.uz}});
      else
        old.push_back({{kb, ka}, {-P.ux, -P.uy, -P.uz}});
    }
    std::sort(old.begin(), old.end(),
              [](const auto& x, const auto& y) { return x.first < y.first; });

    // Candidate pairs, per element in element order (static schedule: thread t gets a
    // contiguous block, so concatenating the thread buffers keeps element order).
    const int nthreads = parallel ? threads : 1;
    thread_pairs.resize(nthreads);
    if (parallel) {
#pragma omp parallel num_threads(nthreads)
      {
        auto& out = thread_pairs[omp_get_thread_num()];
        out.clear();
#pragma omp for schedule(static)
        for (std::size_t a = 0; a < ne; ++a)
          findPartners(static_cast<std::int32_t>(a), out);
      }
    } else {
      thread_pairs[0].clear();
      for (std::size_t a = 0; a < ne; ++a)
        findPartners(static_cast<std::int32_t>(a), thread_pairs[0]);
    }
    std::size_t total = 0;
    for (auto& v : thread_pairs)
      total += v.size() / 5;
    const std::size_t np = total;
    pairs.assign(np, Pair{});
    if (parallel) pforce.assign(np, PairForce{});
    pair_f.assign(np, {0.0, 0.0, 0.0});
    std::size_t p = 0;
    for (auto& v : thread_pairs) {
      for (std::size_t k = 0; k < v.size(); k += 5, ++p) {
        const std::int32_t a = v[k], bb = v[k + 1];
        Pair& P = pairs[p];
        P.a = a;
        P.b = bb;
        P.touch = 0;
        const int ix = v[k + 2] - nx_[bb] + nx_[a], iy = v[k + 3] - ny_[bb] + ny_[a],
                  iz = v[k + 4] - nz_[bb] + nz_[a];
        if (std::abs(ix) > 127 || std::abs(iy) > 127 || std::abs(iz) > 127)
          throw std::runtime_error("a clump spans more than 127 periodic boxes");
        P.ix = static_cast<std::int8_t>(ix);
        P.iy = static_cast<std::int8_t>(iy);
        P.iz = static_cast<std::int8_t>(iz);
        // Constant for the pair's life: effective radius and mass (Eq. 4 and m*), and its
        // material pair coefficients.
        P.r_eff = e_r[a] * e_r[bb] / (e_r[a] + e_r[bb]);
        const double ma = b.mass[e_body[a]], mb = b.mass[e_body[bb]];
        P.m_eff = ma * mb / (ma + mb);
        P.mp = &mats.pair(b.material[e_body[a]], b.material[e_body[bb]]);
        P.ux = P.uy = P.uz = 0.0;
      }
    }
    // Carry the history over.
    if (!old.empty()) {
      for (std::size_t q = 0; q < np; ++q) {
        Pair& P = pairs[q];
        const std::uint64_t ka = e_key[P.a], kb = e_key[P.b];
        const bool swap = kb < ka;
        const PairKey key = swap ? PairKey{kb, ka} : PairKey{ka, kb};
        auto it = std::lower_bound(old.begin(), old.end(), key,
                                   [](const auto& x, const PairKey& k) { return x.first < k; });
        if (it == old.end() || !(it->first == key)) continue;
        const double sgn = swap ? -1.0 : 1.0;
        P.ux = sgn * it->second[0];
        P.uy = sgn * it->second[1];
        P.uz = sgn * it->second[2];
        P.touch = 1;
      }
    }
    rebuildSegmentPairs();  // before the old keys are dropped
    e_key_old_ = e_key;
    // Element -> pair references, in pair order.
    bp_first.assign(n + 1, 0);
    for (const Pair& P : pairs)
      ++bp_first[e_body[P.a] + 1], ++bp_first[e_body[P.b] + 1];
    for (std::size_t i = 0; i < n; ++i)
      bp_first[i + 1] += bp_first[i];
    bp_ref.assign(bp_first[n], 0);
    {
      std::vector<std::int32_t> fill(bp_first.begin(), bp_first.end() - 1);
      for (std::size_t q = 0; q < np; ++q) {
        bp_ref[fill[e_body[pairs[q].a]]++] = static_cast<std::int32_t>(2 * q);
        bp_ref[fill[e_body[pairs[q].b]]++] = static_cast<std::int32_t>(2 * q + 1);
      }
    }
    shared_bodies.clear();
    if (parallel) cutBlocks();
    ex0 = ex, ey0 = ey, ez0 = ez;
  }
  std::vector<std::uint64_t> e_key_old_;

  // Cuts the pair list into one block per thread (see block_start) and marks the shared
  // bodies. Where the cut falls changes only who computes what, never the result.
  void cutBlocks() {
    const std::size_t np = pairs.size();
    block_start.assign(static_cast<std::size_t>(threads) + 1, np);
    block_start[0] = 0;
    std::vector<float> cost(np);
    double work = 0.0;
    for (std::size_t q = 0; q < np; ++q) {
      const Pair& P = pairs[q];
      const ElementState &A = es[P.a], &B = es[P.b];
      const double dx = B.x + P.ix * box_len[0] - A.x, dy = B.y + P.iy * box_len[1] - A.y,
                   dz = B.z + P.iz * box_len[2] - A.z;
      cost[q] = dx * dx + dy * dy + dz * dz < (A.r + B.r) * (A.r + B.r) ? 4.0f : 1.0f;
      work += cost[q];
    }
    double so_far = 0.0;
    int cut = 1;
    for (std::size_t q = 0; q < np && cut < threads; ++q) {
      while (cut < threads && so_far >= work * cut / threads)
        block_start[cut++] = q;
      so_far += cost[q];
    }
    while (cut < threads)
      block_start[cut++] = np;
    classifyShared();
  }

  // Runs on t threads from the next step (the team adapts, see thread_team.hpp). The
  // pair list does not depend on the thread count, only its cut into blocks does, so
  // the result is the same bits either way.
  void setTeam(int t) {
    threads = std::max(1, t);
    parallel = threads > 1 && b.size() >= s.parallel_min_bodies;
    shared_bodies.clear();
    for (Pair& P : pairs)
      P.shared_a = P.shared_b = 0;
    if (parallel) {
      // Scratch for the shared sides, written by every touching shared pair each step.
      pforce.assign(pairs.size(), PairForce{});
      cutBlocks();
    }
  }

  // Marks the bodies whose pairs fall in more than one thread block (see block_start).
  void classifyShared() {
    const std::size_t n = b.size();
    shared_bodies.clear();
    auto blockOf = [&](std::size_t q) {
      int t = 0;
      while (t + 1 < threads && q >= block_start[static_cast<std::size_t>(t) + 1])
        ++t;
      return t;
    };
    std::vector<std::uint8_t> shared(n, 0);
    for (std::size_t i = 0; i < n; ++i) {
      if (bp_first[i] == bp_first[i + 1]) continue;
      const std::size_t first = static_cast<std::size_t>(bp_ref[bp_first[i]] >> 1);
      const std::size_t last = static_cast<std::size_t>(bp_ref[bp_first[i + 1] - 1] >> 1);
      if (blockOf(first) != blockOf(last)) {
        shared[i] = 1;
        shared_bodies.push_back(static_cast<std::int32_t>(i));
      }
    }
    for (Pair& P : pairs) {
      P.shared_a = shared[e_body[P.a]];
      P.shared_b = shared[e_body[P.b]];
    }
  }

  // Appends (a, b, image x, y, z) for every b within reach of a: same level with b > a,
  // and every coarser level. 27 cells suffice: a level's cells are at least the
  // largest reach into it.
  void findPartners(std::int32_t a, std::vector<std::int32_t>& out) const {
    const int la = e_level[a];
    const double wa[3] = {wx_[a], wy_[a], wz_[a]};
    const double ra = e_r[a];
    const std::int32_t body_a = e_body[a];
    if (e_skip[a] || (b.flags[body_a] & kBodyRemoved)) return;
    for (int l = la; l < static_cast<int>(levels.size()); ++l) {
      const Level& L = levels[l];
      int c[3];
      for (int k = 0; k < 3; ++k)
        c[k] = std::clamp(static_cast<int>(std::floor((wa[k] - L.lo[k]) / L.cell[k])), -1, L.n[k]);
      for (int dz = -1; dz <= 1; ++dz) {
        int cz = c[2] + dz, iz = 0;
        if (!wrapCell(cz, iz, 2, L)) continue;
        for (int dy = -1; dy <= 1; ++dy) {
          int cy = c[1] + dy, iy = 0;
          if (!wrapCell(cy, iy, 1, L)) continue;
          for (int dx = -1; dx <= 1; ++dx) {
            int cx = c[0] + dx, ix = 0;
            if (!wrapCell(cx, ix, 0, L)) continue;
            const std::size_t cell = (static_cast<std::size_t>(cz) * L.n[1] + cy) * L.n[0] + cx;
            for (std::int32_t k = L.start[cell]; k < L.start[cell + 1]; ++k) {
              const std::int32_t bb = L.items[k];
              if (l == la && bb <= a) continue;
              if (e_body[bb] == body_a || e_skip[bb] || (b.flags[e_body[bb]] & kBodyRemoved))
                continue;
              const double ddx = wx_[bb] + ix * box_len[0] - wa[0];
              const double ddy = wy_[bb] + iy * box_len[1] - wa[1];
              const double ddz = wz_[bb] + iz * box_len[2] - wa[2];
              const double reach = ra + e_r[bb] + skin;
              if (ddx * ddx + ddy * ddy + ddz * ddz >= reach * reach) continue;
              out.insert(out.end(), {a, bb, ix, iy, iz});
            }
          }
        }
      }
    }
  }

  bool wrapCell(int& c, int& image, int axis, const Level& L) const {
    image = 0;
    if (c >= 0 && c < L.n[axis]) return true;
    if (!s.periodic[axis]) return false;
    if (c < 0) {
      c += L.n[axis];
      image = -1;
    } else {
      c -= L.n[axis];
      image = 1;
    }
    return true;
  }

  bool force_rebuild = false;
  bool needsRebuild() {
    if (force_rebuild) {
      force_rebuild = false;
      return true;
    }
    const std::size_t ne = e_body.size();
    const double limit = 0.25 * skin * skin;  // half the skin, squared
    auto moved = [&](std::size_t e) {
      const double dx = ex[e] - ex0[e], dy = ey[e] - ey0[e], dz = ez[e] - ez0[e];
      return dx * dx + dy * dy + dz * dz > limit;
    };
    int over = 0;
    if (parallel) {
#pragma omp parallel for schedule(static) num_threads(threads) reduction(| : over)
      for (std::size_t e = 0; e < ne; ++e)
        over |= moved(e) ? 1 : 0;
    } else {
      for (std::size_t e = 0; e < ne && !over; ++e)
        over = moved(e) ? 1 : 0;
    }
    return over != 0;
  }

  // Velocity of body i's material point at world position c.
  inline void pointVelocity(std::int32_t i, double ax, double ay, double az, double v[3]) const {
    v[0] = b.vx[i] + b.wy[i] * az - b.wz[i] * ay;
    v[1] = b.vy[i] + b.wz[i] * ax - b.wx[i] * az;
    v[2] = b.vz[i] + b.wx[i] * ay - b.wy[i] * ax;
  }

  void pairForces() {
    const std::size_t np = pairs.size();
    const bool cohesion = s.cohesion;
    const double h = dt;
    const ElementState* E = es.data();
    const double Lx = box_len[0], Ly = box_len[1], Lz = box_len[2];
    auto one = [&](std::size_t p) {
      Pair& P = pairs[p];
      const ElementState& A = E[P.a];
      const ElementState& B = E[P.b];
      const double dx = B.x + P.ix * Lx - A.x;
      const double dy = B.y + P.iy * Ly - A.y;
      const double dz = B.z + P.iz * Lz - A.z;
      const double d2 = dx * dx + dy * dy + dz * dz;
      const double reach = A.r + B.r;
      // Squared distance first: many Verlet pairs do not touch.
      if (d2 >= reach * reach) {
        if (P.touch) {
          P.touch = 0;
          P.ux = P.uy = P.uz = 0.0;
          if (parallel && (P.shared_a || P.shared_b)) pforce[p].touch = 0;
        }
        return;
      }
      const double dist = std::sqrt(d2);
      const double inv = 1.0 / dist;
      const double n[3] = {dx * inv, dy * inv, dz * inv};
      const double overlap = reach - dist;
      // Lever arms from each body's centre of mass to the contact point.
      const double ca = A.r - 0.5 * overlap, cb = B.r - 0.5 * overlap;
      const double arm_a[3] = {A.ox + n[0] * ca, A.oy + n[1] * ca, A.oz + n[2] * ca};
      const double arm_b[3] = {B.ox - n[0] * cb, B.oy - n[1] * cb, B.oz - n[2] * cb};
      const double vrel[3] = {
          (B.vx + B.wy * arm_b[2] - B.wz * arm_b[1]) - (A.vx + A.wy * arm_a[2] - A.wz * arm_a[1]),
          (B.vy + B.wz * arm_b[0] - B.wx * arm_b[2]) - (A.vy + A.wz * arm_a[0] - A.wx * arm_a[2]),
          (B.vz + B.wx * arm_b[1] - B.wy * arm_b[0]) - (A.vz + A.wx * arm_a[1] - A.wy * arm_a[0])};
      double u[3] = {P.ux, P.uy, P.uz};
      if (!P.touch) u[0] = u[1] = u[2] = 0.0;
      const ContactForce f =
          hertzMindlinForce(n, overlap, vrel, P.r_eff, P.m_eff, *P.mp, h, cohesion, u);
      P.ux = u[0], P.uy = u[1], P.uz = u[2];
      P.touch = 1;
      PairForce F;
      F.f[0] = f.f[0], F.f[1] = f.f[1], F.f[2] = f.f[2];
      F.ta[0] = arm_a[1] * f.f[2] - arm_a[2] * f.f[1];
      F.ta[1] = arm_a[2] * f.f[0] - arm_a[0] * f.f[2];
      F.ta[2] = arm_a[0] * f.f[1] - arm_a[1] * f.f[0];
      F.tb[0] = -(arm_b[1] * f.f[2] - arm_b[2] * f.f[1]);
      F.tb[1] = -(arm_b[2] * f.f[0] - arm_b[0] * f.f[2]);
      F.tb[2] = -(arm_b[0] * f.f[1] - arm_b[1] * f.f[0]);
      if (P.mp->rolling_friction > 0.0) {
        const double wa[3] = {A.wx, A.wy, A.wz}, wb[3] = {B.wx, B.wy, B.wz};
        addRollingTorque(P.mp->rolling_friction, P.r_eff, f.elastic, n, wa, wb, F.ta, F.tb);
      }
      if (record_pair_forces) pair_f[p] = {F.f[0], F.f[1], F.f[2]};
      if (P.shared_a || P.shared_b) {
        F.touch = 1;
        pforce[p] = F;  // summed for the shared side by gatherShared()
      }
      // The sides this thread owns: add in pair order straight away.
      const std::int32_t ia = e_body[P.a], ib = e_body[P.b];
      if (!P.shared_a) {
        acc[ia].fx += F.f[0], acc[ia].fy += F.f[1], acc[ia].fz += F.f[2];
        acc[ia].tx += F.ta[0], acc[ia].ty += F.ta[1], acc[ia].tz += F.ta[2];
      }
      if (!P.shared_b) {
        acc[ib].fx -= F.f[0], acc[ib].fy -= F.f[1], acc[ib].fz -= F.f[2];
        acc[ib].tx += F.tb[0], acc[ib].ty += F.tb[1], acc[ib].tz += F.tb[2];
      }
    };
    if (parallel) {
#pragma omp parallel num_threads(threads)
      {
        const int t = omp_get_thread_num();
        const std::size_t lo = blockStart(np, t), hi = blockStart(np, t + 1);
        for (std::size_t p = lo; p < hi; ++p)
          one(p);
      }
    } else {
      for (std::size_t p = 0; p < np; ++p)
        one(p);
    }
  }

  // Forces of every wall on element e (on its body: force sf, torque st), and each
  // wall's share in w_f / w_t for the wall totals.
  inline void elementWallForces(std::size_t e, double sf[3], double st[3]) {
    const std::size_t nw = walls.size();
    const std::int32_t i = e_body[e];
    const double p[3] = {ex[e], ey[e], ez[e]};
    if (b.flags[i] & kBodyRemoved) {
      for (std::size_t w = 0; w < nw; ++w) {
        const std::size_t k = e * nw + w;
        if (!w_touch[k]) continue;
        w_touch[k] = 0;
        w_ux[k] = w_uy[k] = w_uz[k] = 0.0;
        for (int d = 0; d < 3; ++d)
          w_f[3 * k + d] = w_t[3 * k + d] = 0.0;
      }
      return;
    }
    for (std::size_t w = 0; w < nw; ++w) {
      const std::size_t k = e * nw + w;
      const WallState& W = walls[w];
      WallContact c;
      if (!wallContact(wall_frames[w], p, e_r[e], c)) {
        if (w_touch[k]) {
          w_touch[k] = 0;
          w_ux[k] = w_uy[k] = w_uz[k] = 0.0;
          for (int d = 0; d < 3; ++d)
            w_f[3 * k + d] = w_t[3 * k + d] = 0.0;
        }
        continue;
      }
      w_touch[k] = 1;
      // The wall is body b: n points from the element (a) to the wall.
      const double ca = e_r[e] - c.overlap;
      const double cp[3] = {p[0] + c.normal[0] * ca, p[1] + c.normal[1] * ca,
                            p[2] + c.normal[2] * ca};
      const double arm[3] = {cp[0] - b.px[i], cp[1] - b.py[i], cp[2] - b.pz[i]};
      double va[3];
      pointVelocity(i, arm[0], arm[1], arm[2], va);
      const double rw[3] = {cp[0] - W.spec.position[0], cp[1] - W.spec.position[1],
                            cp[2] - W.spec.position[2]};
      const auto& om = W.spec.angular_velocity;
      const double vw[3] = {W.spec.velocity[0] + om[1] * rw[2] - om[2] * rw[1],
                            W.spec.velocity[1] + om[2] * rw[0] - om[0] * rw[2],
                            W.spec.velocity[2] + om[0] * rw[1] - om[1] * rw[0]};
      const double vrel[3] = {vw[0] - va[0], vw[1] - va[1], vw[2] - va[2]};
      double u[3] = {w_ux[k], w_uy[k], w_uz[k]};
      const ContactForce f =
          hertzMindlinForce(c.normal, c.overlap, vrel, e_r[e], b.mass[i],
                            mats.pair(b.material[i], W.spec.material), dt, s.cohesion, u);
      w_ux[k] = u[0], w_uy[k] = u[1], w_uz[k] = u[2];
      for (int d = 0; d < 3; ++d)
        sf[d] += f.f[d];
      st[0] += arm[1] * f.f[2] - arm[2] * f.f[1];
      st[1] += arm[2] * f.f[0] - arm[0] * f.f[2];
      st[2] += arm[0] * f.f[1] - arm[1] * f.f[0];
      // On the wall: the opposite force, torque about the wall's position.
      w_f[3 * k] = -f.f[0], w_f[3 * k + 1] = -f.f[1], w_f[3 * k + 2] = -f.f[2];
      w_t[3 * k] = -(rw[1] * f.f[2] - rw[2] * f.f[1]);
      w_t[3 * k + 1] = -(rw[2] * f.f[0] - rw[0] * f.f[2]);
      w_t[3 * k + 2] = -(rw[0] * f.f[1] - rw[1] * f.f[0]);
      const MaterialPair& mp = mats.pair(b.material[i], W.spec.material);
      if (mp.rolling_friction > 0.0) {
        const double wa[3] = {b.wx[i], b.wy[i], b.wz[i]};
        double ta[3] = {0, 0, 0}, tw[3] = {0, 0, 0};
        addRollingTorque(mp.rolling_friction, e_r[e], f.elastic, c.normal, wa, om.data(), ta, tw);
        for (int d = 0; d < 3; ++d)
          st[d] += ta[d], w_t[3 * k + d] += tw[d];
      }
    }
  }

  // Wall totals, summed in element order (the same for any thread count).
  void sumWallLoads() {
    const std::size_t ne = e_body.size(), nw = walls.size();
    for (std::size_t w = 0; w < nw; ++w) {
      std::array<double, 3> F{}, T{};
      for (std::size_t e = 0; e < ne; ++e) {
        const std::size_t k = e * nw + w;
        if (!w_touch[k]) continue;  // holds zeros
        for (int d = 0; d < 3; ++d)
          F[d] += w_f[3 * k + d], T[d] += w_t[3 * k + d];
      }
      walls[w].force = F;
      walls[w].torque = T;
    }
  }

  void refreshWallFrames() {
    wall_frames.resize(walls.size());
    for (std::size_t w = 0; w < walls.size(); ++w)
      wall_frames[w] = wallFrame(walls[w].spec, walls[w].q);
  }

  // Gravity and external forces: where every body's sum starts.
  void initForces() {
    const double g[3] = {s.gravity[0], s.gravity[1], s.gravity[2]};
    forEach(b.size(), [&](std::size_t i) {
      const double m = b.mass[i];
      acc[i].fx = m * g[0] + efx[i], acc[i].fy = m * g[1] + efy[i], acc[i].fz = m * g[2] + efz[i];
      acc[i].tx = etx[i], acc[i].ty = ety[i], acc[i].tz = etz[i];
    });
  }

  // Shared bodies add their touching pairs' forces, in pair order.
  void gatherShared() {
    forEach(shared_bodies.size(), [&](std::size_t k) {
      const std::size_t i = static_cast<std::size_t>(shared_bodies[k]);
      double F[3] = {acc[i].fx, acc[i].fy, acc[i].fz}, T[3] = {acc[i].tx, acc[i].ty, acc[i].tz};
      for (std::int32_t r = bp_first[i]; r < bp_first[i + 1]; ++r) {
        const std::int32_t ref = bp_ref[r];
        const PairForce& pf = pforce[static_cast<std::size_t>(ref >> 1)];
        if (!pf.touch) continue;
        if ((ref & 1) == 0) {
          F[0] += pf.f[0], F[1] += pf.f[1], F[2] += pf.f[2];
          T[0] += pf.ta[0], T[1] += pf.ta[1], T[2] += pf.ta[2];
        } else {
          F[0] -= pf.f[0], F[1] -= pf.f[1], F[2] -= pf.f[2];
          T[0] += pf.tb[0], T[1] += pf.tb[1], T[2] += pf.tb[2];
        }
      }
      acc[i].fx = F[0], acc[i].fy = F[1], acc[i].fz = F[2];
      acc[i].tx = T[0], acc[i].ty = T[1], acc[i].tz = T[2];
    });
  }

  // Wall forces, per body over its elements in order.
  void addWallForces() {
    if (walls.empty()) return;
    forEach(b.size(), [&](std::size_t i) {
      double F[3] = {acc[i].fx, acc[i].fy, acc[i].fz}, T[3] = {acc[i].tx, acc[i].ty, acc[i].tz};
      const std::int32_t e0 = body_e_first[i], e1 = e0 + body_e_count[i];
      for (std::int32_t e = e0; e < e1; ++e)
        elementWallForces(static_cast<std::size_t>(e), F, T);
      acc[i].fx = F[0], acc[i].fy = F[1], acc[i].fz = F[2];
      acc[i].tx = T[0], acc[i].ty = T[1], acc[i].tz = T[2];
    });
  }

  // ---------------------------------------------------------------------------
  // Flexible fibres. Each bond of the store is a segment: a bond (Eqs. 9, 12) between
  // its two nodes, and a capsule of the fibre radius for contacts, which go through a
  // virtual sphere at the closest point of the axis (Eqs. 10-11). Segment pairs are
  // found at every neighbour rebuild on a hash grid into which elements and segments
  // enter by their bounding boxes; distances use the minimum image, so a fibre may lie
  // across a periodic boundary.
  std::vector<BondStiffness> bond_k;
  std::vector<BondState> bond_st;
  std::vector<BondLoad> bond_load;
  std::vector<std::int32_t> seg_index;  // position of the bond in its fibre
  struct SegPair {
    std::int32_t a, s;  // element-segment: element a; segment-segment: segment a
    std::uint8_t touch;
    double ux, uy, uz;
  };
  struct SegResult {
    double f[3];    // on side a (element, or the first segment's virtual sphere)
    double ta[3];   // element: torque on its body; segment: torque on the virtual sphere
    double tb[3];   // torque on side b's virtual sphere
    double xa, xb;  // xi on each segment side
    double point[3];
    double n[3];  // unit normal from side a to side b
    std::uint8_t touch;
  };
  std::vector<SegPair> es_pairs, ss_pairs;
  std::vector<SegResult> es_res, ss_res;

  void setupBonds() {
    const std::size_t nb = b.bondCount();
    bond_k.resize(nb);
    bond_st.assign(nb, BondState{});
    bond_load.assign(nb, BondLoad{});
    seg_index.assign(nb, 0);
    for (std::size_t f = 0; f < b.fibreCount(); ++f)
      for (int k = 0; k < b.fibre_bond_count[f]; ++k)
        seg_index[static_cast<std::size_t>(b.fibre_first_bond[f] + k)] = k;
    for (std::size_t k = 0; k < nb; ++k) {
      const int i = b.bond_a[k], j = b.bond_b[k];
      const Material& mat = mats[b.material[i]];
      const double G = mat.youngs_modulus / (2.0 * (1.0 + mat.poisson_ratio));
      bond_k[k] = bondStiffness(mat.youngs_modulus, G, b.radius[i], b.bond_rest_length[k],
                                b.mass[i] + b.mass[j], 0.5 * (b.ix[i] + b.ix[j]), s.bond_damping);
    }
  }

  inline void minImage(double d[3]) const {
    for (int k = 0; k < 3; ++k)
      if (s.periodic[k]) d[k] -= box_len[k] * std::nearbyint(d[k] / box_len[k]);
  }
  // Segment k: node a's position and the vector to node b (minimum image).
  inline void segment(std::size_t k, double A[3], double d[3]) const {
    const int i = b.bond_a[k], j = b.bond_b[k];
    A[0] = b.px[i], A[1] = b.py[i], A[2] = b.pz[i];
    d[0] = b.px[j] - A[0], d[1] = b.py[j] - A[1], d[2] = b.pz[j] - A[2];
    minImage(d);
  }
  std::uint64_t segKey(std::size_t k) const {
    const std::int64_t fid = b.fibre_id[static_cast<std::size_t>(b.bond_fibre[k])];
    return (std::uint64_t{1} << 63) | (static_cast<std::uint64_t>(fid) << 16) |
           static_cast<std::uint64_t>(seg_index[k]);
  }

  // Element e against segment k, in the frame of the segment's node a (minimum image):
  // A, the axis d, the element's centre X, and the parameter of the closest axis point.
  inline double elementOnSegment(std::size_t e, std::size_t k, double A[3], double d[3],
                                 double X[3]) const {
    segment(k, A, d);
    X[0] = ex[e] - A[0], X[1] = ey[e] - A[1], X[2] = ez[e] - A[2];
    minImage(X);
    return closestParameterOnSegment({0, 0, 0}, {d[0], d[1], d[2]}, {X[0], X[1], X[2]});
  }
  // Segments k1 and k2 in the frame of k1's node a: A1, d1, k2's start `off` (minimum
  // image) and d2, and the closest points of the two axes.
  inline SegmentClosest segmentsClosest(std::size_t k1, std::size_t k2, double A1[3], double d1[3],
                                        double off[3], double d2[3]) const {
    double A2[3];
    segment(k1, A1, d1);
    segment(k2, A2, d2);
    off[0] = A2[0] - A1[0], off[1] = A2[1] - A1[1], off[2] = A2[2] - A1[2];
    minImage(off);
    return closestPointsOnSegments({0, 0, 0}, {d1[0], d1[1], d1[2]}, {off[0], off[1], off[2]},
                                   {off[0] + d2[0], off[1] + d2[1], off[2] + d2[2]});
  }

  void rebuildSegmentPairs() {
    const std::size_t nb = b.bondCount();
    if (nb == 0) {
      es_pairs.clear(), ss_pairs.clear();
      return;
    }
    // Old history by keys.
    std::vector<std::pair<PairKey, std::array<double, 3>>> old;
    for (const auto& P : es_pairs)
      if (P.touch) old.push_back({{e_key_old_[P.a], seg_key_old_[P.s]}, {P.ux, P.uy, P.uz}});
    for (const auto& P : ss_pairs)
      if (P.touch) old.push_back({{seg_key_old_[P.a], seg_key_old_[P.s]}, {P.ux, P.uy, P.uz}});
    std::sort(old.begin(), old.end(),
              [](const auto& x, const auto& y) { return x.first < y.first; });

    const std::size_t ne = e_body.size();
    // Cells of the typical contact size: big elements and long segments enter several
    // cells each (by their boxes), and no cell holds a crowd.
    double rsum = 0.0, rseg = 0.0;
    std::size_t nr = 0;
    for (std::size_t e = 0; e < ne; ++e)
      if (!e_skip[e]) rsum += e_r[e], ++nr;
    for (std::size_t k = 0; k < nb; ++k)
      rseg = std::max(rseg, b.radius[b.bond_a[k]]);
    const double rmean = nr ? rsum / static_cast<double>(nr) : rseg;
    double lsum = 0.0;
    for (std::size_t k = 0; k < nb; ++k)
      lsum += b.bond_rest_length[k];
    const double lmean = lsum / static_cast<double>(nb);
    // Half a segment: measured on the 5,000-fibre benchmark bed, 0.5 l gave the fastest
    // rebuild (1.0 l and 2 r_mean were 1.4-1.6x slower).
    double cell = std::max({4.0 * rseg, 2.0 * rmean, 0.5 * lmean}) + skin;
    std::array<int, 3> ncell{};
    std::array<double, 3> csize{};
    for (int k = 0; k < 3; ++k) {
      if (s.periodic[k]) {
        ncell[k] = std::max(1, static_cast<int>(std::floor(box_len[k] / cell)));
        csize[k] = box_len[k] / ncell[k];
      } else {
        csize[k] = cell;
      }
    }
    // Every element and segment covers a range of cells (unwrapped indices); the grid is
    // a sorted list of (cell, id). A pair sharing several cells is taken only in the
    // lowest cell of the two ranges' overlap, so nothing needs de-duplicating.
    const std::size_t nid = ne + nb;
    std::vector<std::array<long long, 6>> range(nid);
    std::vector<std::pair<std::uint64_t, std::int32_t>> entries;
    auto wrapIndex = [&](long long c, int k) {
      return s.periodic[k] ? ((c % ncell[k]) + ncell[k]) % ncell[k] : c;
    };
    auto keyOf = [](long long x, long long y, long long z) {
      const auto u = [](long long v) {
        return static_cast<std::uint64_t>(v + (1LL << 20)) & 0x1FFFFF;
      };
      return (u(x) << 42) | (u(y) << 21) | u(z);
    };
    auto insertBox = [&](const double lo[3], const double hi[3], std::int32_t id) {
      auto& r = range[static_cast<std::size_t>(id)];
      for (int k = 0; k < 3; ++k) {
        const double lo0 = s.periodic[k] ? s.periodic_lo[k] : 0.0;
        r[k] = static_cast<long long>(std::floor((lo[k] - lo0) / csize[k]));
        r[3 + k] = static_cast<long long>(std::floor((hi[k] - lo0) / csize[k]));
        if (s.periodic[k] && r[3 + k] - r[k] + 1 > ncell[k]) r[3 + k] = r[k] + ncell[k] - 1;
      }
      for (long long z = r[2]; z <= r[5]; ++z)
        for (long long y = r[1]; y <= r[4]; ++y)
          for (long long x = r[0]; x <= r[3]; ++x)
            entries.emplace_back(keyOf(wrapIndex(x, 0), wrapIndex(y, 1), wrapIndex(z, 2)), id);
    };
    const double half_skin = 0.5 * skin;
    for (std::size_t e = 0; e < ne; ++e) {
      if (e_skip[e] || (b.flags[e_body[e]] & kBodyRemoved)) continue;
      const double r = e_r[e] + half_skin;
      const double lo[3] = {ex[e] - r, ey[e] - r, ez[e] - r},
                   hi[3] = {ex[e] + r, ey[e] + r, ez[e] + r};
      insertBox(lo, hi, static_cast<std::int32_t>(e));
    }
    for (std::size_t k = 0; k < nb; ++k) {
      if (b.flags[b.bond_a[k]] & kBodyRemoved) continue;
      double A[3], d[3];
      segment(k, A, d);
      const double r = b.radius[b.bond_a[k]] + half_skin;
      double lo[3], hi[3];
      for (int c = 0; c < 3; ++c) {
        lo[c] = std::min(A[c], A[c] + d[c]) - r;
        hi[c] = std::max(A[c], A[c] + d[c]) + r;
      }
      insertBox(lo, hi, static_cast<std::int32_t>(ne + k));
    }
    std::sort(entries.begin(), entries.end());
    // Is `cell` the lowest cell of the overlap of the ranges of ids x and y?
    auto lowestShared = [&](std::size_t x, std::size_t y, const long long at[3]) {
      const auto& A = range[x];
      const auto& B = range[y];
      for (int k = 0; k < 3; ++k) {
        long long b0 = B[k];
        if (s.periodic[k]) {
          const double mid = 0.5 * static_cast<double>((A[k] + A[3 + k]) - (B[k] + B[3 + k]));
          b0 += ncell[k] * static_cast<long long>(std::llround(mid / ncell[k]));
        }
        if (wrapIndex(std::max(A[k], b0), k) != at[k]) return false;
      }
      return true;
    };
    std::vector<std::pair<std::int32_t, std::int32_t>> es_c, ss_c;
    for (std::size_t r0 = 0; r0 < entries.size();) {
      std::size_t r1 = r0;
      while (r1 < entries.size() && entries[r1].first == entries[r0].first)
        ++r1;
      const std::uint64_t key = entries[r0].first;
      const long long here[3] = {static_cast<long long>((key >> 42) & 0x1FFFFF) - (1LL << 20),
                                 static_cast<long long>((key >> 21) & 0x1FFFFF) - (1LL << 20),
                                 static_cast<long long>(key & 0x1FFFFF) - (1LL << 20)};
      for (std::size_t x = r0; x < r1; ++x) {
        const auto ix = static_cast<std::size_t>(entries[x].second);
        if (ix < ne) continue;
        const auto k = static_cast<std::int32_t>(ix - ne);
        for (std::size_t y = r0; y < r1; ++y) {
          const auto iy = static_cast<std::size_t>(entries[y].second);
          if (iy < ne) {
            if (lowestShared(ix, iy, here)) es_c.emplace_back(static_cast<std::int32_t>(iy), k);
          } else {
            const auto k2 = static_cast<std::int32_t>(iy - ne);
            if (k2 <= k) continue;
            if (b.bond_fibre[k] == b.bond_fibre[k2] && std::abs(seg_index[k] - seg_index[k2]) <= 1)
              continue;  // a fibre's own neighbouring segments share a node
            if (lowestShared(ix, iy, here)) ss_c.emplace_back(k, k2);
          }
        }
      }
      r0 = r1;
    }
    // Keep the pairs within reach.
    std::vector<std::uint64_t> seg_key_now(nb);
    for (std::size_t k = 0; k < nb; ++k)
      seg_key_now[k] = segKey(k);
    auto carry = [&](SegPair& P, std::uint64_t ka, std::uint64_t kb) {
      P.touch = 0;
      P.ux = P.uy = P.uz = 0.0;
      auto it = std::lower_bound(old.begin(), old.end(), PairKey{ka, kb},
                                 [](const auto& x, const PairKey& q) { return x.first < q; });
      if (it != old.end() && it->first == PairKey{ka, kb}) {
        P.ux = it->second[0], P.uy = it->second[1], P.uz = it->second[2];
        P.touch = 1;
      }
    };
    es_pairs.clear();
    for (const auto& [e, k] : es_c) {
      double A[3], d[3], X[3];
      const double t =
          elementOnSegment(static_cast<std::size_t>(e), static_cast<std::size_t>(k), A, d, X);
      const double q[3] = {X[0] - t * d[0], X[1] - t * d[1], X[2] - t * d[2]};
      const double reach = e_r[e] + b.radius[b.bond_a[k]] + skin;
      if (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] >= reach * reach) continue;
      SegPair P{e, k, 0, 0, 0, 0};
      carry(P, e_key[e], seg_key_now[k]);
      es_pairs.push_back(P);
    }
    ss_pairs.clear();
    for (const auto& [k1, k2] : ss_c) {
      double A1[3], d1[3], off[3], d2[3];
      const SegmentClosest c = segmentsClosest(static_cast<std::size_t>(k1),
                                               static_cast<std::size_t>(k2), A1, d1, off, d2);
      const double reach = b.radius[b.bond_a[k1]] + b.radius[b.bond_a[k2]] + skin;
      if (c.distance_squared >= reach * reach) continue;
      SegPair P{k1, k2, 0, 0, 0, 0};
      carry(P, seg_key_now[k1], seg_key_now[k2]);
      ss_pairs.push_back(P);
    }
    seg_key_old_ = seg_key_now;
    es_res.assign(es_pairs.size(), SegResult{});
    ss_res.assign(ss_pairs.size(), SegResult{});
  }
  std::vector<std::uint64_t> seg_key_old_;

  // Velocity and spin of the virtual sphere at xi on segment k (Eq. 10).
  inline void virtualMotion(std::size_t k, double xi, double v[3], double w[3]) const {
    const int i = b.bond_a[k], j = b.bond_b[k];
    v[0] = (1 - xi) * b.vx[i] + xi * b.vx[j];
    v[1] = (1 - xi) * b.vy[i] + xi * b.vy[j];
    v[2] = (1 - xi) * b.vz[i] + xi * b.vz[j];
    w[0] = (1 - xi) * b.wx[i] + xi * b.wx[j];
    w[1] = (1 - xi) * b.wy[i] + xi * b.wy[j];
    w[2] = (1 - xi) * b.wz[i] + xi * b.wz[j];
  }
  // The mass a point force at xi moves: 1 / m = (1 - xi)^2 / m_1 + xi^2 / m_2.
  inline double virtualMass(std::size_t k, double xi) const {
    const double m1 = b.mass[b.bond_a[k]], m2 = b.mass[b.bond_b[k]];
    return 1.0 / ((1 - xi) * (1 - xi) / m1 + xi * xi / m2);
  }

  // Hertz-Mindlin-DMT between two spheres given by centre offsets from a common origin;
  // fills R (without touch bookkeeping). Returns false if apart.
  inline bool contactPair(const double ca[3], double ra, const double va[3], const double wa[3],
                          const double oa[3], double ma, std::int32_t mat_a, const double cb[3],
                          double rb, const double vb[3], const double wb[3], double mb,
                          std::int32_t mat_b, double u[3], SegResult& R) const {
    const double dv[3] = {cb[0] - ca[0], cb[1] - ca[1], cb[2] - ca[2]};
    const double d2 = dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2];
    const double reach = ra + rb;
    if (d2 >= reach * reach || d2 <= 0.0) return false;
    const double dist = std::sqrt(d2);
    const double n[3] = {dv[0] / dist, dv[1] / dist, dv[2] / dist};
    const double overlap = reach - dist;
    const double la = ra - 0.5 * overlap, lb = rb - 0.5 * overlap;
    // Arms: a's from its body's centre (oa = offset of the sphere centre), b's from the
    // virtual sphere's centre.
    const double arm_a[3] = {oa[0] + n[0] * la, oa[1] + n[1] * la, oa[2] + n[2] * la};
    const double arm_b[3] = {-n[0] * lb, -n[1] * lb, -n[2] * lb};
    const double vpa[3] = {va[0] + wa[1] * arm_a[2] - wa[2] * arm_a[1],
                           va[1] + wa[2] * arm_a[0] - wa[0] * arm_a[2],
                           va[2] + wa[0] * arm_a[1] - wa[1] * arm_a[0]};
    const double vpb[3] = {vb[0] + wb[1] * arm_b[2] - wb[2] * arm_b[1],
                           vb[1] + wb[2] * arm_b[0] - wb[0] * arm_b[2],
                           vb[2] + wb[0] * arm_b[1] - wb[1] * arm_b[0]};
    const double vrel[3] = {vpb[0] - vpa[0], vpb[1] - vpa[1], vpb[2] - vpa[2]};
    const double r_eff = ra * rb / (ra + rb), m_eff = ma * mb / (ma + mb);
    const ContactForce f = hertzMindlinForce(n, overlap, vrel, r_eff, m_eff,
                                             mats.pair(mat_a, mat_b), dt, s.cohesion, u);
    for (int c = 0; c < 3; ++c)
      R.f[c] = f.f[c];
    R.ta[0] = arm_a[1] * f.f[2] - arm_a[2] * f.f[1];
    R.ta[1] = arm_a[2] * f.f[0] - arm_a[0] * f.f[2];
    R.ta[2] = arm_a[0] * f.f[1] - arm_a[1] * f.f[0];
    R.tb[0] = -(arm_b[1] * f.f[2] - arm_b[2] * f.f[1]);
    R.tb[1] = -(arm_b[2] * f.f[0] - arm_b[0] * f.f[2]);
    R.tb[2] = -(arm_b[0] * f.f[1] - arm_b[1] * f.f[0]);
    const MaterialPair& mp = mats.pair(mat_a, mat_b);
    if (mp.rolling_friction > 0.0)
      addRollingTorque(mp.rolling_friction, r_eff, f.elastic, n, wa, wb, R.ta, R.tb);
    for (int c = 0; c < 3; ++c)
      R.point[c] = ca[c] + n[c] * la, R.n[c] = n[c];
    return true;
  }

  void segmentForces() {
    if (es_pairs.empty() && ss_pairs.empty()) return;
    forEach(es_pairs.size(), [&](std::size_t p) {
      SegPair& P = es_pairs[p];
      SegResult& R = es_res[p];
      R.touch = 0;
      const std::size_t k = static_cast<std::size_t>(P.s);
      double A[3], d[3], X[3];
      const double xi = elementOnSegment(static_cast<std::size_t>(P.a), k, A, d, X);
      bool touch = false;
      // A node shared by two segments of a fibre is the first one's end: the second
      // does not take contacts there again.
      if (!(seg_index[k] > 0 && xi <= 0.0)) {
        const ElementState& E = es[P.a];
        const std::int32_t ia = e_body[P.a];
        const double ca[3] = {A[0] + X[0], A[1] + X[1], A[2] + X[2]};
        const double cb[3] = {A[0] + xi * d[0], A[1] + xi * d[1], A[2] + xi * d[2]};
        const double va[3] = {E.vx, E.vy, E.vz}, wa[3] = {E.wx, E.wy, E.wz},
                     oa[3] = {E.ox, E.oy, E.oz};
        double vb[3], wb[3];
        virtualMotion(k, xi, vb, wb);
        double u[3] = {P.ux, P.uy, P.uz};
        if (!P.touch) u[0] = u[1] = u[2] = 0.0;
        touch =
            contactPair(ca, E.r, va, wa, oa, b.mass[ia], b.material[ia], cb, b.radius[b.bond_a[k]],
                        vb, wb, virtualMass(k, xi), b.material[b.bond_a[k]], u, R);
        if (touch) P.ux = u[0], P.uy = u[1], P.uz = u[2];
      }
      if (!touch) {
        P.touch = 0;
        P.ux = P.uy = P.uz = 0.0;
        return;
      }
      P.touch = 1;
      R.touch = 1;
      R.xb = xi;
    });
    forEach(ss_pairs.size(), [&](std::size_t p) {
      SegPair& P = ss_pairs[p];
      SegResult& R = ss_res[p];
      R.touch = 0;
      const std::size_t k1 = static_cast<std::size_t>(P.a), k2 = static_cast<std::size_t>(P.s);
      double A1[3], d1[3], off[3], d2[3];
      const SegmentClosest c = segmentsClosest(k1, k2, A1, d1, off, d2);
      bool touch = false;
      if (!(seg_index[k1] > 0 && c.s <= 0.0) && !(seg_index[k2] > 0 && c.t <= 0.0)) {
        const double ca[3] = {A1[0] + c.s * d1[0], A1[1] + c.s * d1[1], A1[2] + c.s * d1[2]};
        const double cb[3] = {A1[0] + off[0] + c.t * d2[0], A1[1] + off[1] + c.t * d2[1],
                              A1[2] + off[2] + c.t * d2[2]};
        double va[3], wa[3], vb[3], wb[3];
        virtualMotion(k1, c.s, va, wa);
        virtualMotion(k2, c.t, vb, wb);
        const double zero[3] = {0, 0, 0};
        double u[3] = {P.ux, P.uy, P.uz};
        if (!P.touch) u[0] = u[1] = u[2] = 0.0;
        touch = contactPair(ca, b.radius[b.bond_a[k1]], va, wa, zero, virtualMass(k1, c.s),
                            b.material[b.bond_a[k1]], cb, b.radius[b.bond_a[k2]], vb, wb,
                            virtualMass(k2, c.t), b.material[b.bond_a[k2]], u, R);
        if (touch) P.ux = u[0], P.uy = u[1], P.uz = u[2];
      }
      if (!touch) {
        P.touch = 0;
        P.ux = P.uy = P.uz = 0.0;
        return;
      }
      P.touch = 1;
      R.touch = 1;
      R.xa = c.s;
      R.xb = c.t;
    });
    // Gather in pair order, on one thread: the same sums for any thread count.
    auto toNodes = [&](std::size_t k, double xi, double sign, const double f[3],
                       const double t[3]) {
      const std::size_t i = static_cast<std::size_t>(b.bond_a[k]),
                        j = static_cast<std::size_t>(b.bond_b[k]);
      const double wi = 1.0 - xi, wj = xi;  // Eq. (11)
      acc[i].fx += sign * wi * f[0], acc[i].fy += sign * wi * f[1], acc[i].fz += sign * wi * f[2];
      acc[j].fx += sign * wj * f[0], acc[j].fy += sign * wj * f[1], acc[j].fz += sign * wj * f[2];
      acc[i].tx += wi * t[0], acc[i].ty += wi * t[1], acc[i].tz += wi * t[2];
      acc[j].tx += wj * t[0], acc[j].ty += wj * t[1], acc[j].tz += wj * t[2];
    };
    for (std::size_t p = 0; p < es_pairs.size(); ++p) {
      const SegResult& R = es_res[p];
      if (!R.touch) continue;
      const std::int32_t ia = e_body[es_pairs[p].a];
      acc[ia].fx += R.f[0], acc[ia].fy += R.f[1], acc[ia].fz += R.f[2];
      acc[ia].tx += R.ta[0], acc[ia].ty += R.ta[1], acc[ia].tz += R.ta[2];
      toNodes(static_cast<std::size_t>(es_pairs[p].s), R.xb, -1.0, R.f, R.tb);
    }
    for (std::size_t p = 0; p < ss_pairs.size(); ++p) {
      const SegResult& R = ss_res[p];
      if (!R.touch) continue;
      toNodes(static_cast<std::size_t>(ss_pairs[p].a), R.xa, 1.0, R.f, R.ta);
      toNodes(static_cast<std::size_t>(ss_pairs[p].s), R.xb, -1.0, R.f, R.tb);
    }
  }

  void bondForces() {
    const std::size_t nb = b.bondCount();
    if (nb == 0) return;
    forEach(nb, [&](std::size_t k) {
      const int i = b.bond_a[k], j = b.bond_b[k];
      double A[3], d[3];
      segment(k, A, d);
      const double va[3] = {b.vx[i], b.vy[i], b.vz[i]}, vb[3] = {b.vx[j], b.vy[j], b.vz[j]};
      const double wa[3] = {b.wx[i], b.wy[i], b.wz[i]}, wb[3] = {b.wx[j], b.wy[j], b.wz[j]};
      bond_load[k] = bondForce(d, b.bond_rest_length[k], va, vb, wa, wb, bond_k[k], dt, bond_st[k]);
    });
    for (std::size_t k = 0; k < nb; ++k) {
      const int i = b.bond_a[k], j = b.bond_b[k];
      const BondLoad& L = bond_load[k];
      acc[i].fx += L.f[0], acc[i].fy += L.f[1], acc[i].fz += L.f[2];
      acc[j].fx -= L.f[0], acc[j].fy -= L.f[1], acc[j].fz -= L.f[2];
      acc[i].tx += L.ta[0], acc[i].ty += L.ta[1], acc[i].tz += L.ta[2];
      acc[j].tx += L.tb[0], acc[j].ty += L.tb[1], acc[j].tz += L.tb[2];
    }
  }

  void computeForces() {
    updateElementPositions();
    if (needsRebuild()) rebuild();  // which wraps positions and updates the elements again
    initForces();
    pairForces();
    gatherShared();
    segmentForces();
    bondForces();
    refreshWallFrames();
    addWallForces();
    sumWallLoads();
  }

  void updateClumpSpin(std::size_t i) {
    const double q[4] = {b.qw[i], b.qx[i], b.qy[i], b.qz[i]};
    const double L[3] = {lx[i], ly[i], lz[i]};
    double pi[3], w[3];
    toBody(q, L, pi);
    const double wb[3] = {pi[0] / b.ix[i], pi[1] / b.iy[i], pi[2] / b.iz[i]};
    toWorld(q, wb, w);
    b.wx[i] = w[0], b.wy[i] = w[1], b.wz[i] = w[2];
  }

  // Half a kick for body i: v and the spin (clumps: their angular momentum L).
  inline void halfKick(std::size_t i, double h) {
    const double im = h / b.mass[i];
    b.vx[i] += acc[i].fx * im, b.vy[i] += acc[i].fy * im, b.vz[i] += acc[i].fz * im;
    if (b.kind[i] == BodyKind::kClump) {
      lx[i] += h * acc[i].tx, ly[i] += h * acc[i].ty, lz[i] += h * acc[i].tz;
    } else {
      const double ii = h / b.ix[i];
      b.wx[i] += acc[i].tx * ii, b.wy[i] += acc[i].ty * ii, b.wz[i] += acc[i].tz * ii;
    }
  }

  void kick() {
    forEach(b.size(), [&](std::size_t i) {
      if (b.flags[i] & kBodyFrozen) return;
      halfKick(i, 0.5 * dt);
      if (b.kind[i] == BodyKind::kClump) updateClumpSpin(i);
    });
  }

  // The first half kick and the drift, in one pass over the bodies.
  void kickDrift() {
    forEach(b.size(), [&](std::size_t i) {
      if (b.flags[i] & kBodyFrozen) return;
      halfKick(i, 0.5 * dt);
      b.px[i] += dt * b.vx[i], b.py[i] += dt * b.vy[i], b.pz[i] += dt * b.vz[i];
      if (b.kind[i] == BodyKind::kClump) {
        double q[4] = {b.qw[i], b.qx[i], b.qy[i], b.qz[i]};
        const double L[3] = {lx[i], ly[i], lz[i]};
        double pi[3], Lw[3];
        toBody(q, L, pi);
        const double inv[3] = {1.0 / b.ix[i], 1.0 / b.iy[i], 1.0 / b.iz[i]};
        freeRotation(q, pi, inv, dt);
        b.qw[i] = q[0], b.qx[i] = q[1], b.qy[i] = q[2], b.qz[i] = q[3];
        toWorld(q, pi, Lw);
        lx[i] = Lw[0], ly[i] = Lw[1], lz[i] = Lw[2];
        updateClumpSpin(i);
      }
    });
  }

  void moveWalls() {
    for (auto& W : walls) {
      for (int k = 0; k < 3; ++k)
        W.spec.position[k] += dt * W.spec.velocity[k];
      const auto& w = W.spec.angular_velocity;
      const double wn = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
      if (wn > 0) {
        const double a = 0.5 * wn * dt, sa = std::sin(a) / wn;
        const std::array<double, 4> r{std::cos(a), w[0] * sa, w[1] * sa, w[2] * sa};
        const auto& q = W.q;
        W.q = {r[0] * q[0] - r[1] * q[1] - r[2] * q[2] - r[3] * q[3],
               r[0] * q[1] + r[1] * q[0] + r[2] * q[3] - r[3] * q[2],
               r[0] * q[2] - r[1] * q[3] + r[2] * q[0] + r[3] * q[1],
               r[0] * q[3] + r[1] * q[2] - r[2] * q[1] + r[3] * q[0]};
      }
    }
  }

  void checkState() {
    const std::size_t n = b.size();
    const double vmax2 = s.max_speed * s.max_speed;
    long long bad = -1;
    // Smallest bad index, so the report does not depend on the thread count.
    std::size_t first = n;
    auto isBad = [&](std::size_t i) {
      const double v2 = b.vx[i] * b.vx[i] + b.vy[i] * b.vy[i] + b.vz[i] * b.vz[i];
      const double w2 = b.wx[i] * b.wx[i] + b.wy[i] * b.wy[i] + b.wz[i] * b.wz[i];
      return !std::isfinite(v2) || !std::isfinite(w2) ||
             !std::isfinite(b.px[i] + b.py[i] + b.pz[i]) || v2 > vmax2;
    };
    if (parallel) {
#pragma omp parallel for schedule(static) num_threads(threads) reduction(min : first)
      for (std::size_t i = 0; i < n; ++i)
        if (isBad(i)) first = std::min(first, i);
    } else {
      for (std::size_t i = 0; i < n && first == n; ++i)
        if (isBad(i)) first = i;
    }
    if (first < n) bad = static_cast<long long>(first);
    if (bad < 0) {
      if (steps - last_good_step >= 1000 || steps == 0) {
        last_good = b;
        last_good_step = steps;
      }
      return;
    }
    const std::size_t i = static_cast<std::size_t>(bad);
    const double v = std::sqrt(b.vx[i] * b.vx[i] + b.vy[i] * b.vy[i] + b.vz[i] * b.vz[i]);
    std::ostringstream msg;
    msg << bodyKindName(b.kind[i]) << " id " << b.id[i] << " at step " << steps << " (t = " << time
        << " s): ";
    if (!std::isfinite(v))
      msg << "its velocity is not a number";
    else
      msg << "its speed " << v << " m/s exceeds max_speed " << s.max_speed << " m/s";
    msg << ". Likely cause: the time step (" << dt << " s; stable estimate "
        << stableTimeStep(b, mats) << " s) is too large for the contact stiffness";
    if (max_initial_overlap > 0.05)
      msg << ", or particles were created overlapping (largest initial overlap "
          << 100 * max_initial_overlap << " % of a radius)";
    msg << ". The state at step " << last_good_step << " is kept.";
    throw EngineError(msg.str(), b.id[i]);
  }
};

Engine::Engine(BodyStore bodies, const MaterialTable& materials, EngineSettings settings,
               std::vector<WallSpec> walls)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  bodies.validate();
  m.b = std::move(bodies);
  m.mats = materials;
  m.s = settings;
  m.threads = std::max(1, settings.threads);
  m.parallel = m.threads > 1 && m.b.size() >= settings.parallel_min_bodies;
  m.team = ThreadTeam(settings.adaptive_threads && m.parallel ? m.threads : 1);
  for (std::size_t i = 0; i < m.b.size(); ++i)
    if (m.b.material[i] < 0 || static_cast<std::size_t>(m.b.material[i]) >= m.mats.size())
      throw std::invalid_argument("body id " + std::to_string(m.b.id[i]) +
                                  " has an unknown material");
  const double stable = stableTimeStep(m.b, m.mats);
  if (settings.dt <= 0.0) {
    m.dt = stable;
  } else {
    if (settings.dt > stable && !settings.force_dt) {
      std::ostringstream msg;
      msg << "time step " << settings.dt << " s is above the stable estimate " << stable
          << " s (Eq. 15" << (m.b.fibreCount() ? ", 0.25 x Eq. 16" : "")
          << "); lower dt, use dt: auto, or set force_dt: true";
      throw std::invalid_argument(msg.str());
    }
    m.dt = settings.dt;
  }
  for (int k = 0; k < 3; ++k) {
    m.box_len[k] = settings.periodic[k] ? settings.periodic_hi[k] - settings.periodic_lo[k] : 0.0;
    if (settings.periodic[k] && !(m.box_len[k] > 0))
      throw std::invalid_argument("periodic bounds along " + std::string(1, "xyz"[k]) +
                                  " must have hi > lo");
  }
  for (auto& w : walls) {
    Impl::WallState ws;
    ws.spec = w;
    normaliseWall(ws.spec);
    if (w.material < 0 || static_cast<std::size_t>(w.material) >= m.mats.size())
      throw std::invalid_argument("wall '" + w.name + "' has an unknown material");
    m.walls.push_back(ws);
  }
  const std::size_t n = m.b.size();
  for (auto* v : {&m.efx, &m.efy, &m.efz, &m.etx, &m.ety, &m.etz, &m.lx, &m.ly, &m.lz})
    v->assign(n, 0.0);
  m.acc.assign(n, Impl::Acc{});
  // Clumps carry their spin as world angular momentum L = R I R^T w.
  for (std::size_t i = 0; i < n; ++i) {
    if (m.b.kind[i] != BodyKind::kClump) continue;
    const double q[4] = {m.b.qw[i], m.b.qx[i], m.b.qy[i], m.b.qz[i]};
    const double w[3] = {m.b.wx[i], m.b.wy[i], m.b.wz[i]};
    double wb[3], L[3];
    toBody(q, w, wb);
    const double pib[3] = {wb[0] * m.b.ix[i], wb[1] * m.b.iy[i], wb[2] * m.b.iz[i]};
    toWorld(q, pib, L);
    m.lx[i] = L[0], m.ly[i] = L[1], m.lz[i] = L[2];
  }
  m.buildElements();
  double rmin = std::numeric_limits<double>::infinity();
  for (double r : m.e_r)
    rmin = std::min(rmin, r);
  m.skin = settings.skin > 0 ? settings.skin : (std::isfinite(rmin) ? 0.2 * rmin : 1e-6);
  m.w_ux.assign(m.e_body.size() * m.walls.size(), 0.0);
  m.w_uy = m.w_ux, m.w_uz = m.w_ux;
  m.w_f.assign(3 * m.e_body.size() * m.walls.size(), 0.0);
  m.w_t = m.w_f;
  m.w_touch.assign(m.e_body.size() * m.walls.size(), 0);
  m.setupLevels();
  m.setupBonds();
  m.e_key_old_ = m.e_key;
  m.rebuild();
  // Largest initial overlap relative to the smaller radius, for error messages.
  for (const auto& P : m.pairs) {
    const auto a = P.a, bb = P.b;
    const auto sh = m.shift(P);
    const double dx = m.ex[bb] + sh[0] - m.ex[a], dy = m.ey[bb] + sh[1] - m.ey[a],
                 dz = m.ez[bb] + sh[2] - m.ez[a];
    const double ov = m.e_r[a] + m.e_r[bb] - std::sqrt(dx * dx + dy * dy + dz * dz);
    if (ov > 0)
      m.max_initial_overlap = std::max(m.max_initial_overlap, ov / std::min(m.e_r[a], m.e_r[bb]));
  }
  m.initForces();
  m.pairForces();
  m.gatherShared();
  m.segmentForces();
  m.bondForces();
  m.refreshWallFrames();
  m.addWallForces();
  m.sumWallLoads();
  m.last_good = m.b;
}

Engine::~Engine() = default;

namespace {

double wallSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The calling thread's CPU time: below the wall time while it waits for a core.
double threadCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

}  // namespace

void Engine::step(long long n) {
  Impl& m = *impl_;
  const bool adapt = m.team.requested() > 1;
  if (adapt) m.team.restart(wallSeconds(), threadCpuSeconds());
  for (long long k = 0; k < n; ++k) {
    // Per-pair forces are kept only for the step a snapshot can see.
    m.record_pair_forces = k + 1 == n;
    m.kickDrift();
    m.moveWalls();
    m.computeForces();
    m.kick();
    m.time += m.dt;
    ++m.steps;
    m.checkState();
    if (adapt) {
      const double now = wallSeconds();
      if (m.team.windowDone(now) && m.team.closeWindow(now, threadCpuSeconds()))
        m.setTeam(m.team.size());
    }
  }
}

void Engine::setTeamSize(int threads) {
  Impl& m = *impl_;
  m.setTeam(std::clamp(threads, 1, std::max(1, m.s.threads)));
}

int Engine::threadsInUse() const {
  return impl_->parallel ? impl_->threads : 1;
}

std::string contentionNote(const Engine::TeamReport& team) {
  if (!team.contended) return "";
  char buf[200];
  if (team.in_use < team.requested)
    std::snprintf(buf, sizeof buf,
                  "another process is competing for the cores: running on %d of %d threads, "
                  "which measured faster",
                  team.in_use, team.requested);
  else
    std::snprintf(buf, sizeof buf,
                  "another process is competing for the cores: the stepping thread had %.0f %% "
                  "of a core",
                  100.0 * team.core_share);
  return buf;
}

Engine::TeamReport Engine::teamReport() const {
  const ThreadTeam& t = impl_->team;
  TeamReport r;
  r.requested = std::max(1, impl_->s.threads);
  r.in_use = threadsInUse();
  r.contended = t.requested() > 1 && t.contended();
  r.core_share = t.lastShare();
  r.windows = t.windows();
  r.contended_windows = t.contendedWindows();
  return r;
}

double Engine::dt() const {
  return impl_->dt;
}
double Engine::time() const {
  return impl_->time;
}
long long Engine::stepCount() const {
  return impl_->steps;
}
const BodyStore& Engine::bodies() const {
  return impl_->b;
}
const BodyStore& Engine::lastGoodState() const {
  return impl_->last_good;
}

void Engine::setFrozen(std::int64_t id, bool frozen) {
  Impl& m = *impl_;
  const std::size_t i = m.b.indexOf(id);
  if (frozen) {
    m.b.flags[i] |= kBodyFrozen;
    m.b.vx[i] = m.b.vy[i] = m.b.vz[i] = m.b.wx[i] = m.b.wy[i] = m.b.wz[i] = 0.0;
    m.lx[i] = m.ly[i] = m.lz[i] = 0.0;
  } else {
    m.b.flags[i] &= static_cast<std::uint8_t>(~kBodyFrozen);
  }
}

void Engine::removeBody(std::int64_t id) {
  Impl& m = *impl_;
  const std::size_t i = m.b.indexOf(id);
  std::vector<std::size_t> which{i};
  if (m.b.fibre[i] >= 0)
    for (std::size_t j = 0; j < m.b.size(); ++j)
      if (m.b.fibre[j] == m.b.fibre[i] && j != i) which.push_back(j);
  for (std::size_t j : which) {
    setFrozen(m.b.id[j], true);
    m.b.flags[j] |= kBodyRemoved;
  }
  m.force_rebuild = true;
}

std::size_t Engine::removeBodiesWhere(
    const std::function<bool(const BodyStore&, std::size_t)>& leaves) {
  const BodyStore& b = impl_->b;
  std::vector<std::int64_t> out;
  for (std::size_t i = 0; i < b.size(); ++i)
    if (!(b.flags[i] & kBodyRemoved) && leaves(b, i)) out.push_back(b.id[i]);
  for (auto id : out)
    if (!(b.flags[b.indexOf(id)] & kBodyRemoved)) removeBody(id);  // else: went with its fibre
  std::size_t gone = 0;
  for (std::size_t i = 0; i < b.size(); ++i)
    gone += (b.flags[i] & kBodyRemoved) != 0;
  return gone;
}

void Engine::setVelocity(std::int64_t id, std::array<double, 3> v, std::array<double, 3> w) {
  Impl& m = *impl_;
  const std::size_t i = m.b.indexOf(id);
  m.b.vx[i] = v[0], m.b.vy[i] = v[1], m.b.vz[i] = v[2];
  m.b.wx[i] = w[0], m.b.wy[i] = w[1], m.b.wz[i] = w[2];
  if (m.b.kind[i] == BodyKind::kClump) {
    const double q[4] = {m.b.qw[i], m.b.qx[i], m.b.qy[i], m.b.qz[i]};
    double wb[3], L[3];
    toBody(q, w.data(), wb);
    const double pib[3] = {wb[0] * m.b.ix[i], wb[1] * m.b.iy[i], wb[2] * m.b.iz[i]};
    toWorld(q, pib, L);
    m.lx[i] = L[0], m.ly[i] = L[1], m.lz[i] = L[2];
  }
}

void Engine::setExternalForce(std::int64_t id, std::array<double, 3> f) {
  Impl& m = *impl_;
  const std::size_t i = m.b.indexOf(id);
  m.efx[i] = f[0], m.efy[i] = f[1], m.efz[i] = f[2];
}

void Engine::setExternalTorque(std::int64_t id, std::array<double, 3> t) {
  Impl& m = *impl_;
  const std::size_t i = m.b.indexOf(id);
  m.etx[i] = t[0], m.ety[i] = t[1], m.etz[i] = t[2];
}

std::size_t Engine::wallCount() const {
  return impl_->walls.size();
}
const WallSpec& Engine::wall(std::size_t i) const {
  return impl_->walls.at(i).spec;
}
void Engine::setWallMotion(std::size_t i, std::array<double, 3> v, std::array<double, 3> w) {
  impl_->walls.at(i).spec.velocity = v;
  impl_->walls.at(i).spec.angular_velocity = w;
}
void Engine::setWallPosition(std::size_t i, std::array<double, 3> position) {
  impl_->walls.at(i).spec.position = position;
}
std::array<double, 3> Engine::wallForce(std::size_t i) const {
  return impl_->walls.at(i).force;
}
std::array<double, 3> Engine::wallTorque(std::size_t i) const {
  return impl_->walls.at(i).torque;
}

double Engine::kineticEnergy() const {
  const Impl& m = *impl_;
  const BodyStore& b = m.b;
  double e = 0.0;
  for (std::size_t i = 0; i < b.size(); ++i) {
    e += 0.5 * b.mass[i] * (b.vx[i] * b.vx[i] + b.vy[i] * b.vy[i] + b.vz[i] * b.vz[i]);
    if (b.kind[i] == BodyKind::kClump) {
      const double q[4] = {b.qw[i], b.qx[i], b.qy[i], b.qz[i]};
      const double L[3] = {m.lx[i], m.ly[i], m.lz[i]};
      double pi[3];
      toBody(q, L, pi);
      e += 0.5 * (pi[0] * pi[0] / b.ix[i] + pi[1] * pi[1] / b.iy[i] + pi[2] * pi[2] / b.iz[i]);
    } else {
      e += 0.5 * b.ix[i] * (b.wx[i] * b.wx[i] + b.wy[i] * b.wy[i] + b.wz[i] * b.wz[i]);
    }
  }
  return e;
}

std::size_t Engine::contactCount() const {
  std::size_t c = 0;
  for (const auto& P : impl_->pairs)
    c += P.touch;
  for (const auto& R : impl_->es_res)
    c += R.touch;
  for (const auto& R : impl_->ss_res)
    c += R.touch;
  return c;
}

double Engine::coordinationNumber() const {
  const BodyStore& b = impl_->b;
  // Particles: every body, except that the nodes of a fibre are one particle.
  std::size_t n = 0;
  for (std::size_t i = 0; i < b.size(); ++i)
    n += !(b.flags[i] & kBodyRemoved) && (b.kind[i] != BodyKind::kFibreNode || b.fibre[i] < 0);
  for (std::size_t f = 0; f < b.fibreCount(); ++f)
    n += b.fibre_bond_count[f] > 0 && !(b.flags[b.bond_a[b.fibre_first_bond[f]]] & kBodyRemoved);
  return n ? 2.0 * static_cast<double>(contactCount()) / static_cast<double>(n) : 0.0;
}

BedProduct Engine::snapshot() const {
  const Impl& m = *impl_;
  BedProduct bed;
  bed.bodies = m.b;
  bed.time = m.time;
  bed.periodic = m.s.periodic;
  for (int k = 0; k < 3; ++k) {
    bed.domain_min[k] = m.s.periodic[k] ? m.s.periodic_lo[k] : 0.0;
    bed.domain_max[k] = m.s.periodic[k] ? m.s.periodic_hi[k] : 0.0;
  }
  for (std::size_t p = 0; p < m.pairs.size(); ++p) {
    const auto& P = m.pairs[p];
    if (!P.touch) continue;
    const auto a = P.a, bb = P.b;
    const auto sh = m.shift(P);
    const double dx = m.ex[bb] + sh[0] - m.ex[a], dy = m.ey[bb] + sh[1] - m.ey[a],
                 dz = m.ez[bb] + sh[2] - m.ez[a];
    const double d = std::sqrt(dx * dx + dy * dy + dz * dz);
    const double n[3] = {dx / d, dy / d, dz / d};
    const double ca = m.e_r[a] - 0.5 * (m.e_r[a] + m.e_r[bb] - d);
    bed.contacts.body_a.push_back(m.e_body[a]);
    bed.contacts.body_b.push_back(m.e_body[bb]);
    bed.contacts.point.push_back({m.ex[a] + n[0] * ca, m.ey[a] + n[1] * ca, m.ez[a] + n[2] * ca});
    // The tangential part is orthogonal to n, so the normal part is (F.n) n.
    const double* f = m.pair_f[p].data();
    const double fn = f[0] * n[0] + f[1] * n[1] + f[2] * n[2];
    const std::array<double, 3> fnv{fn * n[0], fn * n[1], fn * n[2]};
    bed.contacts.normal_force.push_back(fnv);
    bed.contacts.tangential_force.push_back({f[0] - fnv[0], f[1] - fnv[1], f[2] - fnv[2]});
  }
  // Segment contacts: side b is the fibre node nearer the virtual sphere.
  auto addSeg = [&](std::int32_t body_a, std::size_t k, double xi, const Impl::SegResult& R) {
    const std::int32_t node = xi < 0.5 ? m.b.bond_a[k] : m.b.bond_b[k];
    bed.contacts.body_a.push_back(body_a);
    bed.contacts.body_b.push_back(node);
    bed.contacts.point.push_back({R.point[0], R.point[1], R.point[2]});
    const double* f = R.f;
    const double fn = f[0] * R.n[0] + f[1] * R.n[1] + f[2] * R.n[2];
    const std::array<double, 3> fnv{fn * R.n[0], fn * R.n[1], fn * R.n[2]};
    bed.contacts.normal_force.push_back(fnv);
    bed.contacts.tangential_force.push_back({f[0] - fnv[0], f[1] - fnv[1], f[2] - fnv[2]});
  };
  for (std::size_t p = 0; p < m.es_pairs.size(); ++p)
    if (m.es_res[p].touch)
      addSeg(m.e_body[m.es_pairs[p].a], static_cast<std::size_t>(m.es_pairs[p].s), m.es_res[p].xb,
             m.es_res[p]);
  for (std::size_t p = 0; p < m.ss_pairs.size(); ++p)
    if (m.ss_res[p].touch) {
      const std::size_t k1 = static_cast<std::size_t>(m.ss_pairs[p].a);
      addSeg(m.ss_res[p].xa < 0.5 ? m.b.bond_a[k1] : m.b.bond_b[k1],
             static_cast<std::size_t>(m.ss_pairs[p].s), m.ss_res[p].xb, m.ss_res[p]);
    }
  for (const auto& w : m.walls) {
    WallState ws;
    ws.name = w.spec.name;
    ws.shape = w.spec.shape == WallSpec::Shape::kPlane ? "plane"
               : w.spec.shape == WallSpec::Shape::kBox ? "box"
                                                       : "cylinder";
    ws.position = w.spec.position;
    ws.direction = w.spec.direction;
    ws.half_extent = w.spec.half_extent;
    ws.radius = w.spec.radius;
    ws.half_length = w.spec.half_length;
    ws.inside = w.spec.inside;
    ws.force = w.force;
    ws.torque = w.torque;
    bed.walls.push_back(ws);
  }
  return bed;
}

Engine::Stats Engine::stats() const {
  Stats st;
  st.rebuilds = impl_->rebuilds;
  st.pairs = impl_->pairs.size();
  st.elements = impl_->e_body.size();
  st.levels = static_cast<int>(impl_->levels.size());
  st.rebuild_seconds = impl_->rebuild_seconds;
  st.segment_pairs = impl_->es_pairs.size() + impl_->ss_pairs.size();
  st.bonds = impl_->b.bondCount();
  return st;
}

}  // namespace powderbed::dem
