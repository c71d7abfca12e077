// The contact law (hertz_mindlin.hpp) and the fibre bond (fibre_bond.hpp) on their own,
// against closed forms written out here from the spec's equations, not from the code.
#include <gtest/gtest.h>

#include <cmath>

#include "dem/fibre_bond.hpp"
#include "dem/hertz_mindlin.hpp"
#include "powderbed/materials.hpp"

using namespace powderbed;
using namespace powderbed::dem;

namespace {

// PA12 of Table 1, with a surface energy so that DMT can be switched on.
constexpr double kE = 3.9e6, kNu = 0.39, kRest = 0.5, kMu = 0.5, kGamma = 0.02;

struct Pa12Pair {
  MaterialTable t;
  std::int32_t id = t.add({"PA12x", 1020.0, kE, kNu, kRest, kMu, kGamma, {}});
  const MaterialPair& mp = t.pair(id, id);
};

// Eq. (4) for two identical materials: 1/E* = 2 (1 - nu^2) / E, 1/G* = 2 (2 - nu) / G.
double effectiveModulus() {
  return kE / (2.0 * (1.0 - kNu * kNu));
}
double effectiveShear() {
  const double G = kE / (2.0 * (1.0 + kNu));
  return G / (2.0 * (2.0 - kNu));
}
// Eq. (5): beta = -ln e / sqrt(ln^2 e + pi^2).
double beta() {
  const double l = std::log(kRest);
  return -l / std::sqrt(l * l + M_PI * M_PI);
}

constexpr double kR = 12.5e-6;  // R* of two 25 um spheres
constexpr double kM = 3.3e-11;  // m*, kg
constexpr double kDt = 1e-8;

}  // namespace

TEST(HertzMindlin, StaticOverlapGivesTheHertzForceAlongTheNormal) {
  Pa12Pair p;
  const double n[3] = {0.0, 0.6, 0.8}, v[3] = {0, 0, 0};
  double shear[3] = {0, 0, 0};
  const double delta = 0.4e-6;
  const ContactForce c = hertzMindlinForce(n, delta, v, kR, kM, p.mp, kDt, false, shear);
  const double hertz = 4.0 / 3.0 * effectiveModulus() * std::sqrt(kR) * std::pow(delta, 1.5);
  EXPECT_NEAR(c.normal, hertz, 1e-12 * hertz);
  EXPECT_NEAR(c.elastic, hertz, 1e-12 * hertz);
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(c.f[k], -hertz * n[k], 1e-12 * hertz);  // a is pushed away from b
  EXPECT_EQ(c.tangential, 0.0);
}

TEST(HertzMindlin, ApproachAddsTheEq5DampingAndDmtSubtractsItsConstantPull) {
  Pa12Pair p;
  const double n[3] = {1, 0, 0};
  const double delta = 0.3e-6, vn = -0.05;  // b approaches a
  const double v[3] = {vn, 0, 0};
  const double kn = 2.0 * effectiveModulus() * std::sqrt(kR * delta);
  const double eta = 2.0 * std::sqrt(5.0 / 6.0) * beta() * std::sqrt(kM * kn);
  const double elastic = 4.0 / 3.0 * effectiveModulus() * std::sqrt(kR) * std::pow(delta, 1.5);
  double shear[3] = {0, 0, 0};
  const ContactForce plain = hertzMindlinForce(n, delta, v, kR, kM, p.mp, kDt, false, shear);
  EXPECT_NEAR(plain.normal, elastic - eta * vn, 1e-12 * elastic);
  const ContactForce dmt = hertzMindlinForce(n, delta, v, kR, kM, p.mp, kDt, true, shear);
  EXPECT_NEAR(dmt.normal, elastic - eta * vn - 4.0 * M_PI * kR * kGamma, 1e-12 * elastic);
  EXPECT_NEAR(dmt.f[0], -dmt.normal, 1e-12 * elastic);
}

