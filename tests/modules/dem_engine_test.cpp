// Rigid clumps, walls, determinism across thread counts and bad-state handling.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "dem/engine.hpp"
#include "dem/wall_geometry.hpp"
#include "particle_io/particle_file.hpp"
#include "powderbed/mass_properties.hpp"

using namespace powderbed;
using namespace powderbed::dem;

namespace {

EngineSettings settings(double dt, int threads = 1) {
  EngineSettings s;
  s.dt = dt;
  s.threads = threads;
  return s;
}

// An asymmetric three-sphere clump with voxel mass properties.
std::size_t addTestClump(BodyStore& b, std::array<double, 3> at, std::int32_t mat, double density,
                         double scale = 1.0) {
  std::vector<ClumpMember> members = {
      {{0, 0, 0}, 20e-6}, {{25e-6, 5e-6, 0}, 15e-6}, {{-5e-6, 18e-6, 10e-6}, 12e-6}};
  for (auto& m : members) {
    for (auto& o : m.offset)
      o *= scale;
    m.radius *= scale;
  }
  const ClumpMassProperties p = clumpMassProperties(members, density, 48);
  return b.addClump(at, p.orientation, p.principal_members, {p.mass, p.principal_inertia}, mat);
}

std::vector<std::array<double, 4>> readBed(const std::string& path) {
  std::vector<std::array<double, 4>> out;
  for (const auto& r : readParticleFile(path, ParticleFormat::kAuto).rows)
    out.push_back({r.p[0], r.p[1], r.p[2], r.r});
  return out;
}

}  // namespace

TEST(DemClump, TorqueFreeAsymmetricClumpConservesAngularMomentum) {
  MaterialTable t;
  const auto mat = t.find("PA12");
  BodyStore b;
  addTestClump(b, {0, 0, 0}, mat, 1020.0);
  EngineSettings s = settings(5e-8);
  s.gravity = {0, 0, 0};
  Engine eng(b, t, s);
  // Spin about an axis near the unstable intermediate axis: the hardest case.
  eng.setVelocity(0, {0, 0, 0}, {300.0, 2000.0, -700.0});
  auto angularMomentum = [&]() {
    const BodyStore& st = eng.bodies();
    // L = R I R^T w, with R from the orientation.
    const std::array<double, 4> q{st.qw[0], st.qx[0], st.qy[0], st.qz[0]};
    const std::array<double, 4> qc{q[0], -q[1], -q[2], -q[3]};
    const auto wb = rotate(qc, {st.wx[0], st.wy[0], st.wz[0]});
    return rotate(q, {wb[0] * st.ix[0], wb[1] * st.iy[0], wb[2] * st.iz[0]});
  };
  const auto L0 = angularMomentum();
  const double e0 = eng.kineticEnergy();
  const double n0 = std::sqrt(L0[0] * L0[0] + L0[1] * L0[1] + L0[2] * L0[2]);
  eng.step(100000);
  const auto L1 = angularMomentum();
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(L1[k], L0[k], 1e-6 * n0) << k;
  EXPECT_NEAR(eng.kineticEnergy() / e0, 1.0, 1e-3);  // bounded energy error
  // It did tumble: the orientation moved far from the start.
  EXPECT_LT(std::abs(eng.bodies().qw[0]), 0.999);
}

TEST(DemClump, DroppedClumpComesToRestOnAPlane) {
  MaterialTable t;
  const auto mat = t.find("PA12");
  const auto steel = t.find("steel_316L");
  BodyStore b;
  addTestClump(b, {0, 0, 100e-6}, mat, 1020.0);
  WallSpec floor;
  floor.material = steel;
  Engine eng(b, t, settings(0), {floor});
  eng.setVelocity(0, {0.02, 0, -0.1}, {0, 200, 50});
  const double e0 = eng.kineticEnergy();
  eng.step(static_cast<long long>(0.1 / eng.dt()));  // it tumbles and bounces for ~80 ms
  EXPECT_LT(eng.kineticEnergy(), 1e-6 * e0);
  EXPECT_GT(eng.bodies().pz[0], 0.0);
  EXPECT_LT(eng.bodies().pz[0], 40e-6);  // lying on the floor
  EXPECT_NEAR(eng.wallForce(0)[2], -eng.bodies().mass[0] * 9.81,
              1e-3 * eng.bodies().mass[0] * 9.81);
}

