// The pair loop's batched contact law (hertz_mindlin_batch.hpp) against the one-contact
// functions it must reproduce bit for bit (contact_frame.hpp, hertz_mindlin.hpp), lane by
// lane: sticking and sliding contacts, new ones and old ones, with and without rolling
// friction and DMT cohesion. The one-contact law itself is tested against closed forms in
// dem_contact_law_test.cpp and against LIGGGHTS elsewhere.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

#include "dem/contact_frame.hpp"
#include "dem/hertz_mindlin.hpp"
#include "dem/hertz_mindlin_batch.hpp"
#include "powderbed/materials.hpp"

using namespace powderbed;
using namespace powderbed::dem;

namespace {

struct Contact {
  double d[3], ra, rb, oa[3], ob[3], va[3], wa[3], vb[3], wb[3], r_eff, m_eff, u[3];
  MaterialPair mp;
};

struct Out {
  double f[3], ta[3], tb[3], u[3];
  bool slid;  // the Coulomb cap applied
};

// One contact as the pair loop computed it before the batch: the same geometry, then
// pointVelocity, hertzMindlinForce, momentOf and addRollingTorque. `fibre`: as the fibre
// contacts do it instead (they did it one at a time until 2026-12-17, in a function of
// this arithmetic), the normal d / |d| and side b's arm -n lb from
// the virtual sphere's centre.
Out reference(const Contact& c, double dt, bool cohesion, bool fibre = false) {
  const double d2 = c.d[0] * c.d[0] + c.d[1] * c.d[1] + c.d[2] * c.d[2];
  const double reach = c.ra + c.rb;
  const double dist = std::sqrt(d2);
  const double inv = 1.0 / dist;
  double n[3] = {c.d[0] * inv, c.d[1] * inv, c.d[2] * inv};
  if (fibre)
    for (int k = 0; k < 3; ++k)
      n[k] = c.d[k] / dist;
  const double overlap = reach - dist;
  const double ca = c.ra - 0.5 * overlap, cb = c.rb - 0.5 * overlap;
  const double arm_a[3] = {c.oa[0] + n[0] * ca, c.oa[1] + n[1] * ca, c.oa[2] + n[2] * ca};
  double arm_b[3] = {c.ob[0] - n[0] * cb, c.ob[1] - n[1] * cb, c.ob[2] - n[2] * cb};
  if (fibre)
    for (int k = 0; k < 3; ++k)
      arm_b[k] = -n[k] * cb;
  double pa[3], pb[3];
  pointVelocity(c.va, c.wa, arm_a, pa);
  pointVelocity(c.vb, c.wb, arm_b, pb);
  const double vrel[3] = {pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]};
  Out o;
  std::memcpy(o.u, c.u, sizeof o.u);
  const ContactForce f =
      hertzMindlinForce(n, overlap, vrel, c.r_eff, c.m_eff, c.mp, dt, cohesion, o.u);
  std::memcpy(o.f, f.f, sizeof o.f);
  const double cap =
      c.mp.friction *
      std::max(f.normal + (cohesion ? 4.0 * M_PI * c.r_eff * c.mp.surface_energy : 0.0), 0.0);
  o.slid = cap > 0.0 && f.tangential >= cap * (1.0 - 1e-9);
  momentOf(arm_a, f.f, o.ta);
  reactionMomentOf(arm_b, f.f, o.tb);
  if (c.mp.rolling_friction > 0.0)
    addRollingTorque(c.mp.rolling_friction, c.r_eff, f.elastic, n, c.wa, c.wb, o.ta, o.tb);
  return o;
}

