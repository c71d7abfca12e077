// The DEM engine's state and its parts, private to the engine (modules/dem/*.cpp): one
// struct, Engine::Impl, whose jobs live in one file each, as docs/dem-engine.md has one
// section each. The hot per-pair and per-element helpers stay inline here, where every
// part's loops can inline them.
#pragma once

#include <omp.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <sstream>
#include <vector>

#include "contact_frame.hpp"
#include "dem/engine.hpp"
#include "fibre_bond.hpp"
#include "hertz_mindlin.hpp"
#include "powderbed/geometry.hpp"
#include "rigid_rotation.hpp"
#include "thread_team.hpp"
#include "wall_geometry.hpp"

namespace powderbed::dem {

namespace engine_detail {

inline std::uint64_t elementKey(std::int64_t body_id, int member) {
  return (static_cast<std::uint64_t>(body_id) << 16) | static_cast<std::uint64_t>(member);
}

struct PairKey {
  std::uint64_t a, b;
  bool operator<(const PairKey& o) const { return a < o.a || (a == o.a && b < o.b); }
  bool operator==(const PairKey& o) const { return a == o.a && b == o.b; }
};

}  // namespace engine_detail

struct Engine::Impl {
  using PairKey = engine_detail::PairKey;

  // ---- state -------------------------------------------------------------------

  BodyStore b;
  MaterialTable mats;
  EngineSettings s;
  double dt = 0.0, time = 0.0, skin = 0.0;
  long long steps = 0, rebuilds = 0;
  int threads = 1;        // the team now: settings.threads, or fewer (see team)
  bool parallel = false;  // threads > 1 and enough bodies to pay for a parallel region
  ThreadTeam team{1};     // fewer threads while another process competes for the cores
  bool coresAnswer(int size) const;  // the team's quick check: do `size` threads get cores?
  int largestAnswering() const;      // the largest team that does (1 needs no check)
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

  // What the pair loop reads of both elements, in one 128-byte record each: position,
  // radius, the body's velocity and spin, and the element's offset from the body's centre
  // of mass. Two cache lines per element instead of one per field. The spare slots hold
  // the position at the last rebuild (x0, y0, z0), which the element placement of every
  // step compares with: the same lines it writes, not three more arrays.
  struct alignas(64) ElementState {
    double x, y, z, r;
    double vx, vy, vz, x0;
    double wx, wy, wz, y0;
    double ox, oy, oz, z0;
  };
  // Elements (contact spheres), contiguous per body (neighbour_list.cpp builds them).
  struct Elements {
    std::vector<std::int32_t> e_body, e_member, e_level;
    std::vector<double> e_ox, e_oy, e_oz, e_r;  // body-frame offset, radius
    std::vector<ElementState> es;               // world position, motion, x0 at the last rebuild
    std::vector<std::uint64_t> e_key;
    std::vector<std::uint64_t> e_key_old_;  // at the last rebuild (history by keys)
    std::vector<std::int32_t> body_e_first, body_e_count;
    std::vector<std::uint8_t> e_skip;
  };
  Elements el;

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
  // The pair list (neighbour_list.cpp builds it, pair_contacts.cpp runs it).
  struct PairList {
    std::vector<Pair> pairs;
    std::vector<PairForce> pforce;              // with threads: pairs with a shared body
    std::vector<std::array<double, 3>> pair_f;  // every pair's force, for snapshots
    bool record_pair_forces = true;             // on for the last step of each step(n) call
    // Body -> its pair refs (2 p for side a, 2 p + 1 for side b), in pair order: every
    // body sums its contacts in pair order, on one thread or many.
    std::vector<std::int32_t> bp_first, bp_ref;
    // With threads, the pair list is cut into one block per thread. A body all of whose
    // pairs lie in one block is that block's thread's alone, and it adds its forces there
    // directly, in pair order. A body with pairs in several blocks ("shared") gets them
    // through pforce, summed afterwards in pair order. Either way every body sums its
    // pairs in pair order, so one thread and many give the same bits.
    std::vector<std::int32_t> shared_bodies;
    // Block t is pairs [block_start[t], block_start[t + 1]). The cut balances estimated
    // work (a touching pair costs about four times a pair that only checks its distance);
    // where it falls never changes the results, only who computes what.
    std::vector<std::size_t> block_start;
    std::vector<std::vector<std::int32_t>> thread_pairs;  // candidates found per thread
  };
  PairList pl;