TEST(DemEngine, OneAndTwoThreadsGiveBitIdenticalStates) {
  const auto rows = readBed(std::string(POWDERBED_SOURCE_DIR) + "/../shared/data/bed16k.xyz");
  ASSERT_EQ(rows.size(), 16000u) << "needs ../shared/data/bed16k.xyz beside the checkout";
  MaterialTable t;
  const auto mat = t.find("PA12");
  const auto steel = t.find("steel_316L");
  BodyStore b;
  for (std::size_t i = 0; i < 4000; ++i)  // a quarter of the bed keeps the test quick
    b.addSphere({rows[i][0], rows[i][1], rows[i][2]}, rows[i][3], mat, 1020.0);
  // A clump in the mix, so the rigid-body path is covered too.
  addTestClump(b, {600e-6, 600e-6, 400e-6}, mat, 1020.0, 2.0);
  WallSpec floor;
  floor.material = steel;
  auto run = [&](int threads) {
    EngineSettings s = settings(1e-7, threads);
    s.periodic = {true, true, false};
    s.periodic_hi = {1.2e-3, 1.2e-3, 0};
    Engine eng(b, t, s, {floor});
    eng.step(1000);
    return eng.snapshot();
  };
  const BedProduct one = run(1), two = run(2);
  ASSERT_EQ(one.bodies.size(), two.bodies.size());
  EXPECT_EQ(one.bodies.id, two.bodies.id);
  EXPECT_EQ(one.bodies.px, two.bodies.px);
  EXPECT_EQ(one.bodies.pz, two.bodies.pz);
  EXPECT_EQ(one.bodies.vx, two.bodies.vx);
  EXPECT_EQ(one.bodies.wy, two.bodies.wy);
  EXPECT_EQ(one.bodies.qx, two.bodies.qx);
  EXPECT_EQ(one.contacts.size(), two.contacts.size());
  EXPECT_GT(one.contacts.size(), 3000u);
}

// The settled bed as read, before any step: the engine's pair contacts are the ones
// LIGGGHTS 3.8 counts in the same file (compute contact/atom after run 0;
// validation/liggghts/contacts_bed16k/run.sh, tests/data/bed16k_liggghts_contacts.csv),
// periodic images across x and y included.
TEST(DemEngine, ASettledBedHasTheContactsLiggghtsCounts) {
  const auto rows = readBed(std::string(POWDERBED_SOURCE_DIR) + "/../shared/data/bed16k.xyz");
  ASSERT_EQ(rows.size(), 16000u) << "needs ../shared/data/bed16k.xyz beside the checkout";
  std::ifstream ref(std::string(POWDERBED_SOURCE_DIR) + "/tests/data/bed16k_liggghts_contacts.csv");
  ASSERT_TRUE(ref);
  std::size_t contacts = 0;
  for (std::string line; std::getline(ref, line);)
    if (line.rfind("contacts,", 0) == 0) contacts = std::stoul(line.substr(9));
  ASSERT_GT(contacts, 0u);
  MaterialTable t;
  const auto mat = t.find("PA12");
  BodyStore b;
  for (const auto& r : rows)
    b.addSphere({r[0], r[1], r[2]}, r[3], mat, 1020.0);
  WallSpec floor;
  floor.material = t.find("steel_316L");
  EngineSettings s = settings(1e-7);
  s.periodic = {true, true, false};
  s.periodic_hi = {1.2e-3, 1.2e-3, 0};
  const Engine eng(b, t, s, {floor});
  EXPECT_EQ(eng.snapshot().contacts.size(), contacts);
}

