// The settle criterion's particles rolling freely on walls: a sphere set sliding on a
// plate rolls on at 5/7 of its speed for ever (no rolling resistance), so the speed
// criteria leave it out once it rolls; particles touching each other, sliding or in
// flight, and clumps of several spheres stay counted.
#include <gtest/gtest.h>

#include <cmath>

#include "dem/engine.hpp"
#include "dem/settle_rule.hpp"
#include "powderbed/mass_properties.hpp"

using namespace powderbed;
using namespace powderbed::dem;

namespace {

constexpr double kR = 20e-6, kG = 9.81;
constexpr double kSlip = 50e-6;  // 1 % of the default settle speed, as SettleRule takes it

struct Plate {
  MaterialTable t;
  std::int32_t pa12 = t.find("PA12"), steel = t.find("steel_316L");
  WallSpec floor() const {
    WallSpec w;
    w.shape = WallSpec::Shape::kPlane;
    w.position = {0, 0, 0};
    w.direction = {0, 0, 1};
    w.material = steel;
    return w;
  }
  EngineSettings settings() const {
    EngineSettings s;
    s.dt = 2e-8;
    s.cohesion = false;  // Coulomb friction on the weight alone: the analytic slip phase
    return s;
  }
};

// Lets the bodies come to rest on the plate (the overlap of their weight).
void rest(Engine& eng) {
  eng.step(static_cast<long long>(2e-3 / eng.dt()));
}

// A doublet of two 15 um spheres along x, lying on the plate at `at` (its centre).
constexpr double kDoubletR = 15e-6;
void addDoublet(BodyStore& b, const Plate& p, std::array<double, 3> at) {
  const ClumpMassProperties mp = clumpMassProperties(
      {{{-kDoubletR, 0, 0}, kDoubletR}, {{kDoubletR, 0, 0}, kDoubletR}}, 1020.0, 48);
  b.addClump(at, mp.orientation, mp.principal_members, {mp.mass, mp.principal_inertia}, p.pa12);
}

double speed(const Engine& eng, std::size_t i) {
  const BodyStore& b = eng.bodies();
  return std::sqrt(b.vx[i] * b.vx[i] + b.vy[i] * b.vy[i] + b.vz[i] * b.vz[i]);
}

}  // namespace

TEST(DemSettle, ASphereSetSlidingRollsOnAtFiveSeventhsOfItsSpeedAndIsThenLeftOut) {
  Plate p;
  BodyStore b;
  b.addSphere({0, 0, kR}, kR, p.pa12, 1020.0);
  Engine eng(b, p.t, p.settings(), {p.floor()});
  rest(eng);
  const double v0 = 0.02;
  eng.setVelocity(eng.bodies().id[0], {v0, 0, 0}, {0, 0, 0});
  // Sliding: its contact point moves at v0 over the plate. Counted.
  eng.step(1);
  Engine::Speeds s = eng.particleSpeeds(kSlip);
  EXPECT_EQ(s.particles, 1u);
  EXPECT_EQ(s.rolling, 0u);
  EXPECT_NEAR(s.max, v0, 1e-3 * v0);
  // Friction mu g brakes it and spins it up until it rolls: after t = 2 v0 / (7 mu g) at
  // 5/7 v0 (a solid sphere, I = 2/5 m r^2).
  const double mu = p.t.pair(p.pa12, p.steel).friction;
  const double t_slip = 2.0 * v0 / (7.0 * mu * kG);
  eng.step(static_cast<long long>(2.0 * t_slip / eng.dt()));
  EXPECT_NEAR(speed(eng, 0), 5.0 / 7.0 * v0, 1e-2 * v0);
  s = eng.particleSpeeds(kSlip);
  EXPECT_EQ(s.particles, 0u);
  EXPECT_EQ(s.rolling, 1u);
  EXPECT_NEAR(s.rolling_max, 5.0 / 7.0 * v0, 1e-2 * v0);
  EXPECT_EQ(s.max, 0.0);
  // It rolls on at that speed: nothing but rolling resistance would stop it, which is why
  // a speed criterion must not wait for it.
  eng.step(static_cast<long long>(5e-3 / eng.dt()));
  EXPECT_NEAR(speed(eng, 0), 5.0 / 7.0 * v0, 1e-2 * v0);
  EXPECT_EQ(eng.particleSpeeds(kSlip).rolling, 1u);
  // Without the leaving out, it is a particle like any other.
  s = eng.particleSpeeds();
  EXPECT_EQ(s.particles, 1u);
  EXPECT_EQ(s.rolling, 0u);
  EXPECT_NEAR(s.max, 5.0 / 7.0 * v0, 1e-2 * v0);
}

