// The integrator: velocity Verlet (half kick, drift, forces, half kick); clumps carry
// world angular momentum and turn by the free-rotation update (rigid_rotation.hpp).
#include "engine_impl.hpp"

namespace powderbed::dem {

using engine_detail::elementKey;

void Engine::Impl::kick() {
  forEach(b.size(), [&](std::size_t i) {
    if (b.flags[i] & kBodyFrozen) return;
    halfKick(i, 0.5 * dt);
    if (b.kind[i] == BodyKind::kClump) updateClumpSpin(i);
  });
}

// The first half kick and the drift, in one pass over the bodies, in blocks: the clumps of a
// block then turn together (freeRotations), so that their rotations, each a chain of five
// dependent sub-rotations, overlap in the core. Each body's arithmetic is the same as one
// body at a time.
void Engine::Impl::kickDrift() {
  constexpr int kBlock = 8;
  forEachBlock(b.size(), kBlock, [&](std::size_t begin, std::size_t end) {
    std::size_t clump[kBlock];
    int m = 0;
    for (std::size_t i = begin; i < end; ++i) {
      if (b.flags[i] & kBodyFrozen) continue;
      halfKick(i, 0.5 * dt);
      b.px[i] += dt * b.vx[i], b.py[i] += dt * b.vy[i], b.pz[i] += dt * b.vz[i];
      if (b.kind[i] == BodyKind::kClump) clump[m++] = i;
    }
    if (m == 0) return;
    double q[4][kBlock], pi[3][kBlock], inv[3][kBlock];
    for (int j = 0; j < m; ++j) {
      const std::size_t i = clump[j];
      const double qi[4] = {b.qw[i], b.qx[i], b.qy[i], b.qz[i]};
      const double L[3] = {lx[i], ly[i], lz[i]};
      double p[3];
      toBody(qi, L, p);
      for (int k = 0; k < 4; ++k)
        q[k][j] = qi[k];
      for (int k = 0; k < 3; ++k)
        pi[k][j] = p[k];
      inv[0][j] = 1.0 / b.ix[i], inv[1][j] = 1.0 / b.iy[i], inv[2][j] = 1.0 / b.iz[i];
    }
    freeRotations(q, pi, inv, m, dt);
    for (int j = 0; j < m; ++j) {
      const std::size_t i = clump[j];
      const double qi[4] = {q[0][j], q[1][j], q[2][j], q[3][j]};
      const double p[3] = {pi[0][j], pi[1][j], pi[2][j]};
      double Lw[3];
      b.qw[i] = qi[0], b.qx[i] = qi[1], b.qy[i] = qi[2], b.qz[i] = qi[3];
      toWorld(qi, p, Lw);
      lx[i] = Lw[0], ly[i] = Lw[1], lz[i] = Lw[2];
      updateClumpSpin(i);
    }
  });
}

}  // namespace powderbed::dem