TEST(DemEngine, TimeStepAboveTheStableLimitIsRefused) {
  MaterialTable t;
  const auto mat = t.find("PA12");
  BodyStore b;
  b.addSphere({0, 0, 0}, 10e-6, mat, 1020.0);
  const double stable = 0.3 * 10e-6 * std::sqrt(1020.0 / 3.9e6);  // Eq. (15)
  EXPECT_NEAR(stableTimeStep(b, t), stable, 1e-20);
  try {
    Engine eng(b, t, settings(2 * stable));
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("above the stable estimate"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("force_dt"), std::string::npos);
  }
  EngineSettings forced = settings(2 * stable);
  forced.force_dt = true;
  EXPECT_NO_THROW(Engine(b, t, forced));
  Engine autodt(b, t, settings(0));
  EXPECT_DOUBLE_EQ(autodt.dt(), stable);
  // Fibres add 0.25 x Eq. (16).
  BodyStore f;
  f.addFibre({{0, 0, 0}, {100e-6, 0, 0}}, 4e-6, t.find("glass_fibre"), {1e-12, 1e-12},
             {1e-24, 1e-24});
  // ... and the nodes are contact spheres of the fibre radius under Eq. (15) too.
  const double node = 0.3 * 4e-6 * std::sqrt(2590.0 / 145e6);
  const double bond = 0.25 * 0.8165 * 8e-6 * std::sqrt(2590.0 / 145e6);
  EXPECT_NEAR(stableTimeStep(f, t), std::min(node, bond), 1e-20);
}

// dt_rule rayleigh: 0.2 x the Rayleigh time of the smallest contact sphere, or of the
// fibre bonds' fastest period, whichever is shorter; an explicit dt above it is refused.
TEST(DemEngine, RayleighRuleTimeStep) {
  MaterialTable t;
  const Material& pa = t[t.find("PA12")];
  BodyStore b;
  b.addSphere({0, 0, 0}, 10e-6, t.find("PA12"), pa.density);
  b.addSphere({100e-6, 0, 0}, 25e-6, t.find("PA12"), pa.density);
  const double G = pa.youngs_modulus / (2 * (1 + pa.poisson_ratio));
  const double tr = M_PI * 10e-6 * std::sqrt(pa.density / G) / (0.1631 * pa.poisson_ratio + 0.8766);
  EXPECT_NEAR(ruleTimeStep(b, t, DtRule::kRayleigh, 0.2), 0.2 * tr, 1e-12 * tr);
  EXPECT_DOUBLE_EQ(ruleTimeStep(b, t, DtRule::kSpec, 0.2), stableTimeStep(b, t));
  EngineSettings rs = settings(0);
  rs.dt_rule = DtRule::kRayleigh;
  rs.dt_fraction = 0.25;
  EXPECT_NEAR(Engine(b, t, rs).dt(), 0.25 * tr, 1e-12 * tr);
  rs.dt = 0.3 * tr;
  try {
    Engine eng(b, t, rs);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("0.25 x the Rayleigh time"), std::string::npos)
        << e.what();
  }
  // A fibre of one bond: nodes of m = 1e-12 kg and J = 1e-24 kg m^2, l = 100 um, r = 4 um.
  const Material& gl = t[t.find("glass_fibre")];
  BodyStore f;
  f.addFibre({{0, 0, 0}, {100e-6, 0, 0}}, 4e-6, t.find("glass_fibre"), {1e-12, 1e-12},
             {1e-24, 1e-24});
  const double r = 4e-6, l = 100e-6, E = gl.youngs_modulus, Gf = E / (2 * (1 + gl.poisson_ratio));
  const double I = M_PI * r * r * r * r / 4;
  const double kn = E * M_PI * r * r / l, ks = 12 * E * I / (l * l * l), kb = E * I / l,
               kt = Gf * 2 * I / l;
  const double w2 =
      std::max({4 * kn / 1e-12, 4 * ks / 1e-12, 4 * (kb + ks * l * l / 4) / 1e-24, 4 * kt / 1e-24});
  const double period = 2 * M_PI / std::sqrt(w2);
  EXPECT_NEAR(bondPeriod(f, t), period, 1e-9 * period);
  const double node = M_PI * r * std::sqrt(gl.density / Gf) / (0.1631 * gl.poisson_ratio + 0.8766);
  EXPECT_NEAR(ruleTimeStep(f, t, DtRule::kRayleigh, 0.2), 0.2 * std::min(node, period),
              1e-9 * period);
  EXPECT_EQ(bondPeriod(b, t), std::numeric_limits<double>::infinity());
}