TEST(DemSettle, RollingParticlesThatTouchEachOtherAndParticlesInFlightAreCounted) {
  Plate p;
  BodyStore b;
  // Two spheres side by side on the plate, just touching (10 nm overlaps, too small to
  // push them apart within a step), one alone on the plate and one in the air.
  constexpr double z = kR - 0.01e-6;
  b.addSphere({0, 0, z}, kR, p.pa12, 1020.0);
  b.addSphere({0, 2 * kR - 0.01e-6, z}, kR, p.pa12, 1020.0);
  b.addSphere({400e-6, 0, z}, kR, p.pa12, 1020.0);
  b.addSphere({200e-6, 0, 200e-6}, kR, p.pa12, 1020.0);
  Engine eng(b, p.t, p.settings(), {p.floor()});
  const double v = 0.01;
  for (std::size_t i = 0; i < 4; ++i) {
    eng.setVelocity(static_cast<std::int64_t>(i), {v, 0, 0},
                    {0, i < 3 ? v / kR : 0.0, 0});  // omega_y = v / r: rolling
  }
  eng.step(1);
  const Engine::Speeds s = eng.particleSpeeds(kSlip);
  EXPECT_EQ(s.rolling, 1u);  // the one alone on the plate
  EXPECT_NEAR(s.rolling_max, v, 1e-3 * v);
  EXPECT_EQ(s.particles, 3u);
  EXPECT_NEAR(s.max, v, 1e-3 * v);
}

TEST(DemSettle, AFibreRollingAcrossThePlateIsLeftOutAsOneParticle) {
  Plate p;
  const std::int32_t glass = p.t.find("glass_fibre");
  constexpr double r = 4e-6, seg = 25e-6;
  const double m = p.t[glass].density * M_PI * r * r * seg;  // per segment, lumped
  BodyStore b;
  b.addFibre({{0, 0, r}, {seg, 0, r}, {2 * seg, 0, r}}, r, glass, {m / 2, m, m / 2},
             {0.2 * m * r * r, 0.4 * m * r * r, 0.2 * m * r * r});
  EngineSettings settings = p.settings();
  settings.dt = 4e-9;  // the bonds' step (Eq. 16)
  Engine eng(b, p.t, settings, {p.floor()});
  rest(eng);
  // Rolling across its axis, along y: omega_x = -v / r.
  const double v = 0.01;
  for (std::size_t i = 0; i < 3; ++i)
    eng.setVelocity(eng.bodies().id[i], {0, v, 0}, {-v / r, 0, 0});
  eng.step(1);
  Engine::Speeds s = eng.particleSpeeds(kSlip);
  EXPECT_EQ(s.rolling, 1u);
  EXPECT_EQ(s.particles, 0u);
  EXPECT_NEAR(s.rolling_max, v, 1e-3 * v);
  // One node slipping (its spin stopped) holds the whole fibre: counted.
  eng.setVelocity(eng.bodies().id[1], {0, v, 0}, {0, 0, 0});
  eng.step(1);
  s = eng.particleSpeeds(kSlip);
  EXPECT_EQ(s.rolling, 0u);
  EXPECT_EQ(s.particles, 1u);
  // Pushed along y without spin instead, it slides: counted.
  for (std::size_t i = 0; i < 3; ++i)
    eng.setVelocity(eng.bodies().id[i], {0, v, 0}, {0, 0, 0});
  eng.step(1);
  s = eng.particleSpeeds(kSlip);
  EXPECT_EQ(s.rolling, 0u);
  EXPECT_EQ(s.particles, 1u);
}

