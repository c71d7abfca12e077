// Flexible fibres: bonds against beam theory and vibration frequency, virtual-sphere
// contacts against Hertz and Eq. (11), conservation, and a settling pile.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "dem/engine.hpp"
#include "powderbed/segment_closest.hpp"

using namespace powderbed;
using namespace powderbed::dem;

namespace {

constexpr double kR = 4e-6;    // fibre radius (spec: d = 8 um)
constexpr double kL = 100e-6;  // node spacing

struct Fibre {
  MaterialTable mats;
  std::int32_t glass = mats.find("glass_fibre");
  std::int32_t steel = mats.find("steel_316L");
  std::int32_t pa12 = mats.find("PA12");
  double rho = mats[glass].density, E = mats[glass].youngs_modulus;
  double I = M_PI * kR * kR * kR * kR / 4;
  // A straight fibre of n segments from `start` along `dir`, lumped masses.
  std::size_t add(BodyStore& b, std::array<double, 3> start, std::array<double, 3> dir, int n,
                  double seg = kL) {
    std::vector<std::array<double, 3>> nodes;
    std::vector<double> m, j;
    const double mass = rho * (M_PI * kR * kR * n * seg + 4.0 / 3.0 * M_PI * kR * kR * kR);
    for (int k = 0; k <= n; ++k) {
      nodes.push_back(
          {start[0] + k * seg * dir[0], start[1] + k * seg * dir[1], start[2] + k * seg * dir[2]});
      m.push_back(mass / n * ((k == 0 || k == n) ? 0.5 : 1.0));
      j.push_back(0.4 * m.back() * kR * kR);
    }
    return b.addFibre(nodes, kR, glass, m, j);
  }
};

EngineSettings quiet(double beta = 0.03) {
  EngineSettings s;
  s.gravity = {0, 0, 0};
  s.bond_damping = beta;
  s.cohesion = false;
  return s;
}

}  // namespace

TEST(DemFibre, AxialVibrationAtTheFrequencyOfKnAndTheNodeMasses) {
  Fibre f;
  BodyStore b;
  f.add(b, {0, 0, 0}, {1, 0, 0}, 1);
  b.px[1] += 0.01 * kL;  // stretched by 1 %
  Engine eng(b, f.mats, quiet(0.0));
  const double kn = f.E * M_PI * kR * kR / kL;
  const double m = b.mass[0];  // each node; reduced mass m / 2
  const double period = 2 * M_PI / std::sqrt(2 * kn / m);
  // Time between upward zero crossings of the extension, over ~6 periods.
  std::vector<double> up;
  double prev = 0.01 * kL;
  const long long steps = static_cast<long long>(6.3 * period / eng.dt());
  for (long long k = 0; k < steps; ++k) {
    eng.step();
    const auto& s = eng.bodies();
    const double ext = (s.px[s.indexOf(1)] - s.px[s.indexOf(0)]) - kL;
    if (prev < 0 && ext >= 0) up.push_back(eng.time() - eng.dt() * ext / (ext - prev));
    prev = ext;
  }
  ASSERT_GE(up.size(), 5u);
  const double measured = (up.back() - up.front()) / (up.size() - 1);
  std::printf("axial period: measured %.6g s, sqrt(2 k_n / m_node) gives %.6g s (ratio %.5f)\n",
              measured, period, measured / period);
  EXPECT_NEAR(measured / period, 1.0, 0.02) << measured << " vs " << period;
}

TEST(DemFibre, BendingMomentGivesTheDeflectionKbPredicts) {
  // Node 0 clamped (frozen), a moment M about z on node 1: the tip rotates by M / k_b,
  // k_b = E I / l, and deflects by l theta / 2 = M l^2 / (2 E I) with no shear force.
  Fibre f;
  BodyStore b;
  f.add(b, {0, 0, 0}, {1, 0, 0}, 1);
  Engine eng(b, f.mats, quiet(0.7));
  eng.setFrozen(0, true);
  const double kb = f.E * f.I / kL;
  const double M = 0.01 * kb;  // theta = 0.01 rad
  eng.setExternalTorque(1, {0, 0, M});
  eng.step(static_cast<long long>(2e-3 / eng.dt()));
  const auto& s = eng.bodies();
  const double w = s.py[s.indexOf(1)];
  std::printf("pure moment: deflection / (M l^2 / 2EI) = %.5f\n",
              w / (M * kL * kL / (2 * f.E * f.I)));
  EXPECT_NEAR(w / (M * kL * kL / (2 * f.E * f.I)), 1.0, 0.02) << w;
  EXPECT_NEAR(s.px[s.indexOf(1)] / kL, 1.0, 1e-4);
}