// Particle speeds: a clump or sphere is one particle, a fibre one particle at its centre
// of mass's velocity; frozen and removed bodies are not in motion.
TEST(DemEngine, ParticleSpeedsCountAFibreOnceAtItsCentreOfMass) {
  MaterialTable t;
  const auto pa = t.find("PA12");
  BodyStore b;
  b.addSphere({0, 0, 0}, 10e-6, pa, 1020.0);
  b.vx[0] = 3e-3, b.vy[0] = 4e-3;  // 5 mm/s
  b.addSphere({100e-6, 0, 0}, 10e-6, pa, 1020.0);
  b.vz[1] = -1e-3;
  b.wx[1] = 50.0;  // spin is not speed
  b.addSphere({200e-6, 0, 0}, 10e-6, pa, 1020.0);
  b.vx[2] = 9e-3;
  b.flags[2] |= kBodyFrozen;
  // Nodes of 1 and 3 pg moving at 8 and 0 mm/s: the centre of mass moves at 2 mm/s.
  b.addFibre({{0, 100e-6, 0}, {100e-6, 100e-6, 0}}, 4e-6, t.find("glass_fibre"), {1e-15, 3e-15},
             {1e-27, 1e-27});
  b.vx[3] = 8e-3;
  Engine eng(b, t, settings(0));
  const Engine::Speeds v = eng.particleSpeeds();
  EXPECT_EQ(v.particles, 3u);
  EXPECT_DOUBLE_EQ(v.max, 5e-3);
  EXPECT_NEAR(v.mean, (5e-3 + 1e-3 + 2e-3) / 3, 1e-18);
}

TEST(DemEngine, NanStopsWithTheBodyStepAndCause) {
  MaterialTable t;
  const auto mat = t.find("PA12");
  BodyStore b;
  b.addSphere({0, 0, 0}, 20e-6, mat, 1020.0);
  b.addSphere({100e-6, 0, 0}, 20e-6, mat, 1020.0);
  Engine eng(b, t, settings(0));
  eng.step(10);
  eng.setVelocity(1, {std::nan(""), 0, 0}, {0, 0, 0});
  try {
    eng.step(5);
    FAIL();
  } catch (const EngineError& e) {
    EXPECT_EQ(e.bodyId(), 1);
    EXPECT_NE(std::string(e.what()).find("sphere id 1 at step 11"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("not a number"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("time step"), std::string::npos);
  }
  // The last good state is intact.
  EXPECT_TRUE(std::isfinite(eng.lastGoodState().vx[1]));
}

TEST(DemEngine, ExplodingOverlapIsReportedWithTheLikelyCause) {
  MaterialTable t;
  const auto mat = t.find("PA12");
  BodyStore b;
  b.addSphere({0, 0, 0}, 20e-6, mat, 1020.0);
  b.addSphere({22e-6, 0, 0}, 20e-6, mat, 1020.0);  // 90 % overlap
  EngineSettings s = settings(2e-6);
  s.force_dt = true;
  s.max_speed = 5.0;
  Engine eng(b, t, s);
  try {
    eng.step(100);
    FAIL() << "no instability detected";
  } catch (const EngineError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("exceeds max_speed"), std::string::npos) << w;
    EXPECT_NE(w.find("created overlapping"), std::string::npos) << w;
  }
}

// With force_dt and max_speed set out of the way, a sphere falling onto a plate at a
// step of 2e-4 s used to fall 40 m through it with status ok (issue 19): a body that moves
// more than its radius in one step stops the run.
TEST(DemEngine, ABodyMovingMoreThanItsRadiusInAStepStopsTheRun) {
  MaterialTable t;
  const auto mat = t.find("PA12");
  BodyStore b;
  b.addSphere({0, 0, 100e-6}, 20e-6, mat, 1020.0);
  EngineSettings s = settings(2e-4);
  s.force_dt = true;
  s.max_speed = 1e300;
  WallSpec plate;
  plate.shape = WallSpec::Shape::kPlane;
  plate.position = {0, 0, 0};
  plate.direction = {0, 0, 1};
  plate.material = mat;
  Engine eng(b, t, s, {plate});
  try {
    eng.step(1000);
    FAIL() << "the sphere fell to z = " << eng.bodies().pz[0] << " m unchecked";
  } catch (const EngineError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("more than its radius"), std::string::npos) << w;
    EXPECT_NE(w.find("time step"), std::string::npos) << w;
  }
  // Stopped before it passed the plate.
  EXPECT_GT(eng.bodies().pz[0], -20e-6);
  EXPECT_GT(eng.lastGoodState().pz[0], 0.0);
}