class Maker {
 public:
  explicit Maker(unsigned seed) : rng_(seed) {}
  double uni(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
  bool chance(double p) { return uni(0.0, 1.0) < p; }

  Contact contact() {
    Contact c{};
    c.ra = uni(5e-6, 40e-6), c.rb = uni(5e-6, 40e-6);
    // A direction and a distance that touches: overlaps from 1e-6 to 5 % of the reach.
    double dir[3] = {uni(-1, 1), uni(-1, 1), uni(-1, 1)};
    const double len = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
    const double dist = (c.ra + c.rb) * (1.0 - std::pow(10.0, uni(-6.0, std::log10(0.05))));
    for (int k = 0; k < 3; ++k) {
      c.d[k] = dir[k] / len * dist;
      c.oa[k] = chance(0.5) ? uni(-20e-6, 20e-6) : 0.0;  // a clump member or a sphere
      c.ob[k] = chance(0.5) ? uni(-20e-6, 20e-6) : 0.0;
      c.va[k] = uni(-0.2, 0.2), c.vb[k] = uni(-0.2, 0.2);
      c.wa[k] = uni(-2e3, 2e3), c.wb[k] = uni(-2e3, 2e3);
      c.u[k] = chance(0.3) ? 0.0 : uni(-1e-7, 1e-7);  // new contacts start from zero
    }
    if (chance(0.1)) std::memcpy(c.wb, c.wa, sizeof c.wa);  // no relative spin
    c.r_eff = c.ra * c.rb / (c.ra + c.rb);
    c.m_eff = uni(1e-12, 1e-9);
    c.mp.effective_modulus = uni(1e6, 5e9);
    c.mp.effective_shear = chance(0.05) ? 0.0 : c.mp.effective_modulus * uni(0.2, 0.5);
    c.mp.damping_ratio = uni(0.0, 0.6);
    // Small friction coefficients make many contacts slide.
    c.mp.friction = chance(0.4) ? uni(0.0, 0.05) : uni(0.1, 0.8);
    c.mp.surface_energy = chance(0.5) ? uni(0.0, 0.05) : 0.0;
    c.mp.rolling_friction = chance(0.4) ? uni(0.01, 0.3) : 0.0;
    return c;
  }

 private:
  std::mt19937_64 rng_;
};

void fill(ContactBatch& b, int k, const Contact& c) {
  b.dx[k] = c.d[0], b.dy[k] = c.d[1], b.dz[k] = c.d[2];
  b.d2[k] = c.d[0] * c.d[0] + c.d[1] * c.d[1] + c.d[2] * c.d[2];
  b.ra[k] = c.ra, b.rb[k] = c.rb;
  b.oax[k] = c.oa[0], b.oay[k] = c.oa[1], b.oaz[k] = c.oa[2];
  b.obx[k] = c.ob[0], b.oby[k] = c.ob[1], b.obz[k] = c.ob[2];
  b.vax[k] = c.va[0], b.vay[k] = c.va[1], b.vaz[k] = c.va[2];
  b.wax[k] = c.wa[0], b.way[k] = c.wa[1], b.waz[k] = c.wa[2];
  b.vbx[k] = c.vb[0], b.vby[k] = c.vb[1], b.vbz[k] = c.vb[2];
  b.wbx[k] = c.wb[0], b.wby[k] = c.wb[1], b.wbz[k] = c.wb[2];
  b.r_eff[k] = c.r_eff, b.m_eff[k] = c.m_eff;
  b.setMaterial(k, c.mp);
  b.setHistory(k, true, c.u[0], c.u[1], c.u[2]);
}

// Bit for bit: the same double, not merely close.
void expectSameBits(double got, double want, const char* what, int contact) {
  EXPECT_EQ(std::memcmp(&got, &want, sizeof got), 0)
      << what << " of contact " << contact << ": " << got << " against " << want;
}

// Every output of lane k against the one-contact law's.
void expectLaneMatches(const ContactBatch& b, int k, const Out& want, int contact) {
  const double got[12] = {b.fx[k],  b.fy[k],  b.fz[k],  b.tax[k], b.tay[k], b.taz[k],
                          b.tbx[k], b.tby[k], b.tbz[k], b.ux[k],  b.uy[k],  b.uz[k]};
  const double ref[12] = {want.f[0],  want.f[1],  want.f[2],  want.ta[0], want.ta[1], want.ta[2],
                          want.tb[0], want.tb[1], want.tb[2], want.u[0],  want.u[1],  want.u[2]};
  const char* names[12] = {"fx",  "fy",  "fz",  "tax", "tay", "taz",
                           "tbx", "tby", "tbz", "ux",  "uy",  "uz"};
  for (int q = 0; q < 12; ++q)
    expectSameBits(got[q], ref[q], names[q], contact);
}

}  // namespace