TEST(DemFibre, ThreeSegmentCantileverBendsAsBeamTheoryPredicts) {
  // Clamped at node 0, a tip load P suddenly applied and no damping: every node
  // oscillates about its static deflection, so the time average over many periods is
  // the static w(x) = P x^2 (3 L - x) / (6 E I) of Euler-Bernoulli beam theory.
  Fibre f;
  BodyStore b;
  f.add(b, {0, 0, 0}, {1, 0, 0}, 3);
  Engine eng(b, f.mats, quiet(0.0));
  eng.setFrozen(0, true);
  const double L = 3 * kL;
  const double P = 0.005 * 3 * f.E * f.I / (L * L);  // tip deflection 0.5 % of L
  eng.setExternalForce(3, {0, P, 0});
  eng.step(static_cast<long long>(2e-3 / eng.dt()));
  std::array<double, 4> mean{};
  const int samples = 4000;
  const long long every = static_cast<long long>(2e-6 / eng.dt());  // over 8 ms
  for (int k = 0; k < samples; ++k) {
    eng.step(every);
    const auto& s = eng.bodies();
    for (int n = 1; n <= 3; ++n)
      mean[n] += s.py[s.indexOf(n)] / samples;
  }
  for (int n = 1; n <= 3; ++n) {
    const double x = n * kL;
    const double theory = P * x * x * (3 * L - x) / (6 * f.E * f.I);
    std::printf("cantilever node %d: mean deflection / beam theory = %.5f\n", n, mean[n] / theory);
    EXPECT_NEAR(mean[n] / theory, 1.0, 0.05) << "node " << n << ": " << mean[n] << " vs " << theory;
  }
}

TEST(DemFibre, SpinningFreeFibreConservesAngularMomentum) {
  Fibre f;
  BodyStore b;
  f.add(b, {-1.5 * kL, 0, 0}, {1, 0, 0}, 3);
  Engine eng(b, f.mats, quiet());
  const double w = 2000.0;  // rad/s about z
  for (int k = 0; k < 4; ++k) {
    const double x = (k - 1.5) * kL;
    eng.setVelocity(k, {0, w * x, 0}, {0, 0, w});
  }
  auto angularMomentum = [&]() {
    const auto& s = eng.bodies();
    std::array<double, 3> L{0, 0, 0};
    for (std::size_t i = 0; i < s.size(); ++i) {
      L[0] += s.mass[i] * (s.py[i] * s.vz[i] - s.pz[i] * s.vy[i]) + s.ix[i] * s.wx[i];
      L[1] += s.mass[i] * (s.pz[i] * s.vx[i] - s.px[i] * s.vz[i]) + s.ix[i] * s.wy[i];
      L[2] += s.mass[i] * (s.px[i] * s.vy[i] - s.py[i] * s.vx[i]) + s.ix[i] * s.wz[i];
    }
    return L;
  };
  const auto L0 = angularMomentum();
  eng.step(static_cast<long long>(2 * M_PI / w / eng.dt()));  // one turn
  const auto L1 = angularMomentum();
  std::printf("spinning fibre: L_z after one turn / before = %.15f\n", L1[2] / L0[2]);
  EXPECT_NEAR(L1[2] / L0[2], 1.0, 1e-9);
  EXPECT_NEAR(L1[0], 0.0, 1e-9 * std::abs(L0[2]));
  EXPECT_NEAR(L1[1], 0.0, 1e-9 * std::abs(L0[2]));
  // It turned as a rigid rod: the ends are still 3 l apart.
  const auto& s = eng.bodies();
  EXPECT_NEAR(
      std::hypot(s.px[s.indexOf(3)] - s.px[s.indexOf(0)], s.py[s.indexOf(3)] - s.py[s.indexOf(0)]) /
          (3 * kL),
      1.0, 1e-3);
}