// Issue 19: a NaN from gravity -1e308 m/s^2 was blamed on the time step.
TEST(DemEngine, AnAbsurdGravityIsNamedAsTheCause) {
  MaterialTable t;
  BodyStore b;
  b.addSphere({0, 0, 0}, 20e-6, t.find("PA12"), 1020.0);
  EngineSettings s = settings(0);
  s.gravity = {0, 0, -1e308};
  Engine eng(b, t, s);
  try {
    eng.step(10);
    FAIL() << "no error";
  } catch (const EngineError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("Cause: the gravity (|g| = 1e+308 m/s^2)"), std::string::npos) << w;
    EXPECT_EQ(w.find("time step ("), std::string::npos) << w;
  }
}

// Issue 19: a wall direction of length 1e-300 passed validate and failed at run time
// ("needs a non-zero direction": its squares underflow); 1e300 became a zero normal.
TEST(DemEngine, TinyAndHugeWallDirectionsAreNormalised) {
  for (double scale : {1e-300, 1e300, 1.0}) {
    WallSpec w;
    w.shape = WallSpec::Shape::kPlane;
    w.direction = {0.0, 0.6 * scale, 0.8 * scale};
    normaliseWall(w);
    EXPECT_NEAR(w.direction[0], 0.0, 1e-15) << scale;
    EXPECT_NEAR(w.direction[1], 0.6, 1e-15) << scale;
    EXPECT_NEAR(w.direction[2], 0.8, 1e-15) << scale;
  }
  WallSpec zero;
  zero.direction = {0, 0, 0};
  EXPECT_THROW(normaliseWall(zero), std::invalid_argument);
}

TEST(DemEngine, FrozenBodiesDoNotMoveButStillPush) {
  MaterialTable t;
  const auto mat = t.find("PA12");
  BodyStore b;
  b.addSphere({0, 0, 0}, 20e-6, mat, 1020.0);
  b.addSphere({0, 0, 40e-6 + 0.2e-6}, 20e-6, mat, 1020.0);
  Engine eng(b, t, settings(0));
  eng.setFrozen(0, true);
  eng.step(20000);
  EXPECT_EQ(eng.bodies().pz[eng.bodies().indexOf(0)], 0.0);
  EXPECT_GT(eng.bodies().pz[eng.bodies().indexOf(1)], 39e-6);  // resting on the frozen one
}