  // Walls.
  struct WallState {
    WallSpec spec;
    std::array<double, 4> q{1, 0, 0, 0};  // orientation of the wall frame
    std::array<double, 3> force{}, torque{};
  };
  // Watched wall groups (Engine::watchLoads): sums since the last resetLoads().
  struct LoadWatch {
    std::vector<std::size_t> walls;
    long long steps = 0;
    double f[3] = {0, 0, 0}, t[3] = {0, 0, 0}, magnitude = 0, peak = 0;
  };
  // The walls and their contacts (walls.cpp).
  struct WallSet {
    std::vector<WallState> walls;
    std::vector<WallFrame> wall_frames;  // world-frame geometry, refreshed every step
    std::vector<LoadWatch> load_watches;
    // Which walls each element may touch (bit w for wall w): those within its radius
    // plus the skin when last refreshed. Refreshed after every neighbour rebuild and
    // whenever a wall has moved half a skin since; a wall that turns (other than a
    // cylinder about its own axis), and every wall past the 64th, is near every element.
    // Skipping the others skips only contacts that cannot exist: the same bits either way.
    std::vector<std::uint64_t> e_wall_near;
    // The same as a list, refreshed with it: the (element, wall) pairs within reach, in
    // the order of body, element and wall, and the bodies that have any (wn_bodies, with
    // their entries [wn_start[q], wn_start[q + 1])). The wall loops visit only these:
    // every touching pair is among them, and each body sums its walls in the order it did.
    std::vector<std::int32_t> wn_elem, wn_wall, wn_bodies, wn_start;
    std::vector<std::array<double, 3>> wall_pos_at_near;
    bool wall_near_valid = false;
    std::vector<double> w_ux, w_uy, w_uz;  // per (element, wall) tangential history
    std::vector<double> w_f, w_t;          // per (element, wall) force, torque on the wall (x3)
    std::vector<std::uint8_t> w_touch;     // per (element, wall): touched at the last step
  };
  WallSet wl;
  void accumulateLoads();
  bool wallNearStale() const;
  void refreshWallNear();

  // Neighbour grid levels.
  struct Level {
    double rmax = 0.0;
    std::array<double, 3> lo{}, cell{};
    std::array<int, 3> n{};
    std::vector<std::int32_t> start, items;
  };
  struct Grid {
    std::vector<Level> levels;
    std::vector<double> wx_, wy_, wz_;  // wrapped element positions at rebuild
    std::vector<int> nx_, ny_, nz_;     // image counts of elements at rebuild
  };
  Grid grid;

  BodyStore last_good;
  long long last_good_step = 0;
  double max_initial_overlap = 0.0;

  double rebuild_seconds = 0.0;
  Engine::Stats::Phases phases;  // wall time per part of the steps (Engine::Stats)

  bool force_rebuild = false;

