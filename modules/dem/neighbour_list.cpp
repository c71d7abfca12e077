// Neighbour search (docs/dem-engine.md): contact spheres ("elements") per body, the
// spatial re-sort, a multi-level cell grid into a Verlet list with a skin, the contact
// history carried across rebuilds, and the cut of the pair list into thread blocks.
#include "engine_impl.hpp"

namespace powderbed::dem {

using engine_detail::elementKey;

void Engine::Impl::buildElements() {
  el.e_body.clear(), el.e_member.clear(), el.e_ox.clear(), el.e_oy.clear(), el.e_oz.clear(),
      el.e_r.clear();
  el.e_key.clear();
  el.body_e_first.assign(b.size(), 0);
  el.body_e_count.assign(b.size(), 0);
  for (std::size_t i = 0; i < b.size(); ++i) {
    el.body_e_first[i] = static_cast<std::int32_t>(el.e_body.size());
    if (b.kind[i] == BodyKind::kClump) {
      for (int k = 0; k < b.member_count[i]; ++k) {
        const int m = b.member_first[i] + k;
        el.e_body.push_back(static_cast<std::int32_t>(i));
        el.e_member.push_back(k);
        el.e_ox.push_back(b.member_ox[m]);
        el.e_oy.push_back(b.member_oy[m]);
        el.e_oz.push_back(b.member_oz[m]);
        el.e_r.push_back(b.member_r[m]);
        el.e_key.push_back(elementKey(b.id[i], k));
      }
    } else {
      el.e_body.push_back(static_cast<std::int32_t>(i));
      el.e_member.push_back(0);
      el.e_ox.push_back(0), el.e_oy.push_back(0), el.e_oz.push_back(0);
      el.e_r.push_back(b.radius[i]);
      el.e_key.push_back(elementKey(b.id[i], 0));
    }
    el.body_e_count[i] = static_cast<std::int32_t>(el.e_body.size()) - el.body_e_first[i];
  }
  const std::size_t ne = el.e_body.size();
  el.es.assign(ne, ElementState{});
  el.e_level.assign(ne, 0);
  // A fibre node with bonds meets particles through its segments (Eqs. 10-11); it
  // stays an element for the walls only.
  el.e_skip.assign(ne, 0);
  for (std::size_t e = 0; e < ne; ++e) {
    const std::int32_t i = el.e_body[e];
    if (b.kind[i] == BodyKind::kFibreNode && b.fibre[i] >= 0 && b.fibre_bond_count[b.fibre[i]] > 0)
      el.e_skip[e] = 1;
  }
}

bool Engine::Impl::updateElementPositions() {
  const std::size_t ne = el.e_body.size();
  const double *px = b.px.data(), *py = b.py.data(), *pz = b.pz.data();
  el.es.resize(ne);
  // Whether an element has moved more than half the skin since the last rebuild (x0 is
  // made with the elements; before the first rebuild it is zero and rebuild() follows).
  const double limit = 0.25 * skin * skin;
  auto one = [&](std::size_t e) {
    const std::int32_t i = el.e_body[e];
    double w[3] = {0, 0, 0};
    if (b.kind[i] == BodyKind::kClump) {
      const double q[4] = {b.qw[i], b.qx[i], b.qy[i], b.qz[i]};
      const double o[3] = {el.e_ox[e], el.e_oy[e], el.e_oz[e]};
      toWorld(q, o, w);
    }
    ElementState& st = el.es[e];
    st.x = px[i] + w[0], st.y = py[i] + w[1], st.z = pz[i] + w[2], st.r = el.e_r[e];
    st.vx = b.vx[i], st.vy = b.vy[i], st.vz = b.vz[i];
    st.wx = b.wx[i], st.wy = b.wy[i], st.wz = b.wz[i];
    st.ox = w[0], st.oy = w[1], st.oz = w[2];
    const double dx = st.x - st.x0, dy = st.y - st.y0, dz = st.z - st.z0;
    return dx * dx + dy * dy + dz * dz > limit;
  };
  int over = 0;
  if (parallel) {
#pragma omp parallel for schedule(static) num_threads(threads) reduction(| : over)
    for (std::size_t e = 0; e < ne; ++e)
      over |= one(e) ? 1 : 0;
  } else {
    for (std::size_t e = 0; e < ne; ++e)
      over |= one(e) ? 1 : 0;
  }
  return over != 0;
}

// Spatially re-sorts bodies by the cell of their centre, so that neighbours are near
// in memory. History survives: it is keyed by body id and member.
void Engine::Impl::sortBodies() {
  const std::size_t n = b.size();
  if (n < 2) return;
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  for (std::size_t i = 0; i < n; ++i) {
    const double p[3] = {b.px[i], b.py[i], b.pz[i]};
    for (int k = 0; k < 3; ++k)
      lo[k] = std::min(lo[k], p[k]), hi[k] = std::max(hi[k], p[k]);
  }
  // The coarsest level's cell as a rebuild makes it on an open axis: from the radii and
  // the skin only. (The grid the last rebuild made is not part of a checkpoint, so a sort
  // that read it sorted a resumed run another way; before the first rebuild it was 0.)
  const double cell =
      grid.levels.empty() ? 1e-3 : std::max(2.0 * grid.levels.back().rmax + skin, 1e-12);
  // Row-major cell keys (z, then y, then x). Measured against a Morton order on the
  // benchmark bed, this was 15 % faster on one thread and 2.5x on two.
  std::vector<std::uint64_t> key(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto cx = static_cast<std::uint64_t>((b.px[i] - lo[0]) / cell);
    const auto cy = static_cast<std::uint64_t>((b.py[i] - lo[1]) / cell);
    const auto cz = static_cast<std::uint64_t>((b.pz[i] - lo[2]) / cell);
    key[i] = (std::min<std::uint64_t>(cz, 0x1fffff) << 42) |
             (std::min<std::uint64_t>(cy, 0x1fffff) << 21) | std::min<std::uint64_t>(cx, 0x1fffff);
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
  const std::size_t nw = wl.walls.size();
  std::vector<std::pair<std::uint64_t, std::size_t>> old_keys(el.e_key.size());
  for (std::size_t e = 0; e < el.e_key.size(); ++e)
    old_keys[e] = {el.e_key[e], e};
  std::sort(old_keys.begin(), old_keys.end());
  const auto ux = wl.w_ux, uy = wl.w_uy, uz = wl.w_uz;
  b.permute(order);
  kick_ready = false;  // the half kicks' quotients follow the bodies' new order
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
  wl.w_ux.assign(el.e_body.size() * nw, 0.0), wl.w_uy.assign(el.e_body.size() * nw, 0.0),
      wl.w_uz.assign(el.e_body.size() * nw, 0.0);
  // Wall loads are recomputed next step; mark every slot for a reset check.
  wl.w_f.assign(3 * el.e_body.size() * nw, 0.0), wl.w_t.assign(3 * el.e_body.size() * nw, 0.0);
  wl.w_touch.assign(el.e_body.size() * nw, 1);
  for (std::size_t e = 0; e < el.e_key.size(); ++e) {
    auto it = std::lower_bound(old_keys.begin(), old_keys.end(),
                               std::make_pair(el.e_key[e], std::size_t{0}));
    if (it == old_keys.end() || it->first != el.e_key[e]) continue;
    for (std::size_t w = 0; w < nw; ++w) {
      wl.w_ux[e * nw + w] = ux[it->second * nw + w];
      wl.w_uy[e * nw + w] = uy[it->second * nw + w];
      wl.w_uz[e * nw + w] = uz[it->second * nw + w];
    }
  }
}

void Engine::Impl::setupLevels() {
  // Levels by radius, a factor 2 apart, so 8 um fibre nodes and 100 um clump members
  // each search a grid matched to their size.
  const std::size_t ne = el.e_body.size();
  double rmin = 1e300, rmax = 0.0;
  for (double r : el.e_r)
    rmin = std::min(rmin, r), rmax = std::max(rmax, r);
  if (ne == 0) rmin = rmax = 1.0;
  int nlev = 1;
  while (rmin * std::pow(2.0, nlev) < rmax && nlev < std::max(1, s.max_grid_levels))
    ++nlev;
  grid.levels.assign(nlev, Level{});
  for (std::size_t e = 0; e < ne; ++e) {
    int l = 0;
    while (l + 1 < nlev && el.e_r[e] > rmin * std::pow(2.0, l + 1))
      ++l;
    el.e_level[e] = l;
    grid.levels[l].rmax = std::max(grid.levels[l].rmax, el.e_r[e]);
  }
  for (int l = 0; l < nlev; ++l)
    if (grid.levels[l].rmax == 0.0) grid.levels[l].rmax = rmin * std::pow(2.0, l + 1);
}

void Engine::Impl::rebuild() {
  const auto t0 = std::chrono::steady_clock::now();
  rebuildLists();
  rebuild_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void Engine::Impl::rebuildLists() {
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
  const std::size_t ne = el.e_body.size();
  grid.wx_.resize(ne), grid.wy_.resize(ne), grid.wz_.resize(ne), grid.nx_.resize(ne),
      grid.ny_.resize(ne), grid.nz_.resize(ne);
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  for (std::size_t e = 0; e < ne; ++e) {
    double* w[3] = {&grid.wx_[e], &grid.wy_[e], &grid.wz_[e]};
    int* im[3] = {&grid.nx_[e], &grid.ny_[e], &grid.nz_[e]};
    const double p[3] = {el.es[e].x, el.es[e].y, el.es[e].z};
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
  for (Level& L : grid.levels) {
    const double want = 2.0 * L.rmax + skin;
    for (int k = 0; k < 3; ++k) {
      if (s.periodic[k]) {
        L.n[k] = static_cast<int>(std::floor(box_len[k] / want));
        // Two cells suffice: a cell holds the largest reach, so the box is at least two
        // reaches long and a pair is within reach in one image at most; the stencil's
        // -1 and +1 then name the same cell in two images, of which the distance test
        // keeps the one (if any) in reach. One cell would let two images touch.
        if (L.n[k] < 2)
          throw PeriodicBoxError("periodic box along " + std::string(1, "xyz"[k]) + " (" +
                                 std::to_string(box_len[k] * 1e6) +
                                 " um) is under 2 neighbour cells of " +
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
    Level& L = grid.levels[el.e_level[e]];
    const double w[3] = {grid.wx_[e], grid.wy_[e], grid.wz_[e]};
    int c[3];
    for (int k = 0; k < 3; ++k)
      c[k] = std::clamp(static_cast<int>((w[k] - L.lo[k]) / L.cell[k]), 0, L.n[k] - 1);
    e_cell[e] = (static_cast<std::int64_t>(c[2]) * L.n[1] + c[1]) * L.n[0] + c[0];
    ++L.start[e_cell[e] + 1];
  }
  for (Level& L : grid.levels) {
    for (std::size_t c = 1; c < L.start.size(); ++c)
      L.start[c] += L.start[c - 1];
    L.items.assign(L.start.back(), 0);
  }
  {
    std::vector<std::vector<std::int32_t>> fill(grid.levels.size());
    for (std::size_t l = 0; l < grid.levels.size(); ++l)
      fill[l].assign(grid.levels[l].start.begin(), grid.levels[l].start.end() - 1);
    for (std::size_t e = 0; e < ne; ++e) {
      const int l = el.e_level[e];
      grid.levels[l].items[fill[l][e_cell[e]]++] = static_cast<std::int32_t>(e);
    }
  }

  // Old history, keyed by element keys.
  std::vector<std::pair<PairKey, std::array<double, 3>>> old;
  for (const Pair& P : pl.pairs) {
    if (!P.touch) continue;
    const std::uint64_t ka = el.e_key_old_[P.a], kb = el.e_key_old_[P.b];
    if (ka < kb)
      old.push_back({{ka, kb}, {P.ux, P.uy, P.uz}});
    else
      old.push_back({{kb, ka}, {-P.ux, -P.uy, -P.uz}});
  }
  std::sort(old.begin(), old.end(), [](const auto& x, const auto& y) { return x.first < y.first; });

  // Candidate pairs, per element in element order (static schedule: thread t gets a
  // contiguous block, so concatenating the thread buffers keeps element order).
  const int nthreads = parallel ? threads : 1;
  pl.thread_pairs.resize(nthreads);
  if (parallel) {
#pragma omp parallel num_threads(nthreads)
    {
      auto& out = pl.thread_pairs[omp_get_thread_num()];
      out.clear();
#pragma omp for schedule(static)
      for (std::size_t a = 0; a < ne; ++a)
        findPartners(static_cast<std::int32_t>(a), out);
    }
  } else {
    pl.thread_pairs[0].clear();
    for (std::size_t a = 0; a < ne; ++a)
      findPartners(static_cast<std::int32_t>(a), pl.thread_pairs[0]);
  }
  std::size_t total = 0;
  for (auto& v : pl.thread_pairs)
    total += v.size() / 5;
  const std::size_t np = total;
  pl.pairs.assign(np, Pair{});
  if (parallel) pl.pforce.assign(np, PairForce{});
  pl.pair_f.assign(np, {0.0, 0.0, 0.0});
  std::size_t p = 0;
  for (auto& v : pl.thread_pairs) {
    for (std::size_t k = 0; k < v.size(); k += 5, ++p) {
      const std::int32_t a = v[k], bb = v[k + 1];
      Pair& P = pl.pairs[p];
      P.a = a;
      P.b = bb;
      P.touch = 0;
      const int ix = v[k + 2] - grid.nx_[bb] + grid.nx_[a],
                iy = v[k + 3] - grid.ny_[bb] + grid.ny_[a],
                iz = v[k + 4] - grid.nz_[bb] + grid.nz_[a];
      if (std::abs(ix) > 127 || std::abs(iy) > 127 || std::abs(iz) > 127)
        throw std::runtime_error("a clump spans more than 127 periodic boxes");
      P.ix = static_cast<std::int8_t>(ix);
      P.iy = static_cast<std::int8_t>(iy);
      P.iz = static_cast<std::int8_t>(iz);
      pairConstants(P);
      P.ux = P.uy = P.uz = 0.0;
    }
  }
  // Carry the history over.
  if (!old.empty()) {
    for (std::size_t q = 0; q < np; ++q) {
      Pair& P = pl.pairs[q];
      const std::uint64_t ka = el.e_key[P.a], kb = el.e_key[P.b];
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
  el.e_key_old_ = el.e_key;
  indexPairs();
  for (ElementState& st : el.es)
    st.x0 = st.x, st.y0 = st.y, st.z0 = st.z;
  wl.wall_near_valid = false;  // elements moved (and may be re-sorted)
}

// Constant for a pair's life: effective radius and mass (Eq. 4 and m*), and its
// material pair coefficients.
void Engine::Impl::pairConstants(Pair& P) const {
  const std::int32_t a = P.a, bb = P.b;
  P.r_eff = el.e_r[a] * el.e_r[bb] / (el.e_r[a] + el.e_r[bb]);
  const double ma = b.mass[el.e_body[a]], mb = b.mass[el.e_body[bb]];
  P.m_eff = ma * mb / (ma + mb);
  P.mp = &mats.pair(b.material[el.e_body[a]], b.material[el.e_body[bb]]);
}

// What follows from the pair list: each body's pair references in pair order, and with
// threads the blocks and shared bodies.
void Engine::Impl::indexPairs() {
  const std::size_t n = b.size(), np = pl.pairs.size();
  // Element -> pair references, in pair order.
  pl.bp_first.assign(n + 1, 0);
  for (const Pair& P : pl.pairs)
    ++pl.bp_first[el.e_body[P.a] + 1], ++pl.bp_first[el.e_body[P.b] + 1];
  for (std::size_t i = 0; i < n; ++i)
    pl.bp_first[i + 1] += pl.bp_first[i];
  pl.bp_ref.assign(pl.bp_first[n], 0);
  {
    std::vector<std::int32_t> fill(pl.bp_first.begin(), pl.bp_first.end() - 1);
    for (std::size_t q = 0; q < np; ++q) {
      pl.bp_ref[fill[el.e_body[pl.pairs[q].a]]++] = static_cast<std::int32_t>(2 * q);
      pl.bp_ref[fill[el.e_body[pl.pairs[q].b]]++] = static_cast<std::int32_t>(2 * q + 1);
    }
  }
  pl.shared_bodies.clear();
  if (parallel) cutBlocks();
}

// Cuts the pair list into one block per thread (see block_start) and marks the shared
// bodies. Where the cut falls changes only who computes what, never the result.
void Engine::Impl::cutBlocks() {
  const std::size_t np = pl.pairs.size();
  pl.block_start.assign(static_cast<std::size_t>(threads) + 1, np);
  pl.block_start[0] = 0;
  std::vector<float> cost(np);
  double work = 0.0;
  for (std::size_t q = 0; q < np; ++q) {
    const Pair& P = pl.pairs[q];
    const ElementState &A = el.es[P.a], &B = el.es[P.b];
    const double dx = B.x + P.ix * box_len[0] - A.x, dy = B.y + P.iy * box_len[1] - A.y,
                 dz = B.z + P.iz * box_len[2] - A.z;
    cost[q] = dx * dx + dy * dy + dz * dz < (A.r + B.r) * (A.r + B.r) ? 4.0f : 1.0f;
    work += cost[q];
  }
  double so_far = 0.0;
  int cut = 1;
  for (std::size_t q = 0; q < np && cut < threads; ++q) {
    while (cut < threads && so_far >= work * cut / threads)
      pl.block_start[cut++] = q;
    so_far += cost[q];
  }
  while (cut < threads)
    pl.block_start[cut++] = np;
  classifyShared();
}

// Runs on t threads from the next step (the team adapts, see thread_team.hpp). The
// pair list does not depend on the thread count, only its cut into blocks does, so
// the result is the same bits either way.
void Engine::Impl::setTeam(int t) {
  threads = std::max(1, t);
  parallel = threads > 1 && b.size() >= s.parallel_min_bodies;
  pl.shared_bodies.clear();
  for (Pair& P : pl.pairs)
    P.shared_a = P.shared_b = 0;
  if (parallel) {
    // Scratch for the shared sides, written by every touching shared pair each step.
    pl.pforce.assign(pl.pairs.size(), PairForce{});
    cutBlocks();
  }
}

// Marks the bodies whose pairs fall in more than one thread block (see block_start).
void Engine::Impl::classifyShared() {
  const std::size_t n = b.size();
  pl.shared_bodies.clear();
  auto blockOf = [&](std::size_t q) {
    int t = 0;
    while (t + 1 < threads && q >= pl.block_start[static_cast<std::size_t>(t) + 1])
      ++t;
    return t;
  };
  std::vector<std::uint8_t> shared(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (pl.bp_first[i] == pl.bp_first[i + 1]) continue;
    const std::size_t first = static_cast<std::size_t>(pl.bp_ref[pl.bp_first[i]] >> 1);
    const std::size_t last = static_cast<std::size_t>(pl.bp_ref[pl.bp_first[i + 1] - 1] >> 1);
    if (blockOf(first) != blockOf(last)) {
      shared[i] = 1;
      pl.shared_bodies.push_back(static_cast<std::int32_t>(i));
    }
  }
  for (Pair& P : pl.pairs) {
    P.shared_a = shared[el.e_body[P.a]];
    P.shared_b = shared[el.e_body[P.b]];
  }
}

// Appends (a, b, image x, y, z) for every b within reach of a: same level with b > a,
// and every coarser level. 27 cells suffice: a level's cells are at least the
// largest reach into it.
void Engine::Impl::findPartners(std::int32_t a, std::vector<std::int32_t>& out) const {
  const int la = el.e_level[a];
  const double wa[3] = {grid.wx_[a], grid.wy_[a], grid.wz_[a]};
  const double ra = el.e_r[a];
  const std::int32_t body_a = el.e_body[a];
  if (el.e_skip[a] || (b.flags[body_a] & kBodyRemoved)) return;
  for (int l = la; l < static_cast<int>(grid.levels.size()); ++l) {
    const Level& L = grid.levels[l];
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
            if (el.e_body[bb] == body_a || el.e_skip[bb] || (b.flags[el.e_body[bb]] & kBodyRemoved))
              continue;
            const double ddx = grid.wx_[bb] + ix * box_len[0] - wa[0];
            const double ddy = grid.wy_[bb] + iy * box_len[1] - wa[1];
            const double ddz = grid.wz_[bb] + iz * box_len[2] - wa[2];
            const double reach = ra + el.e_r[bb] + skin;
            if (ddx * ddx + ddy * ddy + ddz * ddz >= reach * reach) continue;
            out.insert(out.end(), {a, bb, ix, iy, iz});
          }
        }
      }
    }
  }
}

bool Engine::Impl::needsRebuild(bool moved) {
  if (force_rebuild) {
    force_rebuild = false;
    return true;
  }
  return moved;
}

}  // namespace powderbed::dem
