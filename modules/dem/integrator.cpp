// The integrator: velocity Verlet (half kick, drift, forces, half kick); clumps carry
// world angular momentum and turn by the free-rotation update (rigid_rotation.hpp).
#include "engine_impl.hpp"

namespace powderbed::dem {

using engine_detail::elementKey;

namespace {

// Bodies a block holds, and so the clumps it turns together: on the Figure 7 bed about
// half of a block's bodies are clumps, and they fill whole vector registers but the last.
constexpr int kBlock = 32;

// The clumps of a block, gathered for the lane rotations of rigid_rotation.hpp: their
// orientation, world angular momentum and principal moments, with the entries past the
// last clump, up to a whole register, holding a body at rest.
struct ClumpBlock {
  std::size_t body[kBlock];
  int m = 0;
  double q[4][kBlock], L[3][kBlock], I[3][kBlock];

  void gather(const BodyStore& b, const std::vector<double>& lx, const std::vector<double>& ly,
              const std::vector<double>& lz) {
    for (int j = 0; j < m; ++j) {
      const std::size_t i = body[j];
      q[0][j] = b.qw[i], q[1][j] = b.qx[i], q[2][j] = b.qy[i], q[3][j] = b.qz[i];
      L[0][j] = lx[i], L[1][j] = ly[i], L[2][j] = lz[i];
      I[0][j] = b.ix[i], I[1][j] = b.iy[i], I[2][j] = b.iz[i];
    }
    for (int j = m; j < laneEntries(m); ++j) {
      q[0][j] = 1.0, q[1][j] = q[2][j] = q[3][j] = 0.0;
      for (int k = 0; k < 3; ++k)
        L[k][j] = 0.0, I[k][j] = 1.0;
    }
  }
  // The spins of the clumps (updateClumpSpin, on every lane) into b.
  void putSpins(BodyStore& b) const {
    double w[3][kBlock];
    clumpSpins(q, L, I, w, m);
    for (int j = 0; j < m; ++j) {
      const std::size_t i = body[j];
      b.wx[i] = w[0][j], b.wy[i] = w[1][j], b.wz[i] = w[2][j];
    }
  }
};

}  // namespace

void Engine::Impl::setKickFactors() {
  const double h = 0.5 * dt;
  const std::size_t n = b.size();
  kick_m.resize(n), kick_i.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    kick_m[i] = h / b.mass[i];
    kick_i[i] = b.kind[i] == BodyKind::kClump ? 0.0 : h / b.ix[i];
  }
  kick_ready = true;
}

void Engine::Impl::kick() {
  if (!kick_ready) setKickFactors();
  forEach(b.size(), [&](std::size_t i) {
    if (b.flags[i] & kBodyFrozen) return;
    halfKick(i);
    if (b.kind[i] == BodyKind::kClump) updateClumpSpin(i);
  });
}

// The first half kick and the drift, in one pass over the bodies, in blocks: the clumps of a
// block then turn together (freeRotations), a vector register of clumps at a time, so that
// their rotations, each a chain of five dependent sub-rotations, overlap in the core. Each
// body's arithmetic is the same as one body at a time (halfKick, toBody, freeRotation,
// toWorld, updateClumpSpin).
void Engine::Impl::kickDrift() {
  if (!kick_ready) setKickFactors();
  forEachBlock(b.size(), kBlock, [&](std::size_t begin, std::size_t end) {
    ClumpBlock c;
    for (std::size_t i = begin; i < end; ++i) {
      if (b.flags[i] & kBodyFrozen) continue;
      halfKick(i);
      b.px[i] += dt * b.vx[i], b.py[i] += dt * b.vy[i], b.pz[i] += dt * b.vz[i];
      if (b.kind[i] == BodyKind::kClump) c.body[c.m++] = i;
    }
    if (c.m == 0) return;
    c.gather(b, lx, ly, lz);
    double pi[3][kBlock], inv[3][kBlock];
    rotateLanes(c.q, c.L, pi, c.m, true);
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < c.m; j += lanes::kLanes)
        lanes::store(&inv[k][j], lanes::splat(1.0) / lanes::load(&c.I[k][j]));
    freeRotations(c.q, pi, inv, c.m, dt);
    rotateLanes(c.q, pi, c.L, c.m, false);
    for (int j = 0; j < c.m; ++j) {
      const std::size_t i = c.body[j];
      b.qw[i] = c.q[0][j], b.qx[i] = c.q[1][j], b.qy[i] = c.q[2][j], b.qz[i] = c.q[3][j];
      lx[i] = c.L[0][j], ly[i] = c.L[1][j], lz[i] = c.L[2][j];
    }
    c.putSpins(b);
  });
}

}  // namespace powderbed::dem