  // ---------------------------------------------------------------------------
  // Flexible fibres. Each bond of the store is a segment: a bond (Eqs. 9, 12) between
  // its two nodes, and a capsule of the fibre radius for contacts, which go through a
  // virtual sphere at the closest point of the axis (Eqs. 10-11). Segment pairs are
  // found at every neighbour rebuild on a hash grid into which elements and segments
  // enter by their bounding boxes; distances use the minimum image, so a fibre may lie
  // across a periodic boundary.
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
  // What the segment contacts read of a segment, refreshed at the start of every
  // segmentForces() from the nodes (segment(): node a's position and the minimum-image
  // axis, the same arithmetic): one cache line per segment instead of six, one per node
  // coordinate. Its radius and material are node a's; `index` is seg_index.
  struct alignas(64) SegGeom {
    double ax, ay, az, r;
    double dx, dy, dz;
    std::int32_t mat, index;
  };
  // The fibres' bonds and segment contacts (fibres.cpp).
  struct FibreSet {
    std::vector<BondStiffness> bond_k;
    std::vector<BondState> bond_st;
    std::vector<BondLoad> bond_load;
    std::vector<std::int32_t> seg_index;  // position of the bond in its fibre
    // Each fibre's bonds are in a row and join only that fibre's nodes (setupBonds()):
    // bondForces() may then add the loads of different fibres on different threads.
    bool own_nodes = false;
    std::vector<SegPair> es_pairs, ss_pairs;
    std::vector<SegResult> es_res, ss_res;
    std::vector<SegGeom> sg;
    std::vector<std::uint64_t> seg_key_old_;
    // The segment search's scratch, kept from rebuild to rebuild: fresh vectors of these
    // sizes were fresh pages, and their faults 4.5 % of a one-thread composite step.
    struct SearchScratch {
      std::vector<std::array<long long, 6>> range;
      std::vector<std::array<double, 6>> box, entry_box;
      std::vector<std::size_t> first;
      std::vector<std::pair<std::uint64_t, std::int32_t>> entries;
      std::vector<std::vector<SegPair>> es_part, ss_part;
      std::vector<std::vector<std::pair<std::int32_t, std::int32_t>>> es_c, ss_c;
    } search;
  };
  FibreSet fib;
  void updateSegmentGeometry();

  // ---- hot helpers, inline for every part's loops ------------------------------

  std::array<double, 3> shift(const Pair& P) const {
    return {P.ix * box_len[0], P.iy * box_len[1], P.iz * box_len[2]};
  }
  std::size_t blockStart(std::size_t, int t) const {
    return pl.block_start[static_cast<std::size_t>(t)];
  }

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

  // Runs f(begin, end) over [0, n) in blocks of `block` indices, the blocks shared out as
  // forEach shares out indices (static halves: each thread gets nearly the same bodies).
  template <class F>
  void forEachBlock(std::size_t n, std::size_t block, F&& f) const {
    const std::size_t blocks = (n + block - 1) / block;
    if (parallel) {
#pragma omp parallel for schedule(static) num_threads(threads)
      for (std::size_t k = 0; k < blocks; ++k)
        f(k * block, std::min(n, (k + 1) * block));
    } else {
      for (std::size_t k = 0; k < blocks; ++k)
        f(k * block, std::min(n, (k + 1) * block));
    }
  }