TEST(HertzMindlin, TangentialSpringAndDampingBelowTheCoulombCap) {
  Pa12Pair p;
  const double n[3] = {0, 0, 1};
  const double delta = 0.5e-6, vt = 1e-3;  // slow slip along x
  const double v[3] = {vt, 0, 0};
  double shear[3] = {0, 0, 0};
  const ContactForce c = hertzMindlinForce(n, delta, v, kR, kM, p.mp, kDt, false, shear);
  const double ks = 8.0 * effectiveShear() * std::sqrt(kR * delta);
  const double kn = 2.0 * effectiveModulus() * std::sqrt(kR * delta);
  const double eta = 2.0 * std::sqrt(5.0 / 6.0) * beta() * std::sqrt(kM * kn);
  const double ft = ks * vt * kDt + eta * vt;  // a is dragged along b's slip
  ASSERT_LT(ft, kMu * c.normal);
  EXPECT_NEAR(c.f[0], ft, 1e-12 * ft);
  EXPECT_NEAR(c.tangential, ft, 1e-12 * ft);
  EXPECT_NEAR(shear[0], vt * kDt, 1e-20);
  EXPECT_EQ(shear[2], 0.0);
  // History along the normal (a contact that turned) is projected out first.
  double turned[3] = {2e-9, 0, 5e-9};
  hertzMindlinForce(n, delta, v, kR, kM, p.mp, kDt, false, turned);
  EXPECT_NEAR(turned[0], 2e-9 + vt * kDt, 1e-20);
  EXPECT_EQ(turned[2], 0.0);
}

TEST(HertzMindlin, SlidingIsCappedAtMuTimesTheRepulsionAndTheSpringIsReset) {
  Pa12Pair p;
  const double n[3] = {0, 0, 1};
  const double delta = 0.5e-6, vt = 2.0;  // fast slip: far beyond the cap
  const double v[3] = {0, vt, 0};
  double shear[3] = {0, 0, 0};
  const ContactForce c = hertzMindlinForce(n, delta, v, kR, kM, p.mp, kDt, false, shear);
  const double cap = kMu * c.normal;
  EXPECT_NEAR(c.tangential, cap, 1e-12 * cap);
  EXPECT_NEAR(c.f[1], cap, 1e-12 * cap);
  // The stored spring is what, with the damping, gives exactly the cap.
  const double ks = 8.0 * effectiveShear() * std::sqrt(kR * delta);
  const double kn = 2.0 * effectiveModulus() * std::sqrt(kR * delta);
  const double eta = 2.0 * std::sqrt(5.0 / 6.0) * beta() * std::sqrt(kM * kn);
  EXPECT_NEAR(ks * shear[1] + eta * vt, cap, 1e-9 * cap);
}

TEST(HertzMindlin, RollingTorqueOpposesTheRelativeSpinAndLeavesTwistingFree) {
  const double n[3] = {0, 0, 1};
  const double wa[3] = {3.0, 0.0, 4.0}, wb[3] = {0, 0, 0};  // rolling about x, twisting about z
  double ta[3] = {0, 0, 0}, tb[3] = {0, 0, 0};
  const double mu_r = 0.1, elastic = 2e-6;
  addRollingTorque(mu_r, kR, elastic, n, wa, wb, ta, tb);
  // -mu_r R* F w/|w|, |w| = 5, with its z (normal) part removed.
  const double s = mu_r * kR * elastic / 5.0;
  EXPECT_NEAR(ta[0], -3.0 * s, 1e-12 * s);
  EXPECT_EQ(ta[1], 0.0);
  EXPECT_NEAR(ta[2], 0.0, 1e-30);
  EXPECT_NEAR(tb[0], 3.0 * s, 1e-12 * s);
  double none[3] = {0, 0, 0};
  addRollingTorque(mu_r, kR, elastic, n, wb, wb, none, none);  // no relative spin: nothing
  EXPECT_EQ(none[0], 0.0);
}

namespace {

// An 8 um glass fibre segment (Table 1's E reduced 500 times as in the spec).
constexpr double kFE = 145.0e6, kFG = kFE / (2.0 * (1.0 + 0.21)), kFr = 4e-6, kFl = 20e-6;
constexpr double kFm = 2.6e-12, kFJ = 1.7e-23, kFbeta = 0.03;

}  // namespace

