// Flexible fibres (docs/dem-engine.md "Flexible fibres"): bonds between nodes (Eqs. 9, 12;
// fibre_bond.hpp) and segment contacts through virtual spheres (Eqs. 10-11), found on a
// hash grid at every neighbour rebuild.
#include "engine_impl.hpp"
#include "fibre_bond_batch.hpp"
#include "hertz_mindlin_batch.hpp"

namespace powderbed::dem {

using engine_detail::elementKey;

void Engine::Impl::setupBonds() {
  const std::size_t nb = b.bondCount();
  fib.bond_k.resize(nb);
  fib.bond_st.assign(nb, BondState{});
  fib.bond_load.assign(nb, BondLoad{});
  fib.seg_index.assign(nb, 0);
  for (std::size_t f = 0; f < b.fibreCount(); ++f)
    for (int k = 0; k < b.fibre_bond_count[f]; ++k)
      fib.seg_index[static_cast<std::size_t>(b.fibre_first_bond[f] + k)] = k;
  fib.own_nodes = true;
  for (std::size_t k = 0; k < nb; ++k) {
    const std::int32_t f = b.bond_fibre[k];
    fib.own_nodes = fib.own_nodes && b.fibre[b.bond_a[k]] == f && b.fibre[b.bond_b[k]] == f &&
                    (k == 0 || b.bond_fibre[k - 1] <= f);
  }
  for (std::size_t k = 0; k < nb; ++k) {
    const int i = b.bond_a[k], j = b.bond_b[k];
    const Material& mat = mats[b.material[i]];
    const double G = mat.youngs_modulus / (2.0 * (1.0 + mat.poisson_ratio));
    fib.bond_k[k] = bondStiffness(mat.youngs_modulus, G, b.radius[i], b.bond_rest_length[k],
                                  b.mass[i] + b.mass[j], 0.5 * (b.ix[i] + b.ix[j]), s.bond_damping);
  }
}

void Engine::Impl::rebuildSegmentPairs() {
  const std::size_t nb = b.bondCount();
  if (nb == 0) {
    fib.es_pairs.clear(), fib.ss_pairs.clear();
    return;
  }
  // Old history by keys.
  std::vector<std::pair<PairKey, std::array<double, 3>>> old;
  for (const auto& P : fib.es_pairs)
    if (P.touch) old.push_back({{el.e_key_old_[P.a], fib.seg_key_old_[P.s]}, {P.ux, P.uy, P.uz}});
  for (const auto& P : fib.ss_pairs)
    if (P.touch)
      old.push_back({{fib.seg_key_old_[P.a], fib.seg_key_old_[P.s]}, {P.ux, P.uy, P.uz}});
  std::sort(old.begin(), old.end(), [](const auto& x, const auto& y) { return x.first < y.first; });

  const std::size_t ne = el.e_body.size();
  // Cells of the typical contact size: big elements and long segments enter several
  // cells each (by their boxes), and no cell holds a crowd.
  double rsum = 0.0, rseg = 0.0;
  std::size_t nr = 0;
  for (std::size_t e = 0; e < ne; ++e)
    if (!el.e_skip[e]) rsum += el.e_r[e], ++nr;
  for (std::size_t k = 0; k < nb; ++k)
    rseg = std::max(rseg, b.radius[b.bond_a[k]]);
  const double rmean = nr ? rsum / static_cast<double>(nr) : rseg;
  double lsum = 0.0, lmax = 0.0, remax = 0.0;
  for (std::size_t k = 0; k < nb; ++k) {
    lsum += b.bond_rest_length[k];
    double A[3], d[3];
    segment(k, A, d);
    lmax =
        std::max({lmax, b.bond_rest_length[k], std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])});
  }
  for (std::size_t e = 0; e < ne; ++e)
    if (!el.e_skip[e]) remax = std::max(remax, el.e_r[e]);
  const double lmean = lsum / static_cast<double>(nb);
  // A segment meets an element or another segment in the image nearest to its midpoint
  // (minImageAbout()): right, and the only touching image, while half of each segment plus
  // the reach is under half the box.
  for (int k = 0; k < 3; ++k) {
    if (!s.periodic[k]) continue;
    const double need =
        std::max(lmax + 2.0 * (rseg + remax + skin), 2.0 * lmax + 2.0 * (2.0 * rseg + skin));
    if (box_len[k] <= need)
      throw PeriodicBoxError("periodic box along " + std::string(1, "xyz"[k]) + " (" +
                             std::to_string(box_len[k] * 1e6) +
                             " um) is too short for the fibres: a segment of " +
                             std::to_string(lmax * 1e6) +
                             " um could meet two images of a neighbour; it must be over " +
                             std::to_string(need * 1e6) +
                             " um (the two longest segments and twice the reach): make it wider or "
                             "the fibres shorter");
  }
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
  FibreSet::SearchScratch& sc = fib.search;
  std::vector<std::array<long long, 6>>& range = sc.range;
  range.resize(nid);
  // Each id's box as centre and half widths: a pair whose boxes miss each other (in the
  // nearest periodic image) is out of reach, so the scan below drops it before the exact
  // test. (The boxes hold the radius and half the skin on each side, so every pair
  // within reach has overlapping boxes; dropping the others leaves the list as it was.)
  std::vector<std::array<double, 6>>& box = sc.box;
  box.resize(nid);
  // How many cells each id covers (0: not entered), then where its entries start.
  std::vector<std::size_t>& first = sc.first;
  first.assign(nid + 1, 0);
  auto wrapIndex = [&](long long c, int k) {
    return s.periodic[k] ? ((c % ncell[k]) + ncell[k]) % ncell[k] : c;
  };
  auto keyOf = [](long long x, long long y, long long z) {
    const auto u = [](long long v) {
      return static_cast<std::uint64_t>(v + (1LL << 20)) & 0x1FFFFF;
    };
    return (u(x) << 42) | (u(y) << 21) | u(z);
  };
  auto setBox = [&](const double lo[3], const double hi[3], std::size_t id) {
    auto& r = range[id];
    auto& bx = box[id];
    for (int k = 0; k < 3; ++k)
      bx[k] = 0.5 * (lo[k] + hi[k]), bx[3 + k] = 0.5 * (hi[k] - lo[k]);
    std::size_t cells = 1;
    for (int k = 0; k < 3; ++k) {
      const double lo0 = s.periodic[k] ? s.periodic_lo[k] : 0.0;
      r[k] = static_cast<long long>(std::floor((lo[k] - lo0) / csize[k]));
      r[3 + k] = static_cast<long long>(std::floor((hi[k] - lo0) / csize[k]));
      if (s.periodic[k] && r[3 + k] - r[k] + 1 > ncell[k]) r[3 + k] = r[k] + ncell[k] - 1;
      cells *= static_cast<std::size_t>(r[3 + k] - r[k] + 1);
    }
    first[id] = cells;
  };
  const double half_skin = 0.5 * skin;
  forEach(ne, [&](std::size_t e) {
    if (el.e_skip[e] || (b.flags[el.e_body[e]] & kBodyRemoved)) return;
    const double r = el.e_r[e] + half_skin;
    const ElementState& E = el.es[e];
    const double lo[3] = {E.x - r, E.y - r, E.z - r}, hi[3] = {E.x + r, E.y + r, E.z + r};
    setBox(lo, hi, e);
  });
  forEach(nb, [&](std::size_t k) {
    if (b.flags[b.bond_a[k]] & kBodyRemoved) return;
    double A[3], d[3];
    segment(k, A, d);
    const double r = b.radius[b.bond_a[k]] + half_skin;
    double lo[3], hi[3];
    for (int c = 0; c < 3; ++c) {
      lo[c] = std::min(A[c], A[c] + d[c]) - r;
      hi[c] = std::max(A[c], A[c] + d[c]) + r;
    }
    setBox(lo, hi, ne + k);
  });
  for (std::size_t id = 0, at = 0; id <= nid; ++id) {
    const std::size_t cells = first[id];
    first[id] = at;
    at += cells;
  }
  // The entries (cell, id) in id order, each id's cells z, y, x...
  std::vector<std::pair<std::uint64_t, std::int32_t>>& entries = sc.entries;
  entries.resize(first[nid]);
  forEach(nid, [&](std::size_t id) {
    const auto& r = range[id];
    std::size_t j = first[id];
    if (j == first[id + 1]) return;
    for (long long z = r[2]; z <= r[5]; ++z)
      for (long long y = r[1]; y <= r[4]; ++y)
        for (long long x = r[0]; x <= r[3]; ++x)
          entries[j++] = {keyOf(wrapIndex(x, 0), wrapIndex(y, 1), wrapIndex(z, 2)),
                          static_cast<std::int32_t>(id)};
  });
  // ...sorted by cell, then id: on several threads, a part each, then merged (the entries
  // are distinct, so the order is the one std::sort gives on one).
  const int T = parallel ? threads : 1;
  if (T > 1 && entries.size() >= 4096) {
    std::vector<std::size_t> cut(static_cast<std::size_t>(T) + 1);
    for (int t = 0; t <= T; ++t)
      cut[static_cast<std::size_t>(t)] =
          entries.size() * static_cast<std::size_t>(t) / static_cast<std::size_t>(T);
#pragma omp parallel for schedule(static, 1) num_threads(T)
    for (int t = 0; t < T; ++t)
      std::sort(
          entries.begin() + static_cast<std::ptrdiff_t>(cut[static_cast<std::size_t>(t)]),
          entries.begin() + static_cast<std::ptrdiff_t>(cut[static_cast<std::size_t>(t) + 1]));
    for (int t = 1; t < T; ++t)
      std::inplace_merge(
          entries.begin(),
          entries.begin() + static_cast<std::ptrdiff_t>(cut[static_cast<std::size_t>(t)]),
          entries.begin() + static_cast<std::ptrdiff_t>(cut[static_cast<std::size_t>(t) + 1]));
  } else {
    std::sort(entries.begin(), entries.end());
  }
  // The boxes in the entries' order: a cell's scan below then reads them in a row.
  std::vector<std::array<double, 6>>& entry_box = sc.entry_box;
  entry_box.resize(entries.size());
  forEach(entries.size(),
          [&](std::size_t j) { entry_box[j] = box[static_cast<std::size_t>(entries[j].second)]; });
  // Is `cell` the lowest cell of the overlap of the ranges of ids x and y?
  auto lowestShared = [&](std::size_t x, std::size_t y, const long long at[3]) {
    const auto& A = range[x];
    const auto& B = range[y];
    for (int k = 0; k < 3; ++k) {
      long long b0 = B[k];
      if (s.periodic[k]) {
        // The nearest image of B's range (llround gives 0 below half the cells: spared).
        const double mid = 0.5 * static_cast<double>((A[k] + A[3 + k]) - (B[k] + B[3 + k]));
        if (std::abs(mid) >= 0.5 * ncell[k])
          b0 += ncell[k] * static_cast<long long>(std::llround(mid / ncell[k]));
      }
      if (wrapIndex(std::max(A[k], b0), k) != at[k]) return false;
    }
    return true;
  };
  auto boxesMeet = [&](const std::array<double, 6>& A, const std::array<double, 6>& B) {
    for (int k = 0; k < 3; ++k) {
      double d = A[k] - B[k];
      // The nearest image (nearbyint gives 0 up to half the box: the division spared).
      if (s.periodic[k] && std::abs(d) > 0.5 * box_len[k])
        d -= box_len[k] * std::nearbyint(d / box_len[k]);
      // A relative margin keeps the test on the safe side of round-off.
      if (std::abs(d) > (A[3 + k] + B[3 + k]) * (1.0 + 1e-9)) return false;
    }
    return true;
  };
  std::vector<std::uint64_t> seg_key_now(nb);
  forEach(nb, [&](std::size_t k) { seg_key_now[k] = segKey(k); });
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
  // The cells are scanned in parts of whole cells, each part's pairs kept within reach in
  // a list of its own, and the lists joined in order: the pairs, and their order, are
  // those of one scan of every cell. Several parts a thread, handed out as the threads
  // come for them (a part's cost grows with the square of its cells' crowds).
  const std::size_t parts = T > 1 ? 8 * static_cast<std::size_t>(T) : 1;
  std::vector<std::size_t> part(parts + 1, entries.size());
  part[0] = 0;
  for (std::size_t q = 1; q < parts; ++q) {
    std::size_t j = std::max(part[q - 1], entries.size() * q / parts);
    while (j > 0 && j < entries.size() && entries[j].first == entries[j - 1].first)
      ++j;
    part[q] = j;
  }
  std::vector<std::vector<SegPair>>&es_part = sc.es_part, &ss_part = sc.ss_part;
  es_part.resize(parts), ss_part.resize(parts);
  sc.es_c.resize(parts), sc.ss_c.resize(parts);
  auto scan = [&](std::size_t q) {
    std::vector<SegPair>& es_out = es_part[q];
    std::vector<SegPair>& ss_out = ss_part[q];
    es_out.clear(), ss_out.clear();
    // An element-segment candidate within reach of the exact distance, with its history.
    auto keepEs = [&](std::int32_t e, std::int32_t k) {
      double A[3], d[3], X[3];
      const double t = elementOnSegment(static_cast<std::size_t>(e),
                                        segmentGeometry(static_cast<std::size_t>(k)), A, d, X);
      const double qv[3] = {X[0] - t * d[0], X[1] - t * d[1], X[2] - t * d[2]};
      const double reach = el.e_r[e] + b.radius[b.bond_a[k]] + skin;
      if (qv[0] * qv[0] + qv[1] * qv[1] + qv[2] * qv[2] >= reach * reach) return;
      SegPair P{e, k, 0, 0, 0, 0};
      carry(P, el.e_key[e], seg_key_now[static_cast<std::size_t>(k)]);
      es_out.push_back(P);
    };
    auto keepSs = [&](std::int32_t k1, std::int32_t k2) {
      double A1[3], d1[3], off[3], d2[3];
      const SegmentClosest c =
          segmentsClosest(segmentGeometry(static_cast<std::size_t>(k1)),
                          segmentGeometry(static_cast<std::size_t>(k2)), A1, d1, off, d2);
      const double reach = b.radius[b.bond_a[k1]] + b.radius[b.bond_a[k2]] + skin;
      if (c.distance_squared >= reach * reach) return;
      SegPair P{k1, k2, 0, 0, 0, 0};
      carry(P, seg_key_now[static_cast<std::size_t>(k1)],
            seg_key_now[static_cast<std::size_t>(k2)]);
      ss_out.push_back(P);
    };
    // The candidates of a cell, exactly tested once the cell is scanned (in the order a
    // scan of the whole list would give them).
    std::vector<std::pair<std::int32_t, std::int32_t>>&es_c = sc.es_c[q], &ss_c = sc.ss_c[q];
    es_c.clear(), ss_c.clear();
    for (std::size_t r0 = part[q]; r0 < part[q + 1];) {
      std::size_t r1 = r0;
      while (r1 < part[q + 1] && entries[r1].first == entries[r0].first)
        ++r1;
      const std::uint64_t key = entries[r0].first;
      const long long here[3] = {static_cast<long long>((key >> 42) & 0x1FFFFF) - (1LL << 20),
                                 static_cast<long long>((key >> 21) & 0x1FFFFF) - (1LL << 20),
                                 static_cast<long long>(key & 0x1FFFFF) - (1LL << 20)};
      // A cell's entries are sorted by id: its elements, then its segments. Each segment
      // meets the cell's elements, then the segments after it (the pairs in the order a
      // scan of the whole cell would give them, without a branch on the kind of each
      // entry).
      std::size_t rs = r0;
      while (rs < r1 && static_cast<std::size_t>(entries[rs].second) < ne)
        ++rs;
      for (std::size_t x = rs; x < r1; ++x) {
        const auto ix = static_cast<std::size_t>(entries[x].second);
        const auto k = static_cast<std::int32_t>(ix - ne);
        for (std::size_t y = r0; y < rs; ++y) {
          const auto iy = static_cast<std::size_t>(entries[y].second);
          if (boxesMeet(entry_box[x], entry_box[y]) && lowestShared(ix, iy, here))
            es_c.emplace_back(static_cast<std::int32_t>(iy), k);
        }
        for (std::size_t y = x + 1; y < r1; ++y) {
          const auto iy = static_cast<std::size_t>(entries[y].second);
          const auto k2 = static_cast<std::int32_t>(iy - ne);
          if (b.bond_fibre[k] == b.bond_fibre[k2] &&
              std::abs(fib.seg_index[k] - fib.seg_index[k2]) <= 1)
            continue;  // a fibre's own neighbouring segments share a node
          if (boxesMeet(entry_box[x], entry_box[y]) && lowestShared(ix, iy, here))
            ss_c.emplace_back(k, k2);
        }
      }
      r0 = r1;
    }
    for (const auto& [e, k] : es_c)
      keepEs(e, k);
    for (const auto& [k1, k2] : ss_c)
      keepSs(k1, k2);
  };
  if (T > 1) {
#pragma omp parallel for schedule(dynamic, 1) num_threads(T)
    for (std::size_t q = 0; q < parts; ++q)
      scan(q);
  } else {
    scan(0);
  }
  // (The scratch may hold more parts from a larger team: only this rebuild's count.)
  auto join = [&](const std::vector<std::vector<SegPair>>& from, std::vector<SegPair>& to) {
    std::size_t n = 0;
    for (std::size_t q = 0; q < parts; ++q)
      n += from[q].size();
    to.clear();
    to.reserve(n);
    for (std::size_t q = 0; q < parts; ++q)
      to.insert(to.end(), from[q].begin(), from[q].end());
  };
  join(es_part, fib.es_pairs);
  join(ss_part, fib.ss_pairs);
  fib.seg_key_old_ = seg_key_now;
  fib.es_res.assign(fib.es_pairs.size(), SegResult{});
  fib.ss_res.assign(fib.ss_pairs.size(), SegResult{});
}

