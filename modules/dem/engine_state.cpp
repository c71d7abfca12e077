// The engine's state beyond the bodies (powderbed/engine_state.hpp): taken by state(),
// taken up exactly by the constructor when it belongs to the same bodies, walls and
// time step, or else carried over as contact history by keys.
#include <algorithm>

#include "engine_impl.hpp"

namespace powderbed::dem {

using engine_detail::elementKey;

// The state's Verlet pairs as the engine's (the constants are set by the caller).
std::vector<Engine::Impl::Pair> Engine::Impl::pairsOf(const EngineState& st) {
  const std::size_t np = st.pair_touch.size();
  std::vector<Pair> out(np, Pair{});
  const bool images = st.pair_image.size() == 3 * np;
  for (std::size_t q = 0; q < np; ++q) {
    auto& P = out[q];
    P.a = st.pair_elements[2 * q];
    P.b = st.pair_elements[2 * q + 1];
    P.touch = st.pair_touch[q];
    if (images)
      P.ix = st.pair_image[3 * q], P.iy = st.pair_image[3 * q + 1], P.iz = st.pair_image[3 * q + 2];
    P.ux = st.pair_history[3 * q];
    P.uy = st.pair_history[3 * q + 1];
    P.uz = st.pair_history[3 * q + 2];
  }
  return out;
}

void Engine::Impl::setBond(BondState& B, const double* v) {
  B.fs[0] = v[0], B.fs[1] = v[1], B.fs[2] = v[2];
  B.twist = v[3];
  B.mb[0] = v[4], B.mb[1] = v[5], B.mb[2] = v[6];
}

EngineState Engine::state() const {
  const Impl& m = *impl_;
  const BodyStore& b = m.b;
  EngineState st;
  st.time = m.time, st.dt = m.dt;
  st.steps = m.steps, st.rebuilds = m.rebuilds;
  st.force_rebuild = m.force_rebuild;
  st.body_id = b.id;
  const std::size_t n = b.size();
  st.body_angular_momentum.resize(3 * n);
  st.body_load.resize(6 * n);
  st.body_external.resize(6 * n);
  for (std::size_t i = 0; i < n; ++i) {
    const double L[3] = {m.lx[i], m.ly[i], m.lz[i]};
    const double f[6] = {m.acc[i].fx, m.acc[i].fy, m.acc[i].fz,
                         m.acc[i].tx, m.acc[i].ty, m.acc[i].tz};
    const double x[6] = {m.efx[i], m.efy[i], m.efz[i], m.etx[i], m.ety[i], m.etz[i]};
    std::copy(L, L + 3, st.body_angular_momentum.begin() + static_cast<std::ptrdiff_t>(3 * i));
    std::copy(f, f + 6, st.body_load.begin() + static_cast<std::ptrdiff_t>(6 * i));
    std::copy(x, x + 6, st.body_external.begin() + static_cast<std::ptrdiff_t>(6 * i));
  }
  const std::size_t ne = m.el.e_body.size();
  st.element_key = m.el.e_key;
  st.element_reference.resize(3 * ne);
  for (std::size_t e = 0; e < ne; ++e) {
    st.element_reference[3 * e] = m.el.es[e].x0;
    st.element_reference[3 * e + 1] = m.el.es[e].y0;
    st.element_reference[3 * e + 2] = m.el.es[e].z0;
  }
  st.segment_key.resize(b.bondCount());
  for (std::size_t k = 0; k < b.bondCount(); ++k)
    st.segment_key[k] = m.segKey(k);
  for (const auto& W : m.wl.walls) {
    st.wall_name.push_back(W.spec.name);
    for (const auto* v : {&W.spec.position, &W.spec.velocity, &W.spec.angular_velocity})
      st.wall_pose.insert(st.wall_pose.end(), v->begin(), v->end());
    st.wall_pose.insert(st.wall_pose.end(), W.q.begin(), W.q.end());
  }
  const std::size_t slots = m.wl.w_touch.size();
  st.wall_history.resize(3 * slots);
  for (std::size_t k = 0; k < slots; ++k) {
    st.wall_history[3 * k] = m.wl.w_ux[k];
    st.wall_history[3 * k + 1] = m.wl.w_uy[k];
    st.wall_history[3 * k + 2] = m.wl.w_uz[k];
  }
  st.wall_touch = m.wl.w_touch;
  for (const auto& P : m.pl.pairs) {
    st.pair_elements.insert(st.pair_elements.end(), {P.a, P.b});
    st.pair_image.insert(st.pair_image.end(), {P.ix, P.iy, P.iz});
    st.pair_touch.push_back(P.touch);
    st.pair_history.insert(st.pair_history.end(), {P.ux, P.uy, P.uz});
  }
  auto segs = [](const std::vector<Impl::SegPair>& v, std::vector<std::int32_t>& ids,
                 std::vector<std::uint8_t>& touch, std::vector<double>& u) {
    for (const auto& P : v) {
      ids.insert(ids.end(), {P.a, P.s});
      touch.push_back(P.touch);
      u.insert(u.end(), {P.ux, P.uy, P.uz});
    }
  };
  segs(m.fib.es_pairs, st.es_pairs, st.es_touch, st.es_history);
  segs(m.fib.ss_pairs, st.ss_pairs, st.ss_touch, st.ss_history);
  for (const auto& B : m.fib.bond_st)
    st.bond_state.insert(st.bond_state.end(),
                         {B.fs[0], B.fs[1], B.fs[2], B.twist, B.mb[0], B.mb[1], B.mb[2]});
  return st;
}

bool Engine::resumedExactly() const {
  return impl_->resumed_exactly;
}

// The same bodies in the same order (so the same elements and bonds), the same walls in
// the same order, the same step, and arrays of the sizes they imply.
bool Engine::Impl::matchesExactly(const EngineState& st) const {
  const std::size_t n = b.size(), ne = el.e_body.size(), nw = wl.walls.size();
  if (st.dt != dt || st.body_id != b.id || st.element_key != el.e_key) return false;
  if (st.wall_name.size() != nw) return false;
  for (std::size_t w = 0; w < nw; ++w)
    if (st.wall_name[w] != wl.walls[w].spec.name) return false;
  if (st.segment_key.size() != b.bondCount()) return false;
  for (std::size_t k = 0; k < b.bondCount(); ++k)
    if (st.segment_key[k] != segKey(k)) return false;
  const std::size_t np = st.pair_touch.size(), nes = st.es_touch.size(), nss = st.ss_touch.size();
  const bool sizes = st.body_angular_momentum.size() == 3 * n && st.body_load.size() == 6 * n &&
                     st.body_external.size() == 6 * n && st.element_reference.size() == 3 * ne &&
                     st.wall_pose.size() == 13 * nw && st.wall_touch.size() == ne * nw &&
                     st.wall_history.size() == 3 * ne * nw && st.pair_elements.size() == 2 * np &&
                     st.pair_image.size() == 3 * np && st.pair_history.size() == 3 * np &&
                     st.es_pairs.size() == 2 * nes && st.es_history.size() == 3 * nes &&
                     st.ss_pairs.size() == 2 * nss && st.ss_history.size() == 3 * nss &&
                     st.bond_state.size() == 7 * b.bondCount();
  if (!sizes) return false;
  for (auto e : st.pair_elements)
    if (e < 0 || static_cast<std::size_t>(e) >= ne) return false;
  for (std::size_t k = 0; k < nes; ++k)
    if (st.es_pairs[2 * k] < 0 || static_cast<std::size_t>(st.es_pairs[2 * k]) >= ne ||
        st.es_pairs[2 * k + 1] < 0 ||
        static_cast<std::size_t>(st.es_pairs[2 * k + 1]) >= b.bondCount())
      return false;
  for (auto k : st.ss_pairs)
    if (k < 0 || static_cast<std::size_t>(k) >= b.bondCount()) return false;
  return true;
}

void Engine::Impl::restoreExact(const EngineState& st) {
  resumed_exactly = true;
  time = st.time, steps = st.steps, rebuilds = st.rebuilds;
  force_rebuild = st.force_rebuild;
  const std::size_t n = b.size();
  for (std::size_t i = 0; i < n; ++i) {
    lx[i] = st.body_angular_momentum[3 * i];
    ly[i] = st.body_angular_momentum[3 * i + 1];
    lz[i] = st.body_angular_momentum[3 * i + 2];
    const double* f = &st.body_load[6 * i];
    acc[i] = {f[0], f[1], f[2], f[3], f[4], f[5]};
    const double* x = &st.body_external[6 * i];
    efx[i] = x[0], efy[i] = x[1], efz[i] = x[2], etx[i] = x[3], ety[i] = x[4], etz[i] = x[5];
  }
  for (std::size_t w = 0; w < wl.walls.size(); ++w) {
    const double* p = &st.wall_pose[13 * w];
    auto& W = wl.walls[w];
    for (int k = 0; k < 3; ++k) {
      W.spec.position[k] = p[k];
      W.spec.velocity[k] = p[3 + k];
      W.spec.angular_velocity[k] = p[6 + k];
    }
    W.q = {p[9], p[10], p[11], p[12]};
  }
  for (std::size_t k = 0; k < wl.w_touch.size(); ++k) {
    wl.w_ux[k] = st.wall_history[3 * k];
    wl.w_uy[k] = st.wall_history[3 * k + 1];
    wl.w_uz[k] = st.wall_history[3 * k + 2];
  }
  wl.w_touch = st.wall_touch;
  updateElementPositions();
  const std::size_t ne = el.e_body.size();
  for (std::size_t e = 0; e < ne; ++e) {
    el.es[e].x0 = st.element_reference[3 * e];
    el.es[e].y0 = st.element_reference[3 * e + 1];
    el.es[e].z0 = st.element_reference[3 * e + 2];
  }
  const std::size_t np = st.pair_touch.size();
  pl.pairs = pairsOf(st);
  for (Pair& P : pl.pairs)
    pairConstants(P);
  if (parallel) pl.pforce.assign(np, PairForce{});
  pl.pair_f.assign(np, {0.0, 0.0, 0.0});
  auto segs = [](std::vector<SegPair>& v, const std::vector<std::int32_t>& ids,
                 const std::vector<std::uint8_t>& touch, const std::vector<double>& u) {
    v.assign(touch.size(), SegPair{});
    for (std::size_t k = 0; k < touch.size(); ++k)
      v[k] = {ids[2 * k], ids[2 * k + 1], touch[k], u[3 * k], u[3 * k + 1], u[3 * k + 2]};
  };
  segs(fib.es_pairs, st.es_pairs, st.es_touch, st.es_history);
  segs(fib.ss_pairs, st.ss_pairs, st.ss_touch, st.ss_history);
  fib.es_res.assign(fib.es_pairs.size(), SegResult{});
  fib.ss_res.assign(fib.ss_pairs.size(), SegResult{});
  fib.seg_key_old_ = st.segment_key;
  el.e_key_old_ = el.e_key;
  for (std::size_t k = 0; k < fib.bond_st.size(); ++k)
    setBond(fib.bond_st[k], &st.bond_state[7 * k]);
  indexPairs();
  refreshWallFrames();
}

// Another set of bodies or walls: the history of every contact whose two sides are
// still there, by keys. The pair lists are handed to the first rebuild as its "old"
// lists (indices into the state's elements and segments, with their keys).
void Engine::Impl::restoreKeyed(const EngineState& st) {
  const std::size_t np = st.pair_touch.size();
  if (st.pair_elements.size() == 2 * np && st.pair_history.size() == 3 * np) {
    pl.pairs = pairsOf(st);
    const std::size_t ne_old = st.element_key.size();
    bool ok = true;
    for (const auto& P : pl.pairs)
      ok = ok && P.a >= 0 && P.b >= 0 && static_cast<std::size_t>(P.a) < ne_old &&
           static_cast<std::size_t>(P.b) < ne_old;
    if (ok)
      el.e_key_old_ = st.element_key;
    else
      pl.pairs.clear();
  }
  const std::size_t nseg_old = st.segment_key.size();
  auto segs = [&](std::vector<SegPair>& v, const std::vector<std::int32_t>& ids,
                  const std::vector<std::uint8_t>& touch, const std::vector<double>& u,
                  std::size_t side_a_limit) {
    v.clear();
    if (ids.size() != 2 * touch.size() || u.size() != 3 * touch.size()) return;
    for (std::size_t k = 0; k < touch.size(); ++k) {
      if (ids[2 * k] < 0 || static_cast<std::size_t>(ids[2 * k]) >= side_a_limit ||
          ids[2 * k + 1] < 0 || static_cast<std::size_t>(ids[2 * k + 1]) >= nseg_old)
        continue;
      v.push_back({ids[2 * k], ids[2 * k + 1], touch[k], u[3 * k], u[3 * k + 1], u[3 * k + 2]});
    }
  };
  if (el.e_key_old_ == st.element_key) {
    segs(fib.es_pairs, st.es_pairs, st.es_touch, st.es_history, st.element_key.size());
  } else {
    fib.es_pairs.clear();
  }
  segs(fib.ss_pairs, st.ss_pairs, st.ss_touch, st.ss_history, nseg_old);
  fib.seg_key_old_ = st.segment_key;
  // Bonds by segment key.
  if (st.bond_state.size() == 7 * nseg_old) {
    std::vector<std::pair<std::uint64_t, std::size_t>> old(nseg_old);
    for (std::size_t k = 0; k < nseg_old; ++k)
      old[k] = {st.segment_key[k], k};
    std::sort(old.begin(), old.end());
    for (std::size_t k = 0; k < fib.bond_st.size(); ++k) {
      const auto it =
          std::lower_bound(old.begin(), old.end(), std::make_pair(segKey(k), std::size_t{0}));
      if (it == old.end() || it->first != segKey(k)) continue;
      setBond(fib.bond_st[k], &st.bond_state[7 * it->second]);
    }
  }
  // Walls by name, elements by key.
  const std::size_t nw_old = st.wall_name.size(), ne_old = st.element_key.size();
  if (st.wall_touch.size() == ne_old * nw_old && st.wall_history.size() == 3 * ne_old * nw_old) {
    std::vector<std::pair<std::uint64_t, std::size_t>> old(ne_old);
    for (std::size_t e = 0; e < ne_old; ++e)
      old[e] = {st.element_key[e], e};
    std::sort(old.begin(), old.end());
    const std::size_t nw = wl.walls.size();
    for (std::size_t w = 0; w < nw; ++w) {
      const auto at = std::find(st.wall_name.begin(), st.wall_name.end(), wl.walls[w].spec.name);
      if (at == st.wall_name.end()) continue;
      const auto wo = static_cast<std::size_t>(at - st.wall_name.begin());
      for (std::size_t e = 0; e < el.e_key.size(); ++e) {
        const auto it =
            std::lower_bound(old.begin(), old.end(), std::make_pair(el.e_key[e], std::size_t{0}));
        if (it == old.end() || it->first != el.e_key[e]) continue;
        const std::size_t ko = it->second * nw_old + wo, k = e * nw + w;
        if (!st.wall_touch[ko]) continue;
        wl.w_touch[k] = 1;
        wl.w_ux[k] = st.wall_history[3 * ko];
        wl.w_uy[k] = st.wall_history[3 * ko + 1];
        wl.w_uz[k] = st.wall_history[3 * ko + 2];
      }
    }
  }
}

}  // namespace powderbed::dem