TEST(DemFibre, CrossingFibresPushAlongTheCommonNormalWithHertzForce) {
  Fibre f;
  BodyStore b;
  const double delta = 0.1e-6;
  f.add(b, {-kL / 2, 0, 0}, {1, 0, 0}, 1);               // along x at z = 0
  f.add(b, {0, -kL / 2, 2 * kR - delta}, {0, 1, 0}, 1);  // along y, above, crossing
  Engine eng(b, f.mats, quiet());
  ASSERT_EQ(eng.contactCount(), 1u);
  const BedProduct bed = eng.snapshot();
  ASSERT_EQ(bed.contacts.size(), 1u);
  const auto& fn = bed.contacts.normal_force[0];
  // Hertz between two virtual spheres of radius r: R* = r / 2, E* = E / (2 (1 - nu^2)).
  const double nu = f.mats[f.glass].poisson_ratio;
  const double Estar = f.E / (2 * (1 - nu * nu));
  const double hertz = 4.0 / 3.0 * Estar * std::sqrt(kR / 2) * std::pow(delta, 1.5);
  EXPECT_NEAR(std::abs(fn[2]) / hertz, 1.0, 1e-6);
  EXPECT_NEAR(fn[0], 0.0, 1e-9 * hertz);
  EXPECT_NEAR(fn[1], 0.0, 1e-9 * hertz);
  // At the crossing point, and the upper fibre's two nodes are pushed up equally.
  EXPECT_NEAR(bed.contacts.point[0][0], 0.0, 1e-12);
  EXPECT_NEAR(bed.contacts.point[0][1], 0.0, 1e-12);
  eng.step();
  const auto& s = eng.bodies();
  const double v2 = s.vz[s.indexOf(2)], v3 = s.vz[s.indexOf(3)];
  EXPECT_GT(v2, 0.0);
  EXPECT_NEAR(v2 / v3, 1.0, 1e-6);
  EXPECT_LT(s.vz[s.indexOf(0)], 0.0);
}

TEST(DemFibre, ParallelAndEndCapContactsAndNoDoubleCountAtAJoint) {
  Fibre f;
  BodyStore b;
  // Two parallel fibres side by side, slightly overlapping: one contact, along y.
  f.add(b, {0, 0, 0}, {1, 0, 0}, 1);
  f.add(b, {0.5 * kL, 2 * kR - 0.05e-6, 0}, {1, 0, 0}, 1);
  // A sphere touching a two-segment fibre right at its middle node (a joint).
  f.add(b, {0, 100e-6, 0}, {1, 0, 0}, 2);
  const double rs = 10e-6;
  b.addSphere({kL, 100e-6, kR + rs - 0.05e-6}, rs, f.pa12, 1020.0);
  // A sphere touching a fibre's end cap along the axis.
  f.add(b, {0, 200e-6, 0}, {1, 0, 0}, 1);
  b.addSphere({-kR - rs + 0.05e-6, 200e-6, 0}, rs, f.pa12, 1020.0);
  Engine eng(b, f.mats, quiet());
  EXPECT_EQ(eng.contactCount(), 3u);
  const BedProduct bed = eng.snapshot();
  for (std::size_t c = 0; c < bed.contacts.size(); ++c) {
    const auto& p = bed.contacts.point[c];
    const auto& fn = bed.contacts.normal_force[c];
    const double mag = std::hypot(fn[0], fn[1], fn[2]);
    if (p[1] < 50e-6) {  // the parallel pair, in the overlap x in [0.5 l, l]
      EXPECT_NEAR(std::abs(fn[1]) / mag, 1.0, 1e-9);
      EXPECT_NEAR(p[0], 0.75 * kL, 1e-9);
    } else if (p[1] < 150e-6) {
      EXPECT_NEAR(std::abs(fn[2]) / mag, 1.0, 1e-9);  // at the joint, along z
    } else {
      EXPECT_NEAR(std::abs(fn[0]) / mag, 1.0, 1e-9);  // on the cap, along the axis
    }
  }
}