TEST(DemEngine, SphereInsideACylinderAndAgainstABox) {
  MaterialTable t;
  const auto mat = t.find("PA12");
  BodyStore b;
  b.addSphere({0.9e-3 - 19.8e-6, 0, 0}, 20e-6, mat, 1020.0);        // pressed into the tube wall
  b.addSphere({-0.5e-3, 0, 0.2e-3 + 19.8e-6}, 20e-6, mat, 1020.0);  // on top of the box
  WallSpec tube;
  tube.shape = WallSpec::Shape::kCylinder;
  tube.direction = {0, 0, 1};
  tube.radius = 0.9e-3;
  tube.inside = true;
  tube.material = mat;
  WallSpec block;
  block.shape = WallSpec::Shape::kBox;
  block.position = {-0.5e-3, 0, 0.1e-3};
  block.half_extent = {0.1e-3, 0.1e-3, 0.1e-3};
  block.material = mat;
  EngineSettings s = settings(0);
  s.gravity = {0, 0, 0};
  Engine eng(b, t, s, {tube, block});
  eng.step(1);
  EXPECT_GT(eng.wallForce(0)[0], 0.0);  // the sphere pushes the tube outwards (+x)
  EXPECT_LT(eng.wallForce(1)[2], 0.0);  // and the other pushes the box down
  eng.step(300);
  EXPECT_LT(eng.bodies().vx[0], 0.0);  // pushed back inside
  EXPECT_GT(eng.bodies().vz[1], 0.0);  // pushed up off the box
}

// A box that never turned is met in the world frame (wallContact skips its rotations); one
// that spins about the vertical through a sphere resting on its top face is met through
// them, and must press the sphere alike: the same overlap, normal and force, on the top
// face and on a side face (a sphere against the box's +x face, the box turning about the
// x axis through that sphere's centre).
TEST(DemEngine, AnUnturnedBoxMeetsSpheresAsATurnedOneDoes) {
  MaterialTable t;
  const auto mat = t.find("PA12");
  auto run = [&](std::array<double, 3> sphere, std::array<double, 3> spin) {
    BodyStore b;
    b.addSphere(sphere, 20e-6, mat, 1020.0);
    WallSpec block;
    block.shape = WallSpec::Shape::kBox;
    block.position = {0, 0, 0};
    block.half_extent = {0.1e-3, 0.1e-3, 0.1e-3};
    block.angular_velocity = spin;
    block.material = mat;
    EngineSettings s = settings(0);
    s.gravity = {0, 0, 0};
    Engine eng(b, t, s, {block});
    eng.step(20);  // the spinning box has turned by 20 dt w (about 1e-6 rad) and more
    return std::make_pair(eng.wallForce(0), eng.bodies());
  };
  const std::array<double, 3> top{0, 0, 0.1e-3 + 19.8e-6}, side{0.1e-3 + 19.8e-6, 0, 0};
  for (const auto& [at, spin] : {std::make_pair(top, std::array<double, 3>{0, 0, 1e4}),
                                 std::make_pair(side, std::array<double, 3>{1e4, 0, 0})}) {
    const auto [f0, b0] = run(at, {0, 0, 0});
    const auto [f1, b1] = run(at, spin);
    const double scale = std::abs(f0[0]) + std::abs(f0[1]) + std::abs(f0[2]);
    ASSERT_GT(scale, 0.0);
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(f1[k], f0[k], 1e-9 * scale) << "axis " << k;
    EXPECT_NEAR(b1.pz[0], b0.pz[0], 1e-15);
    EXPECT_NEAR(b1.px[0], b0.px[0], 1e-15);
  }
}