// Whether spheres at ca and cb with radii summing to `reach` miss each other (or sit at
// the same point), as a bit to combine without a branch.
inline bool apartBits(const double ca[3], const double cb[3], double reach) {
  const double dv[3] = {cb[0] - ca[0], cb[1] - ca[1], cb[2] - ca[2]};
  const double d2 = dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2];
  return (d2 >= reach * reach) | (d2 <= 0.0);
}

// If `clear`: the pair's touch flag to 0 and its history to +0.0, by masks (the same bits
// as assigning them), else nothing.
template <class Pair>
inline void clearIf(bool clear, Pair& P) {
  const std::uint64_t keep = clear ? 0 : ~std::uint64_t{0};
  double* u[3] = {&P.ux, &P.uy, &P.uz};
  for (double* x : u) {
    std::uint64_t v;
    std::memcpy(&v, x, sizeof v);
    v &= keep;
    std::memcpy(x, &v, sizeof v);
  }
  P.touch = static_cast<std::uint8_t>(P.touch & static_cast<std::uint8_t>(keep));
}

// Lane k of a segment contact batch into its pair (the new history, touching) and its
// result (force, torques, contact point from side a's sphere centre ca, and normal).
template <class Batch>
void Engine::Impl::storeLane(const Batch& cb, int k, const double ca[3], SegPair& P, SegResult& R) {
  P.ux = cb.ux[k], P.uy = cb.uy[k], P.uz = cb.uz[k];
  P.touch = 1;
  R.f[0] = cb.fx[k], R.f[1] = cb.fy[k], R.f[2] = cb.fz[k];
  R.ta[0] = cb.tax[k], R.ta[1] = cb.tay[k], R.ta[2] = cb.taz[k];
  R.tb[0] = cb.tbx[k], R.tb[1] = cb.tby[k], R.tb[2] = cb.tbz[k];
  const double n[3] = {cb.nx[k], cb.ny[k], cb.nz[k]};
  for (int c = 0; c < 3; ++c)
    R.point[c] = ca[c] + n[c] * cb.la[k], R.n[c] = n[c];
  R.touch = 1;
}