// Eq. (9): the Euler-Bernoulli beam's stiffnesses with A = pi r^2, I = pi r^4 / 4 and
// J = pi r^4 / 2; Eq. (12): c = beta sqrt(2 m k), beta sqrt(2 J k).
TEST(FibreBond, StiffnessesAreTheBeamElementsOfEq9) {
  const BondStiffness k = bondStiffness(kFE, kFG, kFr, kFl, kFm, kFJ, kFbeta);
  const double A = M_PI * kFr * kFr, I = M_PI * std::pow(kFr, 4) / 4.0, J = 2.0 * I;
  EXPECT_NEAR(k.kn, kFE * A / kFl, 1e-12 * k.kn);
  EXPECT_NEAR(k.ks, 12.0 * kFE * I / std::pow(kFl, 3), 1e-12 * k.ks);
  EXPECT_NEAR(k.kt, kFG * J / kFl, 1e-12 * k.kt);
  EXPECT_NEAR(k.kb, kFE * I / kFl, 1e-12 * k.kb);
  EXPECT_NEAR(k.cn, kFbeta * std::sqrt(2.0 * kFm * k.kn), 1e-12 * k.cn);
  EXPECT_NEAR(k.cb, kFbeta * std::sqrt(2.0 * kFJ * k.kb), 1e-12 * k.cb);
}

TEST(FibreBond, StretchPullsTheNodesTogetherWithKnTimesTheExtension) {
  const BondStiffness k = bondStiffness(kFE, kFG, kFr, kFl, kFm, kFJ, kFbeta);
  const double ext = 0.01 * kFl;
  const double d[3] = {0.0, kFl + ext, 0.0}, z[3] = {0, 0, 0};
  BondState st;
  const BondLoad L = bondForce(d, kFl, z, z, z, z, k, 1e-9, st);
  EXPECT_NEAR(L.f[1], k.kn * ext, 1e-9 * k.kn * ext);  // a pulled towards b (+y)
  EXPECT_EQ(L.f[0], 0.0);
  EXPECT_EQ(L.ta[0], 0.0);
  EXPECT_EQ(L.tb[2], 0.0);
}

TEST(FibreBond, TwistAndShearBuildUpIncrementallyWithTheirDamping) {
  const BondStiffness k = bondStiffness(kFE, kFG, kFr, kFl, kFm, kFJ, kFbeta);
  const double d[3] = {kFl, 0, 0}, z[3] = {0, 0, 0}, dt = 1e-9;
  // Twist: b spins about the bond's axis (x) relative to a, for one step.
  {
    BondState st;
    const double wb[3] = {10.0, 0, 0};
    const BondLoad L = bondForce(d, kFl, z, z, z, wb, k, dt, st);
    const double m = k.kt * 10.0 * dt + k.ct * 10.0;
    EXPECT_NEAR(L.ta[0], m, 1e-12 * m);  // a is turned along with b
    EXPECT_NEAR(L.tb[0], -m, 1e-12 * m);
    EXPECT_NEAR(st.twist, k.kt * 10.0 * dt, 1e-12 * k.kt * 10.0 * dt);
  }
  // Shear: b moves sideways (y) relative to a for two steps; the shear force acts at the
  // midpoint, so each node also gets the couple (d / 2) x F_s.
  {
    BondState st;
    const double vb[3] = {0, 0.01, 0};
    bondForce(d, kFl, z, vb, z, z, k, dt, st);
    const BondLoad L = bondForce(d, kFl, z, vb, z, z, k, dt, st);
    const double fs = 2.0 * k.ks * 0.01 * dt + k.cs * 0.01;
    EXPECT_NEAR(L.f[1], fs, 1e-12 * fs);
    EXPECT_NEAR(L.f[0], 0.0, 1e-12 * fs);
    const double couple = 0.5 * kFl * fs;  // (d/2) x (0, fs, 0) = (0, 0, l fs / 2)
    EXPECT_NEAR(L.ta[2], couple, 1e-12 * couple);
    EXPECT_NEAR(L.tb[2], couple, 1e-12 * couple);
  }
}
