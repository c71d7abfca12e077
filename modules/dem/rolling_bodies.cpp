// Which particles roll freely on walls: they roll as one sphere (spheres, fibres through
// their nodes, single-sphere clumps), touch no other particle, touch a wall with no
// rolling resistance against it, and at every wall contact their material point moves
// with the wall's (no slip, no bounce). Such a particle rolls on at constant speed for
// ever, so a settle criterion on particle speeds may leave it out (SettleRule).
#include "engine_impl.hpp"
#include "wall_geometry.hpp"

namespace powderbed::dem {

std::vector<std::uint8_t> Engine::Impl::rollingFreely(double slip) const {
  const std::size_t n = b.size(), nw = wl.walls.size();
  // 1: touches another particle (a sphere, clump member or fibre segment of another body).
  std::vector<std::uint8_t> touching(n, 0);
  for (const Pair& P : pl.pairs)
    if (P.touch) touching[el.e_body[P.a]] = touching[el.e_body[P.b]] = 1;
  auto touchSegment = [&](std::int32_t k) { touching[b.bond_a[k]] = touching[b.bond_b[k]] = 1; };
  for (std::size_t p = 0; p < fib.es_pairs.size(); ++p) {
    if (!fib.es_res[p].touch) continue;
    touching[el.e_body[fib.es_pairs[p].a]] = 1;
    touchSegment(fib.es_pairs[p].s);
  }
  for (std::size_t p = 0; p < fib.ss_pairs.size(); ++p) {
    if (!fib.ss_res[p].touch) continue;
    touchSegment(fib.ss_pairs[p].a);
    touchSegment(fib.ss_pairs[p].s);
  }
  // Per body: in flight (no contact at all), rolling on its walls (touches one, slips at
  // none) or held (touches another particle, or slips or bounces on a wall).
  enum : std::uint8_t { kInFlight, kRolling, kHeld };
  std::vector<std::uint8_t> state(n, kInFlight);
  const double slip2 = slip * slip;
  for (std::size_t i = 0; i < n; ++i) {
    if (touching[i]) {
      state[i] = kHeld;
      continue;
    }
    if (b.flags[i] & kBodyRemoved) continue;
    const std::int32_t e0 = el.body_e_first[i], e1 = e0 + el.body_e_count[i];
    // A clump of several spheres rocks as it rolls (its centre rises and falls, its
    // members land in turn): it may be met at an instant of clean rolling and still be
    // far from rest. Only bodies that roll as one sphere qualify: spheres, fibre nodes,
    // a clump whose one member sits at its centre.
    if (b.kind[i] == BodyKind::kClump &&
        (e1 - e0 != 1 || el.e_ox[e0] != 0.0 || el.e_oy[e0] != 0.0 || el.e_oz[e0] != 0.0)) {
      state[i] = kHeld;
      continue;
    }
    for (std::int32_t e = e0; e < e1 && state[i] != kHeld; ++e) {
      const double p[3] = {el.es[e].x, el.es[e].y, el.es[e].z};
      for (std::size_t w = 0; w < nw; ++w) {
        if (!wl.w_touch[static_cast<std::size_t>(e) * nw + w]) continue;
        WallContact c;
        if (!wallContact(wl.wall_frames[w], p, el.e_r[e], c)) continue;
        // With rolling resistance on this wall it comes to rest by itself: wait for it.
        // Otherwise the slip at the contact point, as the contact law takes it, decides.
        const WallSpec& W = wl.walls[w].spec;
        bool held = mats.pair(b.material[i], W.material).rolling_friction > 0.0;
        if (!held) {
          const WallPoint q =
              wallPoint(static_cast<std::size_t>(e), static_cast<std::int32_t>(i), W, p, c);
          held = q.vrel[0] * q.vrel[0] + q.vrel[1] * q.vrel[1] + q.vrel[2] * q.vrel[2] >= slip2;
        }
        if (held) {
          state[i] = kHeld;
          break;
        }
        state[i] = kRolling;
      }
    }
  }
  std::vector<std::uint8_t> rolls(n, 0);
  for (std::size_t i = 0; i < n; ++i)
    rolls[i] = state[i] == kRolling;
  // A fibre rolls when one of its nodes at least rolls and none is held: every node then
  // takes the fibre's answer.
  for (std::size_t f = 0; f < b.fibreCount(); ++f) {
    const std::int32_t k0 = b.fibre_first_bond[f], k1 = k0 + b.fibre_bond_count[f];
    bool any = false, held = false;
    for (std::int32_t k = k0; k < k1; ++k)
      for (const std::int32_t node : {b.bond_a[k], b.bond_b[k]}) {
        any = any || state[node] == kRolling;
        held = held || state[node] == kHeld;
      }
    const std::uint8_t answer = any && !held;
    for (std::int32_t k = k0; k < k1; ++k)
      rolls[b.bond_a[k]] = rolls[b.bond_b[k]] = answer;
  }
  return rolls;
}

}  // namespace powderbed::dem