void Engine::Impl::updateSegmentGeometry() {
  const std::size_t nb = b.bondCount();
  fib.sg.resize(nb);
  forEach(nb, [&](std::size_t k) { fib.sg[k] = segmentGeometry(k); });
}

void Engine::Impl::segmentForces() {
  if (b.bondCount() == 0) return;
  updateSegmentGeometry();  // for the bond loads too
  // Both sides of a segment pair are read at random: asked for a few pairs ahead (as in
  // pairForces()).
  constexpr std::size_t kAhead = 8;
  const std::size_t nes = fib.es_pairs.size(), nss = fib.ss_pairs.size();
  // Element-segment pairs, in chunks of 32: a distance pass that lists the touching ones
  // without a branch on touching, then their contact law four at a time
  // (hertz_mindlin_batch.hpp, as the pair loop), in the variant that takes the normal as
  // d / |d| (the bits the fibre contacts have had since they were written one at a time:
  // dem_contact_batch_test.cpp's reference). The element is side a (arm from its body's
  // centre), the virtual sphere side b, whose arm starts at its own centre (an offset of
  // -0.0, so that -0.0 - x is -x bit for bit, the one-at-a-time code's -n lb).
  constexpr std::size_t kChunk = 32;
  constexpr int L = ContactBatch::kLanes;
  forEachBlock(nes, kChunk, [&](std::size_t c0, std::size_t c1) {
    std::uint32_t hit[kChunk];
    double hxi[kChunk], hca[kChunk][3], hcb[kChunk][3];
    std::size_t m = 0;
    for (std::size_t p = c0; p < c1; ++p) {
      if (p + kAhead < nes) {
        // Both lines of the element's record: its motion and offset, on the second, are
        // what the contact law of a touching pair reads first (as in pairForces()).
        const SegPair& Q = fib.es_pairs[p + kAhead];
        const char* e = reinterpret_cast<const char*>(&el.es[Q.a]);
        __builtin_prefetch(e);
        __builtin_prefetch(e + 64);
        __builtin_prefetch(&fib.sg[Q.s]);
      }
      SegPair& P = fib.es_pairs[p];
      // A result's touch flag is never set where its pair's is not (a rebuild and a load
      // clear both, or the results): only a pair that touched has one to clear. Most
      // pairs of the list are apart, and each result is 152 bytes of its own.
      if (P.touch) fib.es_res[p].touch = 0;
      const SegGeom& G = fib.sg[static_cast<std::size_t>(P.s)];
      double A[3], d[3], X[3];
      const double xi = elementOnSegment(static_cast<std::size_t>(P.a), G, A, d, X);
      const ElementState& E = el.es[P.a];
      hit[m] = static_cast<std::uint32_t>(p - c0);
      hxi[m] = xi;
      for (int c = 0; c < 3; ++c)
        hca[m][c] = A[c] + X[c], hcb[m][c] = A[c] + xi * d[c];
      // A node shared by two segments of a fibre is the first one's end: the second does
      // not take contacts there again. Most pairs of the list are apart.
      // Without a branch on it (which way a pair goes is near random): a pair that is
      // apart keeps 0 and +0.0 history, the bits of assigning them.
      const bool none = ((G.index > 0) & (xi <= 0.0)) | apartBits(hca[m], hcb[m], E.r + G.r);
      m += none ? 0 : 1;
      clearIf(none, P);
    }
    ContactBatch cb;
    for (std::size_t g = 0; g < m; g += L) {
      const int lanes = static_cast<int>(std::min<std::size_t>(L, m - g));
      for (int k = 0; k < L; ++k) {
        const std::size_t j = g + static_cast<std::size_t>(k < lanes ? k : 0);
        const SegPair& P = fib.es_pairs[c0 + hit[j]];
        const std::size_t seg = static_cast<std::size_t>(P.s);
        const SegGeom& G = fib.sg[seg];
        const ElementState& E = el.es[P.a];
        const std::int32_t ia = el.e_body[P.a];
        const double xi = hxi[j];
        const double dv[3] = {hcb[j][0] - hca[j][0], hcb[j][1] - hca[j][1], hcb[j][2] - hca[j][2]};
        cb.dx[k] = dv[0], cb.dy[k] = dv[1], cb.dz[k] = dv[2];
        cb.d2[k] = dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2];
        cb.ra[k] = E.r, cb.rb[k] = G.r;
        cb.oax[k] = E.ox, cb.oay[k] = E.oy, cb.oaz[k] = E.oz;
        cb.obx[k] = cb.oby[k] = cb.obz[k] = -0.0;
        cb.vax[k] = E.vx, cb.vay[k] = E.vy, cb.vaz[k] = E.vz;
        cb.wax[k] = E.wx, cb.way[k] = E.wy, cb.waz[k] = E.wz;
        double vb[3], wb[3];
        virtualMotion(seg, xi, vb, wb);
        cb.vbx[k] = vb[0], cb.vby[k] = vb[1], cb.vbz[k] = vb[2];
        cb.wbx[k] = wb[0], cb.wby[k] = wb[1], cb.wbz[k] = wb[2];
        const double ma = b.mass[ia], mb = virtualMass(seg, xi);
        cb.r_eff[k] = E.r * G.r / (E.r + G.r), cb.m_eff[k] = ma * mb / (ma + mb);
        const MaterialPair& mp = mats.pair(b.material[ia], G.mat);
        cb.setMaterial(k, mp);
        cb.setHistory(k, P.touch != 0, P.ux, P.uy, P.uz);
      }
      hertzMindlinBatch<true>(cb, dt, s.cohesion);
      for (int k = 0; k < lanes; ++k) {
        const std::size_t j = g + static_cast<std::size_t>(k);
        const std::size_t p = c0 + hit[j];
        storeLane(cb, k, hca[j], fib.es_pairs[p], fib.es_res[p]);
        fib.es_res[p].xb = hxi[j];
      }
    }
  });
  // Segment-segment pairs the same way: a distance pass per chunk of 32 that lists the
  // touching ones, then their contact law through the batch's fibre variant (side a's arm
  // from its virtual sphere's centre, an offset of +0.0, the one-at-a-time code's zero;
  // side b's of -0.0, as above). Until 2026-12-17 these went one at a time.
  forEachBlock(nss, kChunk, [&](std::size_t c0, std::size_t c1) {
    std::uint32_t hit[kChunk];
    double hs[kChunk], ht[kChunk], hca[kChunk][3], hcb[kChunk][3];
    std::size_t m = 0;
    for (std::size_t p = c0; p < c1; ++p) {
      if (p + kAhead < nss) {
        const SegPair& Q = fib.ss_pairs[p + kAhead];
        __builtin_prefetch(&fib.sg[Q.a]);
        __builtin_prefetch(&fib.sg[Q.s]);
      }
      SegPair& P = fib.ss_pairs[p];
      fib.ss_res[p].touch = 0;
      const SegGeom &G1 = fib.sg[static_cast<std::size_t>(P.a)],
                    &G2 = fib.sg[static_cast<std::size_t>(P.s)];
      double A1[3], d1[3], off[3], d2[3];
      const SegmentClosest c = segmentsClosest(G1, G2, A1, d1, off, d2);
      hit[m] = static_cast<std::uint32_t>(p - c0);
      hs[m] = c.s, ht[m] = c.t;
      for (int k = 0; k < 3; ++k) {
        hca[m][k] = A1[k] + c.s * d1[k];
        hcb[m][k] = A1[k] + off[k] + c.t * d2[k];
      }
      const bool none = ((G1.index > 0) & (c.s <= 0.0)) | ((G2.index > 0) & (c.t <= 0.0)) |
                        apartBits(hca[m], hcb[m], G1.r + G2.r);
      m += none ? 0 : 1;
      clearIf(none, P);
    }
    ContactBatch cb;
    for (std::size_t g = 0; g < m; g += L) {
      const int lanes = static_cast<int>(std::min<std::size_t>(L, m - g));
      for (int k = 0; k < L; ++k) {
        const std::size_t j = g + static_cast<std::size_t>(k < lanes ? k : 0);
        const SegPair& P = fib.ss_pairs[c0 + hit[j]];
        const std::size_t k1 = static_cast<std::size_t>(P.a), k2 = static_cast<std::size_t>(P.s);
        const SegGeom &G1 = fib.sg[k1], &G2 = fib.sg[k2];
        const double dv[3] = {hcb[j][0] - hca[j][0], hcb[j][1] - hca[j][1], hcb[j][2] - hca[j][2]};
        cb.dx[k] = dv[0], cb.dy[k] = dv[1], cb.dz[k] = dv[2];
        cb.d2[k] = dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2];
        cb.ra[k] = G1.r, cb.rb[k] = G2.r;
        cb.oax[k] = cb.oay[k] = cb.oaz[k] = 0.0;
        cb.obx[k] = cb.oby[k] = cb.obz[k] = -0.0;
        double va[3], wa[3], vb[3], wb[3];
        virtualMotion(k1, hs[j], va, wa);
        virtualMotion(k2, ht[j], vb, wb);
        cb.vax[k] = va[0], cb.vay[k] = va[1], cb.vaz[k] = va[2];
        cb.wax[k] = wa[0], cb.way[k] = wa[1], cb.waz[k] = wa[2];
        cb.vbx[k] = vb[0], cb.vby[k] = vb[1], cb.vbz[k] = vb[2];
        cb.wbx[k] = wb[0], cb.wby[k] = wb[1], cb.wbz[k] = wb[2];
        const double ma = virtualMass(k1, hs[j]), mb = virtualMass(k2, ht[j]);
        cb.r_eff[k] = G1.r * G2.r / (G1.r + G2.r), cb.m_eff[k] = ma * mb / (ma + mb);
        cb.setMaterial(k, mats.pair(G1.mat, G2.mat));
        cb.setHistory(k, P.touch != 0, P.ux, P.uy, P.uz);
      }
      hertzMindlinBatch<true>(cb, dt, s.cohesion);
      for (int k = 0; k < lanes; ++k) {
        const std::size_t j = g + static_cast<std::size_t>(k);
        const std::size_t p = c0 + hit[j];
        storeLane(cb, k, hca[j], fib.ss_pairs[p], fib.ss_res[p]);
        fib.ss_res[p].xa = hs[j], fib.ss_res[p].xb = ht[j];
      }
    }
  });
  // Gather in pair order, on one thread: the same sums for any thread count.
  auto toNodes = [&](std::size_t k, double xi, double sign, const double f[3], const double t[3]) {
    const std::size_t i = static_cast<std::size_t>(b.bond_a[k]),
                      j = static_cast<std::size_t>(b.bond_b[k]);
    const double wi = 1.0 - xi, wj = xi;  // Eq. (11)
    acc[i].fx += sign * wi * f[0], acc[i].fy += sign * wi * f[1], acc[i].fz += sign * wi * f[2];
    acc[j].fx += sign * wj * f[0], acc[j].fy += sign * wj * f[1], acc[j].fz += sign * wj * f[2];
    acc[i].tx += wi * t[0], acc[i].ty += wi * t[1], acc[i].tz += wi * t[2];
    acc[j].tx += wj * t[0], acc[j].ty += wj * t[1], acc[j].tz += wj * t[2];
  };
  auto gather = [&] {
    // The touch flag is read from the pair (40 bytes; the loops above set it as they set
    // the result's), not from the 152-byte result.
    for (std::size_t p = 0; p < fib.es_pairs.size(); ++p) {
      if (!fib.es_pairs[p].touch) continue;
      const SegResult& R = fib.es_res[p];
      const std::int32_t ia = el.e_body[fib.es_pairs[p].a];
      acc[ia].fx += R.f[0], acc[ia].fy += R.f[1], acc[ia].fz += R.f[2];
      acc[ia].tx += R.ta[0], acc[ia].ty += R.ta[1], acc[ia].tz += R.ta[2];
      toNodes(static_cast<std::size_t>(fib.es_pairs[p].s), R.xb, -1.0, R.f, R.tb);
    }
    for (std::size_t p = 0; p < fib.ss_pairs.size(); ++p) {
      if (!fib.ss_pairs[p].touch) continue;
      const SegResult& R = fib.ss_res[p];
      toNodes(static_cast<std::size_t>(fib.ss_pairs[p].a), R.xa, 1.0, R.f, R.ta);
      toNodes(static_cast<std::size_t>(fib.ss_pairs[p].s), R.xb, -1.0, R.f, R.tb);
    }
  };
  // The bond loads read only the nodes' motion and the segment records, and write only
  // their own: they are computed while the gather above runs, on the other threads (the
  // gather alone on one thread left the second idle), and bondForces() adds them.
  // Each thread's bonds kLanes at a time (fibre_bond_batch.hpp: each lane has bondForce's
  // bits, wherever a bond falls among the lanes).
  const std::size_t nb = b.bondCount();
  auto loads = [&](std::size_t k0, std::size_t k1) {
    constexpr int LB = BondBatch::kLanes;
    BondBatch x;
    for (std::size_t g = k0; g < k1; g += LB) {
      const int n = static_cast<int>(std::min<std::size_t>(LB, k1 - g));
      for (int q = 0; q < LB; ++q) {
        const std::size_t k = g + static_cast<std::size_t>(q < n ? q : 0);
        const int i = b.bond_a[k], j = b.bond_b[k];
        double A[3], d[3];
        segmentOf(fib.sg[k], A, d);
        const double va[3] = {b.vx[i], b.vy[i], b.vz[i]}, vb[3] = {b.vx[j], b.vy[j], b.vz[j]};
        const double wa[3] = {b.wx[i], b.wy[i], b.wz[i]}, wb[3] = {b.wx[j], b.wy[j], b.wz[j]};
        x.set(q, d, b.bond_rest_length[k], va, vb, wa, wb, fib.bond_k[k], fib.bond_st[k]);
      }
      bondForceBatch(x, dt);
      for (int q = 0; q < n; ++q)
        x.get(q, fib.bond_st[g + static_cast<std::size_t>(q)],
              fib.bond_load[g + static_cast<std::size_t>(q)]);
    }
  };
  if (parallel && threads > 1) {
    // The other threads start on the loads at once; the first joins them when its gather
    // is done. In blocks handed out as the threads come for them: the gather's share of
    // the work differs from bed to bed (on the loose composite cloud it is a quarter of
    // the loads', and the worker with all the loads held the first thread idle for 40 %
    // of the step).
    constexpr std::size_t kLoadBlock = 128;
    const std::size_t blocks = (nb + kLoadBlock - 1) / kLoadBlock;
#pragma omp parallel num_threads(threads)
    {
      if (omp_get_thread_num() == 0) gather();
#pragma omp for schedule(dynamic, 1) nowait
      for (std::size_t q = 0; q < blocks; ++q)
        loads(q * kLoadBlock, std::min(nb, (q + 1) * kLoadBlock));
    }
  } else {
    gather();
    loads(0, nb);
  }
}

