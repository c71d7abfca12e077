// bondForce() of fibre_bond.hpp for several bonds at once, operation for operation on the
// lanes of a vector register (simd_lanes.hpp): every lane's load and new state have the
// bits of the one-bond function (tests/modules/dem_bond_batch_test.cpp). A bond's chain of
// five square roots and five divisions is long; the lanes overlap four of them.
#pragma once

#include "fibre_bond.hpp"
#include "simd_lanes.hpp"

namespace powderbed::dem {

/// The inputs, state and load of up to kLanes bonds, one array entry per bond (lane), as
/// bondForce() takes them: the bond vector d (node a to node b), the rest length, the two
/// nodes' velocities and spins, the stiffness and damping, and the incremental state.
struct alignas(32) BondBatch {
  static constexpr int kLanes = lanes::kLanes;
  double d[3][kLanes], l0[kLanes];
  double va[3][kLanes], vb[3][kLanes], wa[3][kLanes], wb[3][kLanes];
  double kn[kLanes], ks[kLanes], kt[kLanes], kb[kLanes];
  double cn[kLanes], cs[kLanes], ct[kLanes], cb[kLanes];
  double fs[3][kLanes], twist[kLanes], mb[3][kLanes];  // in and out: the bond's state
  double f[3][kLanes], ta[3][kLanes], tb[3][kLanes];   // out: the load

  /// Lane k from one bond's inputs and state.
  void set(int k, const double dv[3], double rest, const double v_a[3], const double v_b[3],
           const double w_a[3], const double w_b[3], const BondStiffness& s, const BondState& st) {
    for (int c = 0; c < 3; ++c) {
      d[c][k] = dv[c];
      va[c][k] = v_a[c], vb[c][k] = v_b[c], wa[c][k] = w_a[c], wb[c][k] = w_b[c];
      fs[c][k] = st.fs[c], mb[c][k] = st.mb[c];
    }
    l0[k] = rest, twist[k] = st.twist;
    kn[k] = s.kn, ks[k] = s.ks, kt[k] = s.kt, kb[k] = s.kb;
    cn[k] = s.cn, cs[k] = s.cs, ct[k] = s.ct, cb[k] = s.cb;
  }
  /// Lane k's new state and load.
  void get(int k, BondState& st, BondLoad& load) const {
    for (int c = 0; c < 3; ++c) {
      st.fs[c] = fs[c][k], st.mb[c] = mb[c][k];
      load.f[c] = f[c][k], load.ta[c] = ta[c][k], load.tb[c] = tb[c][k];
    }
    st.twist = twist[k];
  }
};

/// bondForce() on every lane of `x` (a step of length dt).
inline void bondForceBatch(BondBatch& x, double dt) {
  using lanes::load;
  using lanes::splat;
  using lanes::sqrtOf;
  using lanes::store;
  using lanes::Vec;
  struct V3 {
    Vec c[3];
  };
  auto get3 = [](const double(&a)[3][BondBatch::kLanes]) {
    return V3{{load(a[0]), load(a[1]), load(a[2])}};
  };
  auto dot = [](const V3& a, const V3& b) {
    return a.c[0] * b.c[0] + a.c[1] * b.c[1] + a.c[2] * b.c[2];
  };
  auto cross = [](const V3& a, const V3& b) {
    return V3{{a.c[1] * b.c[2] - a.c[2] * b.c[1], a.c[2] * b.c[0] - a.c[0] * b.c[2],
               a.c[0] * b.c[1] - a.c[1] * b.c[0]}};
  };
  const V3 d = get3(x.d);
  const Vec l = sqrtOf(dot(d, d));
  const V3 n{{d.c[0] / l, d.c[1] / l, d.c[2] / l}};
  // The stored shear force and bending moment kept perpendicular to the bond, rescaled
  // to their old magnitude where anything is left.
  auto perpendicular = [&](V3 v) {
    const Vec before = sqrtOf(dot(v, v));
    const Vec along = dot(v, n);
    for (int c = 0; c < 3; ++c)
      v.c[c] = v.c[c] - along * n.c[c];
    const Vec after = sqrtOf(dot(v, v));
    const auto rescale = after > 0.0;
    for (int c = 0; c < 3; ++c)
      v.c[c] = rescale ? v.c[c] * (before / after) : v.c[c];
    return v;
  };
  V3 fs = perpendicular(get3(x.fs));
  V3 mb = perpendicular(get3(x.mb));
  const V3 wa = get3(x.wa), wb = get3(x.wb), va = get3(x.va), vb = get3(x.vb);
  const V3 wsum{{wa.c[0] + wb.c[0], wa.c[1] + wb.c[1], wa.c[2] + wb.c[2]}};
  const V3 spin = cross(wsum, d);
  V3 vrel;
  for (int c = 0; c < 3; ++c)
    vrel.c[c] = vb.c[c] - va.c[c] - 0.5 * spin.c[c];
  const Vec vn = dot(vrel, n);
  V3 vs, wrel, wbend;
  for (int c = 0; c < 3; ++c)
    vs.c[c] = vrel.c[c] - vn * n.c[c], wrel.c[c] = wb.c[c] - wa.c[c];
  const Vec wt = dot(wrel, n);
  for (int c = 0; c < 3; ++c)
    wbend.c[c] = wrel.c[c] - wt * n.c[c];
  const Vec ks = load(x.ks), kb = load(x.kb), h = splat(dt);
  for (int c = 0; c < 3; ++c) {
    fs.c[c] = fs.c[c] + ks * vs.c[c] * h;
    mb.c[c] = mb.c[c] + kb * wbend.c[c] * h;
  }
  const Vec twist = load(x.twist) + load(x.kt) * wt * h;
  const Vec fn = load(x.kn) * (l - load(x.l0)) + load(x.cn) * vn;
  const Vec cs = load(x.cs), ct = load(x.ct), cb = load(x.cb);
  V3 shear;
  for (int c = 0; c < 3; ++c) {
    shear.c[c] = fs.c[c] + cs * vs.c[c];
    store(x.f[c], fn * n.c[c] + shear.c[c]);
  }
  const V3 half{{0.5 * d.c[0], 0.5 * d.c[1], 0.5 * d.c[2]}};
  const V3 couple = cross(half, shear);
  for (int c = 0; c < 3; ++c) {
    const Vec m = (twist + ct * wt) * n.c[c] + mb.c[c] + cb * wbend.c[c];
    store(x.ta[c], m + couple.c[c]);
    store(x.tb[c], -m + couple.c[c]);
    store(x.fs[c], fs.c[c]);
    store(x.mb[c], mb.c[c]);
  }
  store(x.twist, twist);
}

}  // namespace powderbed::dem
