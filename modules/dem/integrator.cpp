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

// The first half kick and the drift, in one pass over the bodies.
void Engine::Impl::kickDrift() {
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

}  // namespace powderbed::dem
