// Pair contacts: Hertz-Mindlin-DMT forces per Verlet pair (hertz_mindlin_batch.hpp, several
// contacts per instruction) and the per-body gather in pair order that makes every thread
// count give the same bits.
#include "engine_impl.hpp"
#include "hertz_mindlin_batch.hpp"

namespace powderbed::dem {

using engine_detail::elementKey;

void Engine::Impl::pairForces() {
  const std::size_t np = pl.pairs.size();
  const bool cohesion = s.cohesion;
  const double h = dt;
  const ElementState* E = el.es.data();
  const double Lx = box_len[0], Ly = box_len[1], Lz = box_len[2];
  // The touching pairs of a chunk, kLanes at a time: the contact law on a batch
  // (hertz_mindlin_batch.hpp), then each pair's results added in pair order.
  auto forces = [&](std::size_t c0, const std::uint32_t* hit, const double* hx, const double* hy,
                    const double* hz, const double* h2, std::size_t m) {
    constexpr int L = ContactBatch::kLanes;
    ContactBatch cb;
    for (std::size_t g = 0; g < m; g += L) {
      const int lanes = static_cast<int>(std::min<std::size_t>(L, m - g));
      for (int k = 0; k < L; ++k) {
        const std::size_t j = g + static_cast<std::size_t>(k < lanes ? k : 0);
        const Pair& P = pl.pairs[c0 + hit[j]];
        const ElementState& A = E[P.a];
        const ElementState& B = E[P.b];
        cb.dx[k] = hx[j], cb.dy[k] = hy[j], cb.dz[k] = hz[j], cb.d2[k] = h2[j];
        cb.ra[k] = A.r, cb.rb[k] = B.r;
        cb.oax[k] = A.ox, cb.oay[k] = A.oy, cb.oaz[k] = A.oz;
        cb.obx[k] = B.ox, cb.oby[k] = B.oy, cb.obz[k] = B.oz;
        cb.vax[k] = A.vx, cb.vay[k] = A.vy, cb.vaz[k] = A.vz;
        cb.wax[k] = A.wx, cb.way[k] = A.wy, cb.waz[k] = A.wz;
        cb.vbx[k] = B.vx, cb.vby[k] = B.vy, cb.vbz[k] = B.vz;
        cb.wbx[k] = B.wx, cb.wby[k] = B.wy, cb.wbz[k] = B.wz;
        cb.r_eff[k] = P.r_eff, cb.m_eff[k] = P.m_eff;
        cb.setMaterial(k, *P.mp);
        cb.setHistory(k, P.touch != 0, P.ux, P.uy, P.uz);
      }
      hertzMindlinBatch(cb, h, cohesion);
      for (int k = 0; k < lanes; ++k) {
        const std::size_t p = c0 + hit[g + static_cast<std::size_t>(k)];
        Pair& P = pl.pairs[p];
        P.ux = cb.ux[k], P.uy = cb.uy[k], P.uz = cb.uz[k];
        P.touch = 1;
        PairForce F;
        F.f[0] = cb.fx[k], F.f[1] = cb.fy[k], F.f[2] = cb.fz[k];
        F.ta[0] = cb.tax[k], F.ta[1] = cb.tay[k], F.ta[2] = cb.taz[k];
        F.tb[0] = cb.tbx[k], F.tb[1] = cb.tby[k], F.tb[2] = cb.tbz[k];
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
      }
    }
  };
  // Chunk by chunk: a distance pass over the chunk's pairs (squared distance first: many
  // Verlet pairs do not touch) that lists the touching ones, then the forces of those in
  // pair order. The force pass then has no branch on touching to mispredict, and the
  // long dependency chains of consecutive contacts overlap in the core. Each pair's
  // arithmetic, and the order in which the bodies add their forces, are as one pair at a
  // time: the same bits.
  // The pairs come in the order of side a, so a's state streams from memory while b's is
  // read at random: its two cache lines are asked for a few pairs ahead (perf put a
  // quarter of this loop's time on that load), and the sums of the bodies that touch are
  // asked for before the force pass.
  auto run = [&](std::size_t lo, std::size_t hi) {
    constexpr std::size_t kAhead = 8, kChunk = 32;
    std::uint32_t hit[kChunk];
    double hx[kChunk], hy[kChunk], hz[kChunk], h2[kChunk];
    for (std::size_t c0 = lo; c0 < hi; c0 += kChunk) {
      const std::size_t c1 = std::min(hi, c0 + kChunk);
      std::size_t m = 0;
      for (std::size_t p = c0; p < c1; ++p) {
        if (p + kAhead < hi) {
          const std::int32_t nb = pl.pairs[p + kAhead].b;
          const char* q = reinterpret_cast<const char*>(&E[nb]);
          __builtin_prefetch(q);
          __builtin_prefetch(q + 64);
        }
        Pair& P = pl.pairs[p];
        const ElementState& A = E[P.a];
        const ElementState& B = E[P.b];
        const double dx = B.x + P.ix * Lx - A.x;
        const double dy = B.y + P.iy * Ly - A.y;
        const double dz = B.z + P.iz * Lz - A.z;
        const double d2 = dx * dx + dy * dy + dz * dz;
        const double reach = A.r + B.r;
        const bool apart = d2 >= reach * reach;
        // Listed without a branch (whether a pair touches is a coin toss for the branch
        // predictor): every pair is written at the end of the list, and only the touching
        // ones move the end on.
        hit[m] = static_cast<std::uint32_t>(p - c0);
        hx[m] = dx, hy[m] = dy, hz[m] = dz, h2[m] = d2;
        m += apart ? 0 : 1;
        __builtin_prefetch(&acc[el.e_body[P.b]], 1);
        if (apart && P.touch) {  // rare: a contact that has just come apart
          P.touch = 0;
          P.ux = P.uy = P.uz = 0.0;
          if (parallel && (P.shared_a || P.shared_b)) pl.pforce[p].touch = 0;
        }
      }
      forces(c0, hit, hx, hy, hz, h2, m);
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