TEST(ContactBatch, EveryLaneHasTheBitsOfTheOneContactLaw) {
  constexpr int L = ContactBatch::kLanes;
  constexpr double dt = 5.07e-9;
  Maker make(20261217);
  int sliding = 0, rolling = 0, fresh = 0;
  for (int round = 0; round < 4000; ++round) {
    const bool cohesion = round % 2 == 1;
    Contact c[L];
    ContactBatch b;
    for (int k = 0; k < L; ++k) {
      c[k] = make.contact();
      fill(b, k, c[k]);
    }
    hertzMindlinBatch(b, dt, cohesion);
    for (int k = 0; k < L; ++k) {
      const Out want = reference(c[k], dt, cohesion);
      const int id = round * L + k;
      expectLaneMatches(b, k, want, id);
      if (HasFailure()) return;
      // What the cases covered.
      sliding += want.slid ? 1 : 0;
      rolling += c[k].mp.rolling_friction > 0.0 ? 1 : 0;
      fresh += c[k].u[0] == 0.0 ? 1 : 0;
    }
  }
  EXPECT_GT(sliding, 1000);
  EXPECT_GT(rolling, 1000);
  EXPECT_GT(fresh, 1000);
}

TEST(ContactBatch, AnAllStickingBatchAndAnAllSlidingBatchAgreeWithTheOneContactLaw) {
  // The kernel skips its Coulomb and rolling branches when no lane needs them: batches in
  // which no lane slides or rolls, and in which every lane does.
  constexpr int L = ContactBatch::kLanes;
  Maker make(7);
  for (const double friction : {10.0, 1e-4}) {
    for (const double rolling : {0.0, 0.2}) {
      Contact c[L];
      ContactBatch b;
      for (int k = 0; k < L; ++k) {
        c[k] = make.contact();
        c[k].mp.friction = friction;
        c[k].mp.rolling_friction = rolling;
        fill(b, k, c[k]);
      }
      hertzMindlinBatch(b, 1e-7, false);
      for (int k = 0; k < L; ++k)
        expectLaneMatches(b, k, reference(c[k], 1e-7, false), k);
    }
  }
}

TEST(ContactBatch, TheFibreVariantHasTheBitsOfTheFibreContacts) {
  // The element-segment contacts: the normal by division, side b's arm from the virtual
  // sphere's centre given as an offset of -0.0 (so that -0.0 - x is -x, zeros included).
  // Some normals along an axis, whose other components are exact zeros.
  constexpr int L = ContactBatch::kLanes;
  Maker make(99);
  for (int round = 0; round < 2000; ++round) {
    Contact c[L];
    ContactBatch b;
    for (int k = 0; k < L; ++k) {
      c[k] = make.contact();
      if (round % 4 == 0) c[k].d[1] = c[k].d[2] = 0.0;
      fill(b, k, c[k]);
      b.obx[k] = b.oby[k] = b.obz[k] = -0.0;
    }
    hertzMindlinBatch<true>(b, 5.07e-9, round % 2 == 1);
    for (int k = 0; k < L; ++k) {
      expectLaneMatches(b, k, reference(c[k], 5.07e-9, round % 2 == 1, true), round * L + k);
      if (HasFailure()) return;
    }
  }
}