void Engine::Impl::bondForces() {
  // The loads, computed beside the segment gather (segmentForces()), added in bond order.
  const std::size_t nb = b.bondCount();
  auto add = [&](std::size_t k0, std::size_t k1) {
    for (std::size_t k = k0; k < k1; ++k) {
      const int i = b.bond_a[k], j = b.bond_b[k];
      const BondLoad& L = fib.bond_load[k];
      acc[i].fx += L.f[0], acc[i].fy += L.f[1], acc[i].fz += L.f[2];
      acc[j].fx -= L.f[0], acc[j].fy -= L.f[1], acc[j].fz -= L.f[2];
      acc[i].tx += L.ta[0], acc[i].ty += L.ta[1], acc[i].tz += L.ta[2];
      acc[j].tx += L.tb[0], acc[j].ty += L.tb[1], acc[j].tz += L.tb[2];
    }
  };
  if (!(parallel && threads > 1 && fib.own_nodes)) {
    add(0, nb);
    return;
  }
  // Where fibres own their nodes, a run of whole fibres touches no node of another run:
  // each thread adds one run, every node still in bond order (the same bits).
  const int T = threads;
  auto cut = [&](int t) {
    std::size_t k = nb * static_cast<std::size_t>(t) / static_cast<std::size_t>(T);
    while (k > 0 && k < nb && b.bond_fibre[k] == b.bond_fibre[k - 1])
      ++k;
    return k;
  };
#pragma omp parallel for schedule(static, 1) num_threads(T)
  for (int t = 0; t < T; ++t)
    add(cut(t), cut(t + 1));
}

}  // namespace powderbed::dem