// The geometry itself: a box turned a quarter about z is met as the unturned box with its
// x and y extents swapped (the same overlap and normal, to round-off), through the
// rotations, while the unturned one is met in the world frame.
TEST(DemEngine, AQuarterTurnedBoxIsTheUnturnedBoxWithItsExtentsSwapped) {
  WallSpec turned;
  turned.shape = WallSpec::Shape::kBox;
  turned.position = {1e-4, 2e-4, 3e-4};
  turned.half_extent = {50e-6, 120e-6, 30e-6};
  WallSpec swapped = turned;
  swapped.half_extent = {120e-6, 50e-6, 30e-6};
  const double h = std::sqrt(0.5);
  const WallFrame ft = wallFrame(turned, {h, 0, 0, h}), fs = wallFrame(swapped, {1, 0, 0, 0});
  EXPECT_FALSE(ft.unturned);
  EXPECT_TRUE(fs.unturned);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-180e-6, 180e-6);
  int touching = 0;
  for (int k = 0; k < 2000; ++k) {
    const double p[3] = {1e-4 + u(rng), 2e-4 + u(rng), 3e-4 + 0.5 * u(rng)};
    WallContact ct, cs;
    const bool at = wallContact(ft, p, 20e-6, ct), as = wallContact(fs, p, 20e-6, cs);
    // Points within round-off of the boundary may fall either way.
    if (at != as) {
      EXPECT_LT(std::max(ct.overlap, cs.overlap), 1e-15);
      continue;
    }
    if (!at) continue;
    ++touching;
    EXPECT_NEAR(ct.overlap, cs.overlap, 1e-15);
    for (int d = 0; d < 3; ++d)
      EXPECT_NEAR(ct.normal[d], cs.normal[d], 1e-12);
  }
  EXPECT_GT(touching, 200);
}

// Wall loads over an interval (issue 21, item 2): a sphere at rest on a plate presses with
// its weight, every step, so the interval mean is m g; a bounce that starts and ends
// between two samples leaves nothing in the last step's force but shows in the peak, and
// the interval's mean force times its length is the momentum the sphere gave the wall.
TEST(DemEngine, IntervalLoadsAreTimeAveragesWithTheirPeak) {
  MaterialTable t;
  const auto pa = t.find("PA12");
  WallSpec floor;
  floor.material = t.find("steel_316L");
  {
    BodyStore b;
    b.addSphere({0, 0, 20e-6}, 20e-6, pa, 1020.0);
    EngineSettings s = settings(0);
    s.cohesion = false;
    Engine eng(b, t, s, {floor});
    eng.step(static_cast<long long>(0.03 / eng.dt()));  // settled
    const int h = eng.watchLoads({0});
    eng.step(2000);
    const Engine::Loads L = eng.loads(h);
    const double mg = eng.bodies().mass[0] * 9.81;
    EXPECT_EQ(L.steps, 2000);
    EXPECT_NEAR(L.force[2], -mg, 1e-6 * mg);
    EXPECT_NEAR(L.force_magnitude, mg, 1e-6 * mg);
    EXPECT_NEAR(L.peak, mg, 1e-4 * mg);
  }
  BodyStore b;
  b.addSphere({0, 0, 22e-6}, 20e-6, pa, 1020.0);
  EngineSettings s = settings(0);
  s.cohesion = false;
  s.gravity = {0, 0, 0};
  Engine eng(b, t, s, {floor});
  eng.setVelocity(0, {0, 0, -0.05}, {0, 0, 0});
  const int h = eng.watchLoads({0});
  const double m = eng.bodies().mass[0], v0 = eng.bodies().vz[0];
  const long long n = static_cast<long long>(0.4e-3 / eng.dt());  // 40 us to contact, ~10 us in it
  eng.step(n);
  const Engine::Loads L = eng.loads(h);
  const double v1 = eng.bodies().vz[0];
  ASSERT_GT(v1, 0.0);                   // it bounced
  EXPECT_EQ(eng.wallForce(0)[2], 0.0);  // and is gone again: a sample would see nothing
  const double impulse = L.force[2] * static_cast<double>(L.steps) * eng.dt();
  EXPECT_NEAR(impulse, -m * (v1 - v0), 1e-9 * m * (v1 - v0));
  EXPECT_GT(L.peak, 20 * std::abs(L.force[2]));  // short and strong
  eng.resetLoads();
  EXPECT_EQ(eng.loads(h).steps, 0);
  EXPECT_EQ(eng.loads(h).peak, 0.0);
}

