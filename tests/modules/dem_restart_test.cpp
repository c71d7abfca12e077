// Resuming the engine from its state (powderbed/engine_state.hpp): bit for bit when the
// bodies, walls and step are the same; the contact history by keys when they are not.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include "dem/engine.hpp"
#include "powderbed/mass_properties.hpp"

using namespace powderbed;
using namespace powderbed::dem;

namespace {

// Spheres, three-sphere clumps and two-segment glass fibres dropped into a periodic box
// onto a plate, with a counter-rotating cylinder moving through them: pairs, walls,
// segments, bonds and clump spins all carry history.
struct Mixed {
  MaterialTable mats;
  BodyStore b;
  std::vector<WallSpec> walls;
  EngineSettings s;
  Mixed(int threads) {
    const auto pa = mats.find("PA12"), glass = mats.find("glass_fibre"),
               steel = mats.find("steel_316L");
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(0, 1);
    const double W = 300e-6;
    // Three layers of ten by ten on a 30 um grid, spheres and clumps of a 15.1 um outer
    // radius (each presses on its neighbours by 0.2 um: contacts from the start), and a
    // layer of three-node fibres lying on the top layer (pressing by 0.1 um).
    std::vector<ClumpMember> members = {
        {{0, 0, 0}, 15.1e-6}, {{5e-6, 2e-6, 0}, 8e-6}, {{-2e-6, 5e-6, 3e-6}, 7e-6}};
    const ClumpMassProperties p = clumpMassProperties(members, 1020.0, 32);
    for (int n = 0; n < 300; ++n) {
      const std::array<double, 3> at{(n % 10 + 0.5) * 30e-6, (n / 10 % 10 + 0.5) * 30e-6,
                                     16e-6 + 30e-6 * (n / 100)};
      if (n % 4 == 0)
        b.addClump(at, p.orientation, p.principal_members, {p.mass, p.principal_inertia}, pa);
      else
        b.addSphere(at, 15.1e-6, pa, 1020.0);
    }
    for (int n = 0; n < 20; ++n) {
      const double r = 4e-6, seg = 8e-6, m = 2590.0 * M_PI * r * r * seg;
      const std::array<double, 3> at{(n % 10 + 0.3) * 30e-6, (n / 10 * 5 + 1.5) * 30e-6,
                                     16e-6 + 60e-6 + 15.1e-6 + 4e-6 - 0.1e-6};
      b.addFibre({at, {at[0] + seg, at[1], at[2]}, {at[0] + 2 * seg, at[1], at[2]}}, r, glass,
                 {0.5 * m, m, 0.5 * m}, {0.2 * m * r * r, 0.4 * m * r * r, 0.2 * m * r * r});
    }
    for (std::size_t i = 0; i < b.size(); ++i) {
      const bool fibre = b.kind[i] == BodyKind::kFibreNode;
      b.vx[i] = 0.2 * (2 * u(rng) - 1), b.vy[i] = 0.2 * (2 * u(rng) - 1);
      b.vz[i] = fibre ? 0.0 : 0.2 * (2 * u(rng) - 1);
    }
    WallSpec plate;
    plate.name = "plate";
    plate.material = steel;
    WallSpec roller;
    roller.name = "roller";
    roller.shape = WallSpec::Shape::kCylinder;
    roller.material = steel;
    roller.radius = 1e-3;
    roller.direction = {0, 1, 0};
    roller.position = {100e-6, 0.5 * W, 1e-3 + 98.5e-6};  // 0.5 um into the fibres under it
    roller.velocity = {0.5, 0, 0};
    roller.angular_velocity = {0, -500, 0};
    walls = {plate, roller};
    s.threads = threads;
    s.adaptive_threads = false;
    s.parallel_min_bodies = 0;
    s.periodic = {true, true, false};
    s.periodic_hi = {W, W, 0};
  }
};

void expectSameBodies(const BodyStore& x, const BodyStore& y) {
  ASSERT_EQ(x.id, y.id);
  EXPECT_EQ(x.px, y.px);
  EXPECT_EQ(x.py, y.py);
  EXPECT_EQ(x.pz, y.pz);
  EXPECT_EQ(x.vx, y.vx);
  EXPECT_EQ(x.vz, y.vz);
  EXPECT_EQ(x.wx, y.wx);
  EXPECT_EQ(x.wy, y.wy);
  EXPECT_EQ(x.qw, y.qw);
  EXPECT_EQ(x.qx, y.qx);
}

}  // namespace

TEST(DemRestart, ResumingTheStateContinuesBitForBit) {
  for (int threads : {1, 2}) {
    Mixed m(threads);
    Engine a(m.b, m.mats, m.s, m.walls);
    a.step(3000);
    const EngineState st = a.state();
    const BodyStore at_save = a.bodies();
    ASSERT_GT(a.contactCount(), 30u);
    EXPECT_GT(std::count(st.es_touch.begin(), st.es_touch.end(), 1), 0);
    EXPECT_GT(std::count(st.wall_touch.begin(), st.wall_touch.end(), 1), 10);
    EXPECT_NE(a.wallForce(1)[2], 0.0);  // the roller is in contact
    a.step(1500);                       // straight on
    Engine b(at_save, m.mats, m.s, m.walls, &st);
    EXPECT_TRUE(b.resumedExactly());
    EXPECT_EQ(b.time(), st.time);
    EXPECT_EQ(b.stepCount(), 3000);
    b.step(1500);
    expectSameBodies(a.bodies(), b.bodies());
    EXPECT_EQ(a.contactCount(), b.contactCount());
    EXPECT_EQ(a.wallForce(1), b.wallForce(1));
    EXPECT_EQ(a.wall(1).position, b.wall(1).position);
    EXPECT_EQ(a.stats().rebuilds, b.stats().rebuilds);
    // Without the state the same bodies go another way (the test can fail).
    Engine c(at_save, m.mats, m.s, m.walls);
    c.step(1500);
    EXPECT_NE(a.bodies().px, c.bodies().px);
  }
}