TEST(DemFibre, SphereOnAFibreLyingOnAPlateReboundsAsFromANodeSphere) {
  Fibre f;
  // The sphere falls onto the fibre's middle; the reference: the same sphere onto one
  // sphere of the fibre's radius and mass lying on the plate.
  auto run = [&](bool fibre, double xi, double* restitution, double* torque_ratio) {
    BodyStore b;
    const double rs = 15e-6;
    double mass = 0;
    if (fibre) {
      f.add(b, {-kL / 2, 0, kR}, {1, 0, 0}, 1);
      mass = b.mass[0] + b.mass[1];
    } else {
      const double m = f.rho * (M_PI * kR * kR * kL + 4.0 / 3.0 * M_PI * kR * kR * kR);
      b.addSphere({0, 0, kR}, kR, f.glass, m / (4.0 / 3.0 * M_PI * kR * kR * kR));
      mass = m;
    }
    (void)mass;
    const double x = -kL / 2 + xi * kL;
    b.addSphere({x, 0, 2 * kR + rs + 0.2e-6}, rs, f.glass, f.rho);
    EngineSettings s;
    s.cohesion = false;
    WallSpec plate;
    plate.material = f.steel;
    Engine eng(b, f.mats, s, {plate});
    const std::int64_t sphere = fibre ? 2 : 1;
    // Let the fibre settle on the plate under gravity, the sphere held clear.
    eng.setFrozen(sphere, true);
    eng.step(static_cast<long long>(2e-3 / eng.dt()));
    eng.setFrozen(sphere, false);
    const double v0 = 0.05;
    eng.setVelocity(sphere, {0, 0, -v0}, {0, 0, 0});
    double vmax_up = 0;
    for (long long k = 0; k < static_cast<long long>(0.2e-3 / eng.dt()); ++k) {
      eng.step();
      const auto& st = eng.bodies();
      vmax_up = std::max(vmax_up, st.vz[st.indexOf(sphere)]);
    }
    *restitution = vmax_up / v0;
    if (torque_ratio) {
      // Static: let it come to rest on the fibre, then read the plate's moment about
      // the fibre's centre: the node forces split as (1 - xi, xi).
      eng.step(static_cast<long long>(20e-3 / eng.dt()));
      const auto F = eng.wallForce(0), T = eng.wallTorque(0);
      *torque_ratio = T[1] / (F[2] * kL);
    }
  };
  double e_fibre = 0, e_sphere = 0, t_mid = 0;
  run(true, 0.5, &e_fibre, &t_mid);
  run(false, 0.5, &e_sphere, nullptr);
  EXPECT_GT(e_fibre, 0.3);
  std::printf("rebound: from the fibre's middle %.4f, from a node sphere %.4f\n", e_fibre,
              e_sphere);
  EXPECT_NEAR(e_fibre / e_sphere, 1.0, 0.1) << e_fibre << " vs " << e_sphere;
  EXPECT_NEAR(t_mid, 0.0, 0.01);
}

TEST(DemFibre, ContactForceSplitsBetweenTheNodesAsEq11) {
  // A sphere held fixed presses on a fibre lying on a plate at xi = 0.25, no gravity:
  // at rest the nodes carry (1 - xi) and xi of the load, which the plate's moment about
  // the fibre's centre shows: My / (Fz l) = -(x_1 (1 - xi) + x_2 xi) / l = 0.25.
  Fibre f;
  for (double xi : {0.25, 0.5, 0.8}) {
    BodyStore b;
    f.add(b, {-kL / 2, 0, kR}, {1, 0, 0}, 1);
    const double rs = 15e-6;
    b.addSphere({-kL / 2 + xi * kL, 0, 2 * kR + rs - 0.2e-6}, rs, f.glass, f.rho);
    EngineSettings s = quiet();
    WallSpec plate;
    plate.material = f.steel;
    Engine eng(b, f.mats, s, {plate});
    eng.setFrozen(2, true);
    eng.step(static_cast<long long>(3e-3 / eng.dt()));
    const auto F = eng.wallForce(0), T = eng.wallTorque(0);
    EXPECT_LT(F[2], 0.0);
    std::printf("xi %.2f: plate moment ratio %.5f (Eq. 11: %.5f)\n", xi, T[1] / (F[2] * kL),
                0.5 - xi);
    EXPECT_NEAR(T[1] / (F[2] * kL), 0.5 - xi, 0.01) << xi;
  }
}