// Walls skip elements out of their reach (Impl::e_wall_near). A wall that comes from far
// away, or is moved next to a body between steps, must still meet it: a plate rising at
// 0.5 m/s under a sphere at rest lifts it instead of passing through, and a plate put
// right under another sphere pushes it at once.
TEST(DemEngine, WallsThatMoveFromFarAwayStillMeetTheBodies) {
  MaterialTable t;
  const auto pa = t.find("PA12");
  BodyStore b;
  b.addSphere({0, 0, 500e-6}, 20e-6, pa, 1020.0);
  b.addSphere({1e-3, 0, 500e-6}, 20e-6, pa, 1020.0);
  EngineSettings s = settings(0);
  s.gravity = {0, 0, 0};
  s.cohesion = false;
  WallSpec lift;
  lift.name = "lift";
  lift.shape = WallSpec::Shape::kBox;
  lift.material = t.find("steel_316L");
  lift.position = {0, 0, -50e-6};
  lift.half_extent = {100e-6, 100e-6, 50e-6};  // under the first sphere only
  lift.velocity = {0, 0, 0.5};
  WallSpec jump = lift;
  jump.name = "jump";
  jump.position = {1e-3, 0, -1e-3};
  jump.velocity = {0, 0, 0};
  Engine eng(b, t, s, {lift, jump});
  // 1 ms: the lift travels 500 um, from 480 um below the sphere to 20 um above its bottom.
  eng.step(static_cast<long long>(1e-3 / eng.dt()));
  const double top = eng.wall(0).position[2] + 50e-6;
  EXPECT_GT(eng.bodies().vz[0], 0.4);                 // carried along
  EXPECT_GT(eng.bodies().pz[0] - 20e-6, top - 2e-6);  // on it, not through it
  EXPECT_EQ(eng.bodies().vz[1], 0.0);
  // The other plate jumps to just under the second sphere (overlap 0.1 um).
  eng.setWallPosition(1, {1e-3, 0, 500e-6 - 20e-6 - 50e-6 + 0.1e-6});
  eng.step(1);
  EXPECT_GT(eng.bodies().vz[1], 0.0);
}

// A periodic axis of 2 neighbour cells (the least the search takes): every touching pair
// is found once, in the image in which it touches, as a brute-force count over all pairs
// and their minimum images says (spheres of 20-30 um in a 135 um box periodic in x and y:
// 2 cells of 2 x 30 um + the skin each way; 3 would need 192 um).
TEST(DemEngine, TwoNeighbourCellsAlongAPeriodicAxisFindEveryContactOnce) {
  MaterialTable mats;
  const std::int32_t pa12 = mats.find("PA12");
  const double L = 135e-6;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  BodyStore b;
  std::vector<std::array<double, 4>> s;
  for (int i = 0; i < 60; ++i) {
    s.push_back({L * u(rng), L * u(rng), 200e-6 * u(rng), 20e-6 + 10e-6 * u(rng)});
    b.addSphere({s.back()[0], s.back()[1], s.back()[2]}, s.back()[3], pa12, 1020.0);
  }
  std::size_t expected = 0;
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t j = i + 1; j < s.size(); ++j) {
      double d2 = 0;
      for (int k = 0; k < 3; ++k) {
        double d = s[j][k] - s[i][k];
        if (k < 2) d -= L * std::nearbyint(d / L);
        d2 += d * d;
      }
      if (std::sqrt(d2) < s[i][3] + s[j][3]) ++expected;
    }
  ASSERT_GT(expected, 10u);
  EngineSettings st;
  st.gravity = {0, 0, 0};
  st.cohesion = false;
  st.periodic = {true, true, false};
  st.periodic_lo = {0, 0, 0};
  st.periodic_hi = {L, L, 0};
  Engine eng(b, mats, st);
  EXPECT_EQ(eng.contactCount(), expected);
  // One cell is refused: two images of a neighbour could both touch.
  st.periodic_hi = {L, 0.9 * 61e-6 * 2, 0};
  EXPECT_THROW(Engine(b, mats, st), PeriodicBoxError);
}