  double wrap(double x, int axis, int& image) const {
    const double lo = s.periodic_lo[axis], L = box_len[axis];
    const double k = std::floor((x - lo) / L);
    image = static_cast<int>(k);
    double w = x - k * L;
    if (w >= lo + L) w -= L, ++image;  // round-off at the upper edge
    return w;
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

  // An offset shorter than a quarter of the box is its own minimum image (the rounded
  // quotient is 0): the test spares the division for every segment and pair offset.
  inline void minImage(double d[3]) const {
    for (int k = 0; k < 3; ++k)
      if (s.periodic[k] && std::abs(d[k]) > 0.25 * box_len[k])
        d[k] -= box_len[k] * std::nearbyint(d[k] / box_len[k]);
  }
  // The image of offset x nearest to offset c (the offset of a segment's midpoint from its
  // node a): the image of an element or segment nearest to the segment's midpoint, not to
  // its node a. Two bodies in contact are within h + reach of the midpoint (h: half the
  // segment), so this picks the touching image whenever h + reach < L / 2 on the axis
  // (Engine checks that at every rebuild); from node a the bound was the whole segment,
  // and a long segment across a narrow box met the other's wrong image. Where no shift is
  // needed, or both references give the same one, x comes out exactly as before.
  inline void minImageAbout(double x[3], const double c[3]) const {
    for (int k = 0; k < 3; ++k)
      if (s.periodic[k]) {
        const double t = x[k] - c[k];
        if (std::abs(t) > 0.25 * box_len[k]) x[k] -= box_len[k] * std::nearbyint(t / box_len[k]);
      }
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
           static_cast<std::uint64_t>(fib.seg_index[k]);
  }

  // Segment k from its record (updateSegmentGeometry()): the same values as segment().
  inline void segmentOf(const SegGeom& G, double A[3], double d[3]) const {
    A[0] = G.ax, A[1] = G.ay, A[2] = G.az;
    d[0] = G.dx, d[1] = G.dy, d[2] = G.dz;
  }
  // Segment k's record from the nodes as they are now (updateSegmentGeometry() keeps one
  // per segment for the contact loops; the neighbour rebuild makes them on the spot).
  SegGeom segmentGeometry(std::size_t k) const {
    double A[3], d[3];
    segment(k, A, d);
    SegGeom G;
    G.ax = A[0], G.ay = A[1], G.az = A[2];
    G.dx = d[0], G.dy = d[1], G.dz = d[2];
    const int i = b.bond_a[k];
    G.r = b.radius[i];
    G.mat = b.material[i];
    G.index = fib.seg_index[k];
    return G;
  }
  // Element e against segment G, in the frame of the segment's node a (the image nearest
  // to the segment's midpoint):
  // A, the axis d, the element's centre X, and the parameter of the closest axis point.
  inline double elementOnSegment(std::size_t e, const SegGeom& G, double A[3], double d[3],
                                 double X[3]) const {
    segmentOf(G, A, d);
    // es[e] holds ex, ey, ez too, in the cache line that has the radius.
    const ElementState& E = el.es[e];
    X[0] = E.x - A[0], X[1] = E.y - A[1], X[2] = E.z - A[2];
    const double mid[3] = {0.5 * d[0], 0.5 * d[1], 0.5 * d[2]};
    minImageAbout(X, mid);
    return closestParameterOnSegment({0, 0, 0}, {d[0], d[1], d[2]}, {X[0], X[1], X[2]});
  }
  // Segments G1 and G2 in the frame of G1's node a: A1, d1, G2's start `off` (the image
  // whose midpoint is nearest to G1's) and d2, and the closest points of the two axes.
  inline SegmentClosest segmentsClosest(const SegGeom& G1, const SegGeom& G2, double A1[3],
                                        double d1[3], double off[3], double d2[3]) const {
    double A2[3];
    segmentOf(G1, A1, d1);
    segmentOf(G2, A2, d2);
    off[0] = A2[0] - A1[0], off[1] = A2[1] - A1[1], off[2] = A2[2] - A1[2];
    // G2's midpoint nearest to G1's: off + d2 / 2 - d1 / 2 in its minimum image.
    const double mid[3] = {0.5 * (d1[0] - d2[0]), 0.5 * (d1[1] - d2[1]), 0.5 * (d1[2] - d2[2])};
    minImageAbout(off, mid);
    return closestPointsOnSegments({0, 0, 0}, {d1[0], d1[1], d1[2]}, {off[0], off[1], off[2]},
                                   {off[0] + d2[0], off[1] + d2[1], off[2] + d2[2]});
  }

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

  void updateClumpSpin(std::size_t i) {
    const double q[4] = {b.qw[i], b.qx[i], b.qy[i], b.qz[i]};
    const double L[3] = {lx[i], ly[i], lz[i]};
    double pi[3], w[3];
    toBody(q, L, pi);
    const double wb[3] = {pi[0] / b.ix[i], pi[1] / b.iy[i], pi[2] / b.iz[i]};
    toWorld(q, wb, w);
    b.wx[i] = w[0], b.wy[i] = w[1], b.wz[i] = w[2];
  }

  // Half a kick (h = dt / 2) for body i: v and the spin (clumps: their angular momentum
  // L). Its quotients h / m and h / I are the ones the kick used to divide out every time
  // (kick_m, kick_i: mass, inertia and dt never change in a run; sortBodies() reorders the
  // bodies and drops them): the same bits, without two divisions per body and half step
  // (perf put a tenth of the kick-drift loop's samples on one waiting for its quotient).
  std::vector<double> kick_m, kick_i;
  bool kick_ready = false;
  void setKickFactors();
  inline void halfKick(std::size_t i) {
    const double h = 0.5 * dt;
    const double im = kick_m[i];
    b.vx[i] += acc[i].fx * im, b.vy[i] += acc[i].fy * im, b.vz[i] += acc[i].fz * im;
    if (b.kind[i] == BodyKind::kClump) {
      lx[i] += h * acc[i].tx, ly[i] += h * acc[i].ty, lz[i] += h * acc[i].tz;
    } else {
      const double ii = kick_i[i];
      b.wx[i] += acc[i].tx * ii, b.wy[i] += acc[i].ty * ii, b.wz[i] += acc[i].tz * ii;
    }
  }

  // ---- engine.cpp: the force sequence of a step
  void contactForces();
  void computeForces();

  // ---- neighbour_list.cpp: elements, re-sort, multi-level grid, Verlet pairs, thread blocks
  void buildElements();
  bool updateElementPositions();  // true: an element moved more than half the skin
  void sortBodies();
  void setupLevels();
  void rebuild();
  void rebuildLists();
  void pairConstants(Pair& P) const;
  void indexPairs();
  void cutBlocks();
  void setTeam(int t);
  void classifyShared();
  void findPartners(std::int32_t a, std::vector<std::int32_t>& out) const;
  bool needsRebuild(bool moved);

  // ---- pair_contacts.cpp: sphere and clump-member pairs (Eqs. 3-6) and the ordered gather
  void pairForces();
  void initForces();
  void gatherShared();

  // ---- walls.cpp: planes, boxes and cylinders with prescribed motion
  void elementWallForce(std::size_t e, std::size_t w, double sf[3], double st[3]);
  void clearWallContact(std::size_t k);
  // Element e of body i touching wall W (contact c): the arm from the body's centre and
  // from the wall's position to the contact point, and the wall's velocity there minus
  // the body's (the contact law's vrel). elementWallForce() and rollingFreely() share it.
  struct WallPoint {
    double arm[3], rw[3], vrel[3];
  };
  WallPoint wallPoint(std::size_t e, std::int32_t i, const WallSpec& W, const double p[3],
                      const WallContact& c) const {
    WallPoint q;
    const double ca = el.e_r[e] - c.overlap;
    const double cp[3] = {p[0] + c.normal[0] * ca, p[1] + c.normal[1] * ca,
                          p[2] + c.normal[2] * ca};
    q.arm[0] = cp[0] - b.px[i], q.arm[1] = cp[1] - b.py[i], q.arm[2] = cp[2] - b.pz[i];
    const double v[3] = {b.vx[i], b.vy[i], b.vz[i]}, w_body[3] = {b.wx[i], b.wy[i], b.wz[i]};
    double va[3], vw[3];
    pointVelocity(v, w_body, q.arm, va);
    q.rw[0] = cp[0] - W.position[0], q.rw[1] = cp[1] - W.position[1],
    q.rw[2] = cp[2] - W.position[2];
    pointVelocity(W.velocity.data(), W.angular_velocity.data(), q.rw, vw);
    for (int k = 0; k < 3; ++k)
      q.vrel[k] = vw[k] - va[k];
    return q;
  }
  void sumWallLoads();
  void refreshWallFrames();
  void addWallForces();
  void moveWalls();

  // ---- fibres.cpp: bonds (Eqs. 9, 12) and segment contacts through virtual spheres (Eqs. 10-11)
  void setupBonds();
  void rebuildSegmentPairs();
  void segmentForces();
  template <class Batch>
  static void storeLane(const Batch& cb, int k, const double ca[3], SegPair& P, SegResult& R);
  void bondForces();

  // ---- integrator.cpp: velocity Verlet, clumps by their angular momentum
  void kick();
  void kickDrift();

  // ---- rolling_bodies.cpp: particles that roll freely on walls
  /// Per body, 1 where its particle (a fibre as a whole) rolls as one sphere (not a clump
  /// of several), touches no other particle, touches a wall (none with rolling
  /// resistance), and at every wall contact moves with the wall's surface to within
  /// `slip` (m/s): rolling, neither sliding nor bouncing.
  std::vector<std::uint8_t> rollingFreely(double slip) const;

  // ---- state_check.cpp: NaN and runaway speed, the last good state
  void checkState();

  // ---- engine_state.cpp: the state beyond the bodies, taken and resumed
  bool resumed_exactly = false;
  bool matchesExactly(const EngineState& st) const;
  void restoreExact(const EngineState& st);
  void restoreKeyed(const EngineState& st);
  static std::vector<Pair> pairsOf(const EngineState& st);
  static void setBond(BondState& B, const double* v);
};

}  // namespace powderbed::dem