TEST(DemFibre, PileOfFibresSettlesWithoutEnergyGrowth) {
  Fibre f;
  BodyStore b;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  const double W = 300e-6;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 2; ++k) {
        const double phi = 2 * M_PI * u(rng), z = 0.6 * (2 * u(rng) - 1), rr = std::sqrt(1 - z * z);
        const std::array<double, 3> dir{rr * std::cos(phi), rr * std::sin(phi), z};
        const std::array<double, 3> c{(i + 0.5) * W / 3, (j + 0.5) * W / 3, 30e-6 + k * 50e-6};
        f.add(b, {c[0] - 0.4 * kL * dir[0], c[1] - 0.4 * kL * dir[1], c[2] - 0.4 * kL * dir[2]},
              dir, 2, 0.4 * kL);
      }
  EngineSettings s;
  s.periodic = {true, true, false};
  s.periodic_lo = {0, 0, 0};
  s.periodic_hi = {W, W, 0};
  WallSpec plate;
  plate.material = f.steel;
  Engine eng(b, f.mats, s, {plate});
  auto energy = [&]() {
    const auto& st = eng.bodies();
    double pe = 0;
    for (std::size_t i = 0; i < st.size(); ++i)
      pe += st.mass[i] * 9.81 * st.pz[i];
    return eng.kineticEnergy() + pe;
  };
  const double e0 = energy();
  double worst = -1e300, ke_mid = 0;
  for (int chunk = 0; chunk < 40; ++chunk) {
    eng.step(static_cast<long long>(0.5e-3 / eng.dt()));
    worst = std::max(worst, energy() - e0);
    if (chunk == 29) ke_mid = eng.kineticEnergy();
  }
  EXPECT_LT(worst, 1e-3 * e0) << "energy grew";
  // Settling: what is left moving is a small and shrinking remainder (fibre vibrations
  // with the spec's light bond damping, beta_b = 0.03).
  EXPECT_LT(eng.kineticEnergy(), 1e-2 * e0);
  EXPECT_LT(eng.kineticEnergy(), ke_mid);
  EXPECT_GT(eng.contactCount(), 0u);
  for (std::size_t i = 0; i < eng.bodies().size(); ++i)
    EXPECT_GT(eng.bodies().pz[i], 0.0);
}

TEST(DemFibre, OneAndTwoThreadsGiveBitIdenticalStatesWithFibres) {
  Fibre f;
  BodyStore b;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  const double W = 400e-6;
  // Ten crossed layers of two-segment fibres 9 um apart moving at random up and down,
  // and spheres above them coming down: contacts everywhere within a few thousand steps.
  std::vector<std::array<double, 3>> v0;
  for (int layer = 0; layer < 10; ++layer)
    for (int row = 0; row < 16; ++row) {
      const bool along_x = layer % 2 == 0;
      const double off = 25e-6 * (row + 0.5), z = 10e-6 + 9e-6 * layer;
      const double start = u(rng) * W;
      if (along_x)
        f.add(b, {start, off, z}, {1, 0, 0}, 2, 0.4 * kL);
      else
        f.add(b, {off, start, z}, {0, 1, 0}, 2, 0.4 * kL);
      const double vz = 0.5 * (2 * u(rng) - 1);
      for (int k = 0; k < 3; ++k)
        v0.push_back({0, 0, vz});
    }
  for (int n = 0; n < 100; ++n) {
    b.addSphere({u(rng) * W, u(rng) * W, 100e-6 + 2e-6 * (n % 5)}, 4e-6, f.pa12, 1020.0);
    v0.push_back({0, 0, -1.0});
  }
  // switching: 2 threads, the team size changed between steps (1, 2, 1, ...).
  auto run = [&](int threads, bool switching = false) {
    EngineSettings s;
    s.threads = threads;
    s.adaptive_threads = false;
    s.parallel_min_bodies = 0;  // a small bed, but really on two threads
    s.periodic = {true, true, false};
    s.periodic_hi = {W, W, 0};
    WallSpec plate;
    plate.material = f.steel;
    Engine eng(b, f.mats, s, {plate});
    for (std::size_t i = 0; i < v0.size(); ++i)
      eng.setVelocity(static_cast<std::int64_t>(i), v0[i], {0, 0, 0});
    std::size_t seen = 0;
    for (int k = 0; k < 40; ++k) {
      if (switching && k % 3 == 0) eng.setTeamSize(eng.threadsInUse() == 1 ? 2 : 1);
      eng.step(100);
      seen += eng.contactCount();
    }
    EXPECT_GT(seen, 200u);  // contacts came and went all along
    return eng.snapshot();
  };
  const BedProduct one = run(1), two = run(2), switched = run(2, true);
  EXPECT_EQ(one.bodies.px, two.bodies.px);
  EXPECT_EQ(one.bodies.vz, two.bodies.vz);
  EXPECT_EQ(one.bodies.wx, two.bodies.wx);
  EXPECT_EQ(one.contacts.size(), two.contacts.size());
  EXPECT_EQ(one.bodies.px, switched.bodies.px);
  EXPECT_EQ(one.bodies.vz, switched.bodies.vz);
  EXPECT_EQ(one.bodies.wx, switched.bodies.wx);
  EXPECT_EQ(one.contacts.size(), switched.contacts.size());
}

