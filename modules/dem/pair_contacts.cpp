// Pair contacts: Hertz-Mindlin-DMT forces per Verlet pair (hertz_mindlin.hpp) and the
// per-body gather in pair order that makes every thread count give the same bits.
#include "engine_impl.hpp"

namespace powderbed::dem {

using engine_detail::elementKey;

void Engine::Impl::pairForces() {
  const std::size_t np = pl.pairs.size();
  const bool cohesion = s.cohesion;
  const double h = dt;
  const ElementState* E = el.es.data();
  const double Lx = box_len[0], Ly = box_len[1], Lz = box_len[2];
  auto one = [&](std::size_t p) {
    Pair& P = pl.pairs[p];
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
        if (parallel && (P.shared_a || P.shared_b)) pl.pforce[p].touch = 0;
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
    const double va[3] = {A.vx, A.vy, A.vz}, wa[3] = {A.wx, A.wy, A.wz};
    const double vb[3] = {B.vx, B.vy, B.vz}, wb[3] = {B.wx, B.wy, B.wz};
    double pa[3], pb[3];
    pointVelocity(va, wa, arm_a, pa);
    pointVelocity(vb, wb, arm_b, pb);
    const double vrel[3] = {pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]};
    double u[3] = {P.ux, P.uy, P.uz};
    if (!P.touch) u[0] = u[1] = u[2] = 0.0;
    const ContactForce f =
        hertzMindlinForce(n, overlap, vrel, P.r_eff, P.m_eff, *P.mp, h, cohesion, u);
    P.ux = u[0], P.uy = u[1], P.uz = u[2];
    P.touch = 1;
    PairForce F;
    F.f[0] = f.f[0], F.f[1] = f.f[1], F.f[2] = f.f[2];
    momentOf(arm_a, f.f, F.ta);
    reactionMomentOf(arm_b, f.f, F.tb);
    if (P.mp->rolling_friction > 0.0) {
      addRollingTorque(P.mp->rolling_friction, P.r_eff, f.elastic, n, wa, wb, F.ta, F.tb);
    }
    if (pl.record_pair_forces) pl.pair_f[p] = {F.f[0], F.f[1], F.f[2]};
    if (P.shared_a || P.shared_b) {
      F.touch = 1;
      pl.pforce[p] = F;  // summed for the shared side by gatherShared()
    }
    // The sides this thread owns: add in pair order straight away.
    const std::int32_t ia = el.e_body[P.a], ib = el.e_body[P.b];
    if (!P.shared_a) {
      acc[ia].fx += F.f[0], acc[ia].fy += F.f[1], acc[ia].fz += F.f[2];
      acc[ia].tx += F.ta[0], acc[ia].ty += F.ta[1], acc[ia].tz += F.ta[2];
    }
    if (!P.shared_b) {
      acc[ib].fx -= F.f[0], acc[ib].fy -= F.f[1], acc[ib].fz -= F.f[2];
      acc[ib].tx += F.tb[0], acc[ib].ty += F.tb[1], acc[ib].tz += F.tb[2];
    }
  };
  // The pairs come in the order of side a, so a's state streams from memory while b's is
  // read at random: its two cache lines are asked for a few pairs ahead (perf put a
  // quarter of this loop's time on that load).
  auto run = [&](std::size_t lo, std::size_t hi) {
    constexpr std::size_t kAhead = 8;
    for (std::size_t p = lo; p < hi; ++p) {
      if (p + kAhead < hi) {
        const std::int32_t nb = pl.pairs[p + kAhead].b;
        const char* q = reinterpret_cast<const char*>(&E[nb]);
        __builtin_prefetch(q);
        __builtin_prefetch(q + 64);
        __builtin_prefetch(&acc[el.e_body[nb]], 1);
      }
      one(p);
    }
  };
  if (parallel) {
#pragma omp parallel num_threads(threads)
    {
      const int t = omp_get_thread_num();
      run(blockStart(np, t), blockStart(np, t + 1));
    }
  } else {
    run(0, np);
  }
}

// Gravity and external forces: where every body's sum starts.
void Engine::Impl::initForces() {
  const double g[3] = {s.gravity[0], s.gravity[1], s.gravity[2]};
  forEach(b.size(), [&](std::size_t i) {
    const double m = b.mass[i];
    acc[i].fx = m * g[0] + efx[i], acc[i].fy = m * g[1] + efy[i], acc[i].fz = m * g[2] + efz[i];
    acc[i].tx = etx[i], acc[i].ty = ety[i], acc[i].tz = etz[i];
  });
}

// Shared bodies add their touching pairs' forces, in pair order.
void Engine::Impl::gatherShared() {
  forEach(pl.shared_bodies.size(), [&](std::size_t k) {
    const std::size_t i = static_cast<std::size_t>(pl.shared_bodies[k]);
    double F[3] = {acc[i].fx, acc[i].fy, acc[i].fz}, T[3] = {acc[i].tx, acc[i].ty, acc[i].tz};
    for (std::int32_t r = pl.bp_first[i]; r < pl.bp_first[i + 1]; ++r) {
      const std::int32_t ref = pl.bp_ref[r];
      const PairForce& pf = pl.pforce[static_cast<std::size_t>(ref >> 1)];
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

}  // namespace powderbed::dem