// A state saved just before a rebuild that re-sorts the bodies (the engine's grid of
// the last rebuild is not in the state, and the sort once took its cell size from it:
// resumed in that window, a run went another way; found by mpi_sweep.sh's resume).
TEST(DemRestart, AStateSavedJustBeforeASortingRebuildContinuesBitForBit) {
  for (int threads : {1, 2}) {
    Mixed m(threads);
    m.s.sort_every = 2;  // rebuilds 1, 3, 5, ... sort
    Engine a(m.b, m.mats, m.s, m.walls);
    a.step(500);
    while (a.stats().rebuilds % 2 != 0)  // the next rebuild sorts
      a.step(1);
    const long long rebuilds = a.stats().rebuilds;
    const EngineState st = a.state();
    const BodyStore at_save = a.bodies();
    const long long steps = a.stepCount();
    while (a.stats().rebuilds < rebuilds + 3)
      a.step(1);
    const long long more = a.stepCount() - steps;
    Engine b(at_save, m.mats, m.s, m.walls, &st);
    ASSERT_TRUE(b.resumedExactly());
    b.step(more);
    EXPECT_EQ(a.stats().rebuilds, b.stats().rebuilds);
    expectSameBodies(a.bodies(), b.bodies());
    EXPECT_EQ(a.contactCount(), b.contactCount());
  }
}

// Resumed with one body gone (so not exactly), every touching contact whose two sides
// are still there keeps its tangential spring: the restored springs are the saved ones
// advanced by the constructor's one force evaluation (well within 1 %); without the
// state they start from nothing.
TEST(DemRestart, ContactHistoryIsCarriedOverByKeysWhenTheBodiesDiffer) {
  Mixed m(1);
  for (std::size_t i = 0; i < m.b.size(); ++i)
    m.b.vx[i] *= 0.2, m.b.vz[i] = -0.2;
  Engine a(m.b, m.mats, m.s, m.walls);
  a.step(8000);
  const EngineState st = a.state();
  std::vector<char> keep(a.bodies().size(), 1);
  for (std::size_t i = 0; i < keep.size(); ++i)
    if (a.bodies().kind[i] == BodyKind::kSphere) {
      keep[i] = 0;  // one sphere gone
      break;
    }
  const BodyStore fewer = a.bodies().select(keep);
  using Springs = std::map<std::pair<std::uint64_t, std::uint64_t>, std::array<double, 3>>;
  auto springs = [](const EngineState& s) {
    Springs out;
    for (std::size_t q = 0; q < s.pair_touch.size(); ++q) {
      if (!s.pair_touch[q]) continue;
      auto ka = s.element_key[static_cast<std::size_t>(s.pair_elements[2 * q])],
           kb = s.element_key[static_cast<std::size_t>(s.pair_elements[2 * q + 1])];
      double sg = 1;
      if (kb < ka) std::swap(ka, kb), sg = -1;
      out[{ka, kb}] = {sg * s.pair_history[3 * q], sg * s.pair_history[3 * q + 1],
                       sg * s.pair_history[3 * q + 2]};
    }
    // Wall springs as pairs (element key, ~wall index).
    const std::size_t nw = s.wall_name.size();
    for (std::size_t k = 0; k < s.wall_touch.size(); ++k)
      if (s.wall_touch[k])
        out[{s.element_key[k / nw], ~std::uint64_t{k % nw}}] = {
            s.wall_history[3 * k], s.wall_history[3 * k + 1], s.wall_history[3 * k + 2]};
    return out;
  };
  const Springs saved = springs(st);
  Engine keyed(fewer, m.mats, m.s, m.walls, &st);
  EXPECT_FALSE(keyed.resumedExactly());
  Engine fresh(fewer, m.mats, m.s, m.walls);
  const Springs with = springs(keyed.state()), without = springs(fresh.state());
  auto norm = [](const std::array<double, 3>& u) {
    return std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
  };
  int carried = 0, close = 0, fresh_small = 0, compared = 0;
  for (const auto& [key, u] : saved) {
    if (norm(u) < 1e-12) continue;
    const auto it = with.find(key);
    if (it == with.end()) continue;  // a side was the sphere taken out, or they parted
    ++carried;
    const std::array<double, 3> d = {it->second[0] - u[0], it->second[1] - u[1],
                                     it->second[2] - u[2]};
    close += norm(d) < 0.01 * norm(u);
    const auto jt = without.find(key);
    if (jt != without.end()) {
      ++compared;
      fresh_small += norm(jt->second) < 0.1 * norm(u);
    }
  }
  std::printf("springs saved %zu, carried %d, within 1 %% %d; without the state %d of %d small\n",
              saved.size(), carried, close, fresh_small, compared);
  EXPECT_GT(carried, 20);
  EXPECT_GE(close, carried * 95 / 100);
  EXPECT_GE(fresh_small, compared * 9 / 10);
}