// Across a narrow periodic box (y, 300 um) a fibre meets its neighbours in the image
// nearest to its midpoint, the one in which they touch: a second fibre whose node a lies
// 195 um along y from the first's (over half the box: the image nearest to node a is the
// wrong one), and a sphere 164 um from a third fibre's node a, on that fibre's far end.
// The same bodies in a box open along y are the reference: the same contacts, the same
// forces. 300 um is 2 neighbour cells of the 60 um sphere (a periodic axis needs 2).
TEST(DemFibre, AFibreAcrossANarrowPeriodicBoxMeetsTheTouchingImage) {
  Fibre f;
  const double L = 300e-6, rs = 60e-6, z = 200e-6;
  auto bodies = [&] {
    BodyStore b;
    f.add(b, {0, 0, z}, {0, 1, 0}, 1);                      // y in [0, 100] um
    f.add(b, {2 * kR - 0.2e-6, 195e-6, z}, {0, -1, 0}, 1);  // y in [95, 195] um
    f.add(b, {400e-6, 0, z}, {0, 1, 0}, 1);                 // a third, far along x (open)
    b.addSphere({400e-6, 100e-6 + kR + rs - 0.3e-6, z}, rs, f.pa12, 1020.0);  // y = 163.7 um
    return b;
  };
  EngineSettings periodic = quiet();
  periodic.periodic = {false, true, false};
  periodic.periodic_lo = {0, 0, 0};
  periodic.periodic_hi = {0, L, 0};
  Engine wrapped(bodies(), f.mats, periodic);
  Engine open(bodies(), f.mats, quiet());
  ASSERT_EQ(open.contactCount(), 2u);
  EXPECT_EQ(wrapped.contactCount(), 2u);
  for (int step = 0; step < 20; ++step)
    wrapped.step(), open.step();
  const BodyStore &w = wrapped.bodies(), &o = open.bodies();
  double vmax = 0;
  for (std::size_t i = 0; i < o.size(); ++i)
    vmax = std::max({vmax, std::abs(o.vx[i]), std::abs(o.vy[i]), std::abs(o.vz[i])});
  ASSERT_GT(vmax, 0.0);
  for (std::int64_t id = 0; id < static_cast<std::int64_t>(o.size()); ++id) {
    const std::size_t i = o.indexOf(id), j = w.indexOf(id);
    EXPECT_NEAR(w.vx[j], o.vx[i], 1e-9 * vmax) << "body " << id;
    EXPECT_NEAR(w.vy[j], o.vy[i], 1e-9 * vmax) << "body " << id;
    EXPECT_NEAR(w.vz[j], o.vz[i], 1e-9 * vmax) << "body " << id;
  }
}

// A periodic box too short for its fibres, where a segment could meet two images of a
// neighbour, is refused with a sentence that says why and what it must be over.
TEST(DemFibre, APeriodicBoxTooShortForTheFibresIsRefused) {
  Fibre f;
  BodyStore b;
  f.add(b, {0, 10e-6, 0}, {0, 1, 0}, 1);  // 100 um along y
  EngineSettings s = quiet();
  s.periodic = {false, true, false};
  s.periodic_lo = {0, 0, 0};
  s.periodic_hi = {0, 210e-6, 0};  // under 2 x 100 um + twice the reach of two segments
  try {
    Engine eng(b, f.mats, s);
    FAIL() << "a 210 um box with 100 um segments was taken";
  } catch (const PeriodicBoxError& e) {
    EXPECT_NE(std::string(e.what()).find("too short for the fibres"), std::string::npos)
        << e.what();
  }
}