TEST(DemSettle, ARollerOnAPlateWithRollingResistanceIsCounted) {
  // With rolling resistance the rolling sphere slows down and stops by itself: the
  // settle waits for it.
  MaterialTable t;
  Material pa12 = t[t.find("PA12")], steel = t[t.find("steel_316L")];
  pa12.name = "pa12_rolling", steel.name = "steel_rolling";
  pa12.rolling_friction = steel.rolling_friction = 0.1;
  const std::int32_t pm = t.add(pa12), sm = t.add(steel);
  WallSpec floor;
  floor.shape = WallSpec::Shape::kPlane;
  floor.direction = {0, 0, 1};
  floor.material = sm;
  EngineSettings s;
  s.dt = 2e-8;
  s.cohesion = false;
  BodyStore b;
  b.addSphere({0, 0, kR}, kR, pm, 1020.0);
  Engine eng(b, t, s, {floor});
  rest(eng);
  const double v = 0.01;
  eng.setVelocity(eng.bodies().id[0], {v, 0, 0}, {0, v / kR, 0});
  eng.step(1);
  const Engine::Speeds sp = eng.particleSpeeds(kSlip);
  EXPECT_EQ(sp.rolling, 0u);
  EXPECT_EQ(sp.particles, 1u);
}

TEST(DemSettle, AClumpOfSeveralSpheresIsCountedEvenWhileItRollsCleanly) {
  Plate p;
  // A doublet lying on the plate, rolling about its long axis (x) without slipping at
  // either member: clean rolling at this instant, but a clump of several spheres
  // generally rocks as it rolls, so it stays counted.
  BodyStore b;
  addDoublet(b, p, {0, 0, kDoubletR});
  Engine eng(b, p.t, p.settings(), {p.floor()});
  rest(eng);
  const double v = 0.01;
  eng.setVelocity(eng.bodies().id[0], {0, v, 0}, {-v / kDoubletR, 0, 0});
  eng.step(1);
  const Engine::Speeds s = eng.particleSpeeds(kSlip);
  EXPECT_EQ(s.rolling, 0u);
  EXPECT_EQ(s.particles, 1u);
  EXPECT_NEAR(s.max, v, 1e-3 * v);
}

TEST(DemSettle, TheSpeedRuleLeavesRollersOutByDefaultAndSaysHowMany) {
  Plate p;
  BodyStore b;
  b.addSphere({0, 0, kR}, kR, p.pa12, 1020.0);
  b.addSphere({200e-6, 0, kR}, kR, p.pa12, 1020.0);
  Engine eng(b, p.t, p.settings(), {p.floor()});
  rest(eng);
  eng.setVelocity(eng.bodies().id[0], {0.01, 0, 0}, {0, 0.01 / kR, 0});  // rolls
  eng.setVelocity(eng.bodies().id[1], {0, 0, 0}, {0, 0, 0});
  eng.step(1);
  SettleRule rule;  // max_speed below 5 mm/s, rollers left out
  rule.threshold = 5e-3;
  SettleRule::Reading r = rule.read(eng);
  EXPECT_TRUE(rule.met(r));
  EXPECT_EQ(r.rolling, 1u);
  const std::string text = rule.describe(r);
  EXPECT_NE(text.find("1 particle rolling freely on walls left out"), std::string::npos) << text;
  rule.leave_out_rolling = false;
  r = rule.read(eng);
  EXPECT_FALSE(rule.met(r));
  EXPECT_NEAR(r.value, 0.01, 1e-5);
  EXPECT_EQ(r.rolling, 0u);
}

// A settle that is not met says where the motion is: how many particles are at the
// threshold or faster, and where the fastest is (a doublet clump sliding along the
// plate at 0.01 m/s beside a sphere at rest; the rule counts clumps even as they roll).
TEST(DemSettle, ASettleNotMetSaysHowManyMoveAndWhereTheFastestIs) {
  Plate p;
  BodyStore b;
  b.addSphere({0, 0, kR}, kR, p.pa12, 1020.0);
  addDoublet(b, p, {400e-6, 50e-6, kDoubletR});
  const auto clump = b.id[1];
  Engine eng(b, p.t, p.settings(), {p.floor()});
  rest(eng);
  eng.setVelocity(clump, {0.01, 0, 0}, {0, 0, 0});
  SettleRule rule;
  rule.threshold = 5e-3;
  EXPECT_FALSE(rule.met(eng));
  const std::string text = rule.diagnose(eng);
  EXPECT_NE(text.find("; 1 of 2 particles at 0.005 m/s or faster, the fastest at x = 400 um, "
                      "y = 50 um, z = "),
            std::string::npos)
      << text;
  rule.measure = SettleRule::Measure::kKineticEnergy;
  EXPECT_NE(rule.diagnose(eng).find("; the fastest particle, at 0.01 m/s, at x = 400 um"),
            std::string::npos)
      << rule.diagnose(eng);
}