// The segment pair search (a hash grid over boxes, one cell per pair) lists every
// sphere-segment and segment-segment pair within reach (radii plus the skin), in the
// nearest periodic image, and no other: the count of a brute-force search over all pairs
// of a random bed in a box periodic along x and y.
TEST(DemFibre, TheSegmentSearchListsEveryPairWithinReach) {
  Fibre f;
  const double L = 600e-6, seg = 40e-6, skin = 2e-6;
  std::mt19937_64 rng(17);
  auto uni = [&](double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng);
  };
  BodyStore b;
  struct Sphere {
    std::array<double, 3> c;
    double r;
  };
  std::vector<Sphere> spheres;
  std::vector<std::vector<std::array<double, 3>>> fibres;
  for (int k = 0; k < 200; ++k) {
    const Sphere s{{uni(0, L), uni(0, L), uni(30e-6, 150e-6)}, uni(20e-6, 30e-6)};
    spheres.push_back(s);
    b.addSphere(s.c, s.r, f.pa12, 1020.0);
  }
  for (int k = 0; k < 150; ++k) {
    double d[3] = {uni(-1, 1), uni(-1, 1), uni(-0.3, 0.3)};
    const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (double& c : d)
      c /= n;
    const std::array<double, 3> start{uni(0, L), uni(0, L), uni(30e-6, 150e-6)};
    f.add(b, start, {d[0], d[1], d[2]}, 5, seg);
    std::vector<std::array<double, 3>> nodes;
    for (int j = 0; j <= 5; ++j)
      nodes.push_back(
          {start[0] + j * seg * d[0], start[1] + j * seg * d[1], start[2] + j * seg * d[2]});
    fibres.push_back(nodes);
  }
  EngineSettings s = quiet();
  s.skin = skin;
  s.periodic = {true, true, false};
  s.periodic_lo = {0, 0, 0};
  s.periodic_hi = {L, L, 0};
  Engine eng(b, f.mats, s);
  // Brute force: x in the image nearest to the reference point c (per periodic axis).
  auto nearest = [&](double x, double c) { return x - L * std::nearbyint((x - c) / L); };
  struct Seg {
    std::array<double, 3> a, d;
    int fibre, index;
  };
  std::vector<Seg> segs;
  for (std::size_t q = 0; q < fibres.size(); ++q)
    for (int j = 0; j < 5; ++j) {
      const auto &p0 = fibres[q][j], &p1 = fibres[q][j + 1];
      segs.push_back({p0, {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]}, static_cast<int>(q), j});
    }
  std::size_t es = 0, ss = 0;
  for (const Sphere& sp : spheres)
    for (const Seg& g : segs) {
      std::array<double, 3> x{sp.c[0] - g.a[0], sp.c[1] - g.a[1], sp.c[2] - g.a[2]};
      x[0] = nearest(x[0], 0.5 * g.d[0]), x[1] = nearest(x[1], 0.5 * g.d[1]);
      const double t = closestParameterOnSegment({0, 0, 0}, g.d, x);
      const double q[3] = {x[0] - t * g.d[0], x[1] - t * g.d[1], x[2] - t * g.d[2]};
      const double reach = sp.r + kR + skin;
      es += q[0] * q[0] + q[1] * q[1] + q[2] * q[2] < reach * reach ? 1 : 0;
    }
  for (std::size_t i = 0; i < segs.size(); ++i)
    for (std::size_t j = i + 1; j < segs.size(); ++j) {
      const Seg &g1 = segs[i], &g2 = segs[j];
      if (g1.fibre == g2.fibre && std::abs(g1.index - g2.index) <= 1) continue;
      std::array<double, 3> off{g2.a[0] - g1.a[0], g2.a[1] - g1.a[1], g2.a[2] - g1.a[2]};
      for (int k = 0; k < 2; ++k)
        off[k] = nearest(off[k], 0.5 * (g1.d[k] - g2.d[k]));
      const SegmentClosest c = closestPointsOnSegments(
          {0, 0, 0}, g1.d, off, {off[0] + g2.d[0], off[1] + g2.d[1], off[2] + g2.d[2]});
      const double reach = 2 * kR + skin;
      ss += c.distance_squared < reach * reach ? 1 : 0;
    }
  ASSERT_GT(es, 100u);  // a bed dense enough to mean something
  ASSERT_GT(ss, 20u);
  EXPECT_EQ(eng.stats().segment_pairs, es + ss)
      << es << " sphere-segment, " << ss << " segment-segment";
  // On two threads the cells are scanned in parts (whole cells each), and the sort of
  // the cell entries is split and merged: the same pairs.
  s.threads = 2;
  s.adaptive_threads = false;
  s.parallel_min_bodies = 0;
  Engine two(b, f.mats, s);
  EXPECT_EQ(two.stats().segment_pairs, es + ss) << "on two threads";
}
