// The voxel bed analyser against numbers it does not compute: sphere and capsule volumes,
// the FCC packing fraction, the height map of a monolayer (closed form), the roughness of
// a sinusoid, a hand-counted coordination number, a cavity of known size.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <numeric>

#include <tbb/task_arena.h>
#include <yaml-cpp/yaml.h>

#include "bed_analyser/bed_analysis.hpp"
#include "bed_analyser/overlap_contacts.hpp"
#include "bed_analyser/voxel_bed.hpp"
#include "lattice/lattice.hpp"
#include "test_util.hpp"

namespace powderbed::vdb {
namespace {

constexpr double kPi = 3.14159265358979323846;

double voxelVolume(const openvdb::FloatGrid& g, double h) {
  double s = 0.0;
  for (auto it = g.cbeginValueOn(); it; ++it)
    s += static_cast<double>(*it) * it.getVoxelCount();
  return s * h * h * h;
}

TEST(VdbVoxelise, SphereVolumeWithinHalfPercentAtDefaultVoxel) {
  // PA12 D50/2 and a small member: 28 um and 6 um radius, off-grid centres.
  for (double r : {28.0, 6.0}) {
    SolidPrimitive s{{10.3, -4.7, 33.1}, {10.3, -4.7, 33.1}, r, 0};
    const VoxelOptions opt;  // defaults: 1.5 um, 4^3 samples
    const auto vb = voxelise({s}, opt);
    const double v = voxelVolume(*vb.fraction, opt.voxel_um);
    const double exact = 4.0 / 3.0 * kPi * r * r * r;
    EXPECT_NEAR(v / exact, 1.0, 0.005) << "r = " << r;
    std::printf("measured: sphere r = %.0f um, voxel/exact volume = %.5f\n", r, v / exact);
  }
}

TEST(VdbVoxelise, CapsuleVolumeWithinHalfPercentAtDefaultVoxel) {
  // A glass fibre of the spec: 8 um diameter, 100 um long axis, oblique.
  const double r = 4.0;
  const std::array<double, 3> a{0.2, 0.1, 0.3}, b{70.0, 50.0, 45.0};
  const double L = std::sqrt(69.8 * 69.8 + 49.9 * 49.9 + 44.7 * 44.7);
  const auto vb = voxelise({{a, b, r, 0}}, VoxelOptions{});
  const double exact = kPi * r * r * L + 4.0 / 3.0 * kPi * r * r * r;
  EXPECT_NEAR(voxelVolume(*vb.fraction, 1.5) / exact, 1.0, 0.005);
  std::printf("measured: capsule r = 4 um, voxel/exact volume = %.5f\n",
              voxelVolume(*vb.fraction, 1.5) / exact);
  // The level set: zero crossing at the surface, sign inside and out.
  auto acc = vb.sdf->getConstAccessor();
  const double h = 1.5;
  EXPECT_LT(acc.getValue(openvdb::Coord(24, 17, 15)), 0.0f);   // near the axis
  EXPECT_GT(acc.getValue(openvdb::Coord(-20, 40, 60)), 0.0f);  // far outside
  EXPECT_TRUE(vb.sdf->getGridClass() == openvdb::GRID_LEVEL_SET);
  (void)h;
}

TEST(VdbVoxelise, ResultDoesNotDependOnThreadCount) {
  std::vector<SolidPrimitive> s;
  for (int i = 0; i < 20; ++i) {
    const std::array<double, 3> c{i * 17.3, (i % 3) * 11.0, (i % 5) * 9.0};
    s.push_back({c, c, 9.0 + i % 4, i});
  }
  const auto a = voxelise(s, VoxelOptions{});
  tbb::task_arena one(1);
  VoxelBed b;
  one.execute([&] { b = voxelise(s, VoxelOptions{}); });
  EXPECT_EQ(voxelVolume(*a.fraction, 1.5), voxelVolume(*b.fraction, 1.5));
  EXPECT_EQ(a.sdf->activeVoxelCount(), b.sdf->activeVoxelCount());
}

// A 6 x 6 x 6 cell FCC lattice of touching 20 um spheres, and its cell edge in um.
struct Fcc {
  LatticeSpec spec;
  BodyStore bodies;
  double a = 0.0;
};
Fcc fccLattice() {
  Fcc f;
  f.spec.type = LatticeType::kFaceCentredCubic;
  f.spec.radius = 20e-6;
  f.spec.cells = {6, 6, 6};
  buildLattice(f.spec, 0, 1000.0, f.bodies);
  f.a = touchingLatticeConstant(f.spec.type, f.spec.radius) * 1e6;
  return f;
}

TEST(VdbAnalysis, FccLatticeGivesItsPackingFraction) {
  const Fcc fcc = fccLattice();
  const BodyStore& bodies = fcc.bodies;
  const double a = fcc.a;
  // Whole unit cells well inside the lattice.
  BoxUm box{{a, a, a}, {5 * a, 5 * a, 5 * a}};
  MaterialTable mats;
  const PeriodicFrame frame;
  const auto exact = packingDensityExact(particleSolids(bodies, mats, frame), frame, box);
  const double theory = kPi / (3.0 * std::sqrt(2.0));
  EXPECT_NEAR(exact.packing_density, theory, 1e-9);
  const auto vb = voxelise(solidPrimitives(bodies, frame), VoxelOptions{});
  const auto por = porosityFields(*vb.fraction, 1.5, box, 10);
  EXPECT_NEAR(por.packing_density / theory, 1.0, 0.005);
  std::printf("measured: FCC exact %.6f, voxel %.6f, theory %.6f\n", exact.packing_density,
              por.packing_density, theory);
  // The porosity grid's whole windows (those not cut by the box) average to the lattice's
  // porosity: 15 um windows sample the 56.6 um cell unevenly, hence 1 %.
  const auto bb = por.porosity->evalActiveVoxelBoundingBox();
  double sum = 0, n = 0;
  for (auto it = por.porosity->cbeginValueOn(); it; ++it) {
    const auto c = it.getCoord();
    bool edge = false;
    for (int k = 0; k < 3; ++k)
      edge = edge || c[k] == bb.min()[k] || c[k] == bb.max()[k];
    if (!edge) sum += *it, n += 1;
  }
  EXPECT_GT(n, 500);
  EXPECT_NEAR(sum / n, 1.0 - theory, 0.01);
}

// The packing profile along x: on an FCC lattice, windows of whole unit cells hold the
// lattice's fraction. With the spheres past x = 3.25 a taken away, the window [3 a, 4 a]
// holds what the last planes' spheres (2 per a^2 in a plane, r = a / (2 sqrt 2)) reach
// into it, the integral of pi (r^2 - (x - x_c)^2) over it; the last window is empty, the
// profile's minimum says so, and the windows still add up to the box's packing density.
TEST(VdbAnalysis, PackingProfileAlongXShowsWhereTheBedEnds) {
  const Fcc fcc = fccLattice();
  const BodyStore& full = fcc.bodies;
  const double a = fcc.a;
  const BoxUm box{{a, a, a}, {5 * a, 5 * a, 5 * a}};
  const double theory = kPi / (3.0 * std::sqrt(2.0));
  const PeriodicFrame frame;
  auto profileOf = [&](const BodyStore& bodies, PorosityResult& por) {
    const auto vb = voxelise(solidPrimitives(bodies, frame), VoxelOptions{});
    por = porosityFields(*vb.fraction, 1.5, box, 10);
    return packingProfileX(por, box, a);
  };
  PorosityResult por;
  const PackingProfile whole = profileOf(full, por);
  ASSERT_EQ(whole.packing.size(), 4u);
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_NEAR(whole.x0_um[k], a * static_cast<double>(k + 1), 1.5) << k;
    EXPECT_NEAR(whole.packing[k] / theory, 1.0, 0.005) << "window " << k;
  }
  EXPECT_LT(whole.cv, 0.005);
  EXPECT_EQ(whole.thin, -1);  // no window under half the median

  std::vector<char> keep(full.size());
  for (std::size_t i = 0; i < full.size(); ++i)
    keep[i] = full.px[i] * 1e6 < 3.25 * a;  // the lattice planes lie a / 2 apart
  const PackingProfile cut = profileOf(full.select(keep), por);
  ASSERT_EQ(cut.packing.size(), 4u);
  EXPECT_NEAR(cut.packing[0] / theory, 1.0, 0.005);
  EXPECT_NEAR(cut.packing[1] / theory, 1.0, 0.005);
  // Four windows: the median is the mean of the middle two (the cut one and a full one),
  // and the empty last window is under half of it.
  EXPECT_DOUBLE_EQ(cut.median, 0.5 * (std::min(cut.packing[0], cut.packing[1]) + cut.packing[2]));
  EXPECT_EQ(cut.thin, 3);
  EXPECT_LT(cut.packing[3], 1e-12);
  std::vector<double> planes;  // the x of the lattice planes left, um
  for (std::size_t i = 0; i < full.size(); ++i)
    if (keep[i] && std::none_of(planes.begin(), planes.end(),
                                [&](double x) { return std::abs(x - full.px[i] * 1e6) < 1e-6; }))
      planes.push_back(full.px[i] * 1e6);
  // The window's own edges (whole voxel columns: within a voxel of 3 a and 4 a).
  const double r = fcc.spec.radius * 1e6, w0 = cut.x0_um[2], w1 = cut.x1_um[2];
  EXPECT_NEAR(w0, 3 * a, 1.5);
  EXPECT_NEAR(w1, 4 * a, 1.5);
  double in_window = 0.0;  // um^3 per a^2 of a plane
  for (double xc : planes) {
    const double lo = std::max(w0, xc - r), hi = std::min(w1, xc + r);
    if (hi <= lo) continue;
    auto F = [&](double x) {
      return kPi * (r * r * (x - xc) - (x - xc) * (x - xc) * (x - xc) / 3.0);
    };
    in_window += 2.0 * (F(hi) - F(lo)) / (a * a);
  }
  ASSERT_GT(in_window, 0.0);
  EXPECT_NEAR(cut.packing[2] / (in_window / (w1 - w0)), 1.0, 0.005);
  std::printf(
      "measured: window [%.2f, %.2f] um %.5f, analytic %.5f; whole cells %.5f, theory %.5f\n", w0,
      w1, cut.packing[2], in_window / (w1 - w0), cut.packing[0], theory);
  EXPECT_EQ(cut.packing[3], 0.0);
  EXPECT_EQ(cut.min, 0.0);
  EXPECT_NEAR(cut.max / theory, 1.0, 0.005);
  double sum = 0.0;
  for (std::size_t k = 0; k < 4; ++k)
    sum += cut.packing[k] * (cut.x1_um[k] - cut.x0_um[k]);
  EXPECT_NEAR(sum / (box.hi[0] - box.lo[0]), por.packing_density, 1e-12);
}

TEST(VdbAnalysis, MonolayerHeightMapMatchesClosedForm) {
  // Touching spheres r on a square grid of pitch 2r, resting on z = 0. Over one cell the
  // height is r + sqrt(r^2 - rho^2) inside the disc and 0 outside, so the mean height is
  // (pi r^3 + 2/3 pi r^3) / (4 r^2) = 5 pi r / 12.
  const double r = 20.0;
  std::vector<SolidPrimitive> s;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j) {
      const std::array<double, 3> c{(2 * i + 1) * r, (2 * j + 1) * r, r};
      s.push_back({c, c, r, i * 8 + j});
    }
  const auto vb = voxelise(s, VoxelOptions{});
  BoxUm box{{2 * r, 2 * r, 0}, {14 * r, 14 * r, 2 * r}};  // whole cells, inner 6 x 6
  const auto map = rayCastHeightMap(*vb.sdf, box, 0.5, 0.0);
  const double mean = std::accumulate(map.z.begin(), map.z.end(), 0.0) / map.z.size();
  EXPECT_NEAR(mean / (5.0 * kPi * r / 12.0), 1.0, 0.01);
  std::printf("measured: monolayer mean height %.4f um, closed form %.4f um\n", mean,
              5.0 * kPi * r / 12.0);
  EXPECT_NEAR(*std::max_element(map.z.begin(), map.z.end()), 2 * r, 0.3);
  // The slab through a row of centres: at each x the highest hit is r + sqrt(r^2 - dx^2).
  const auto prof = slabProfile(map, 7 * r - 0.3, 7 * r + 0.3);
  double worst = 0.0;
  for (int i = 0; i < map.nx; ++i) {
    const double x = map.x0 + i * map.dx;
    const double dx = std::fmod(x, 2 * r) - r;
    const double want = r + std::sqrt(std::max(0.0, r * r - dx * dx));
    if (std::abs(dx) < 0.95 * r) worst = std::max(worst, std::abs(prof[i] - want));
  }
  EXPECT_LT(worst, 0.3);  // a fifth of a voxel
}

TEST(VdbAnalysis, RoughnessOfSinusoidalSurface) {
  // z = z0 + A sin(2 pi x / lambda) as a level set written directly (distance to the
  // surface to first order in the slope), sampled over whole periods: the profile's
  // standard deviation with N - 1 is A sqrt(N / (2 (N - 1))).
  const double h = 1.0, A = 6.0, lambda = 80.0, z0 = 40.0;
  auto grid = openvdb::FloatGrid::create(3.0f);
  grid->setTransform(openvdb::math::Transform::createLinearTransform(h));
  grid->setGridClass(openvdb::GRID_LEVEL_SET);
  auto acc = grid->getAccessor();
  for (int i = -5; i <= 165; ++i)
    for (int j = -5; j <= 45; ++j)
      for (int k = 0; k <= 60; ++k) {
        const double x = i * h, z = k * h;
        const double f = z0 + A * std::sin(2 * kPi * x / lambda);
        const double fp = A * 2 * kPi / lambda * std::cos(2 * kPi * x / lambda);
        const double d = (z - f) / std::sqrt(1 + fp * fp);
        if (std::abs(d) < 3.0)
          acc.setValueOn(openvdb::Coord(i, j, k), static_cast<float>(d));
        else
          acc.setValueOff(openvdb::Coord(i, j, k), d < 0 ? -3.0f : 3.0f);
      }
  BoxUm box{{0, 0, 0}, {160, 40, 60}};
  const auto map = rayCastHeightMap(*grid, box, 0.5, 0.0);
  const auto prof = slabProfile(map, 10, 30);
  const double N = static_cast<double>(prof.size());
  EXPECT_NEAR(roughness(prof) / (A * std::sqrt(N / (2 * (N - 1)))), 1.0, 0.01);
  std::printf("measured: sinusoid roughness %.4f um, expected %.4f um\n", roughness(prof),
              A * std::sqrt(N / (2 * (N - 1))));
  const auto sa_sq = arealRoughness(map.z);
  EXPECT_NEAR(sa_sq[1] / (A / std::sqrt(2.0)), 1.0, 0.01);  // Sq of a sinusoid
  EXPECT_NEAR(sa_sq[0] / (2 * A / kPi), 1.0, 0.01);         // Sa of a sinusoid
  // A flat surface has no roughness (and the test can tell the two apart).
  EXPECT_NEAR(roughness(std::vector<double>(50, 3.0)), 0.0, 1e-12);
}

TEST(VdbAnalysis, CoordinationNumberOfHandBuiltCluster) {
  BodyStore b;
  MassProperties mp{1e-12, {1e-22, 1e-22, 1e-22}};
  const std::vector<ClumpMember> two{{{-5e-6, 0, 0}, 6e-6}, {{5e-6, 0, 0}, 6e-6}};
  const auto A = b.addClump({0, 0, 0}, {1, 0, 0, 0}, two, mp, 0);
  const auto B = b.addClump({0, 20e-6, 0}, {1, 0, 0, 0}, two, mp, 0);
  const auto S = b.addSphere({20e-6, 0, 0}, 5e-6, 0, 1000);
  const auto f = b.addFibre({{0, 0, 30e-6}, {10e-6, 0, 30e-6}, {20e-6, 0, 30e-6}}, 2e-6, 0,
                            {1e-13, 1e-13, 1e-13}, {1e-25, 1e-25, 1e-25});
  const auto F = static_cast<std::size_t>(b.bond_a[b.fibre_first_bond[f]]);  // first node
  const auto S2 = b.addSphere({90e-6, 0, 0}, 5e-6, 0, 1000);                 // no contacts
  ContactList c;
  auto add = [&](std::size_t x, std::size_t y) {
    c.body_a.push_back(static_cast<std::int32_t>(x));
    c.body_b.push_back(static_cast<std::int32_t>(y));
    c.point.push_back({});
    c.normal_force.push_back({});
    c.tangential_force.push_back({});
  };
  add(A, B);      // member 1 of A with B
  add(A, B);      // member 2 of A with B: the clump's contacts are summed
  add(A, S);      // clump with sphere
  add(F, F + 2);  // two nodes of one fibre: not a contact
  add(F + 1, S);  // fibre with sphere
  // Counted by hand: contacts A-B, A-B, A-S, F-S = 4; particles A, B, S, F, S2 = 5.
  const auto z = coordinationNumber(b, c);
  EXPECT_EQ(z.contacts, 4u);
  EXPECT_EQ(z.particles, 5u);
  EXPECT_DOUBLE_EQ(z.coordination_number, 8.0 / 5.0);
  // A removed body is not a particle, nor are its contacts.
  b.flags[S2] |= kBodyRemoved;
  b.flags[S] |= kBodyRemoved;
  const auto z2 = coordinationNumber(b, c);
  EXPECT_EQ(z2.particles, 3u);
  EXPECT_EQ(z2.contacts, 2u);
}

// Eq. (19) over the analysis box (issue 22): a chain of five spheres along x, contacts
// between neighbours, and a fibre lying across the periodic face x = 0 whose centre (by
// the minimum image) is at x = 0.
TEST(VdbAnalysis, CoordinationNumberCountsTheParticlesInTheBox) {
  BodyStore b;
  for (int i = 0; i < 5; ++i)
    b.addSphere({(20.0 + 10.0 * i) * 1e-6, 5e-6, 5e-6}, 5e-6, 0, 1000);  // x = 20 ... 60 um
  b.addFibre({{95e-6, 5e-6, 20e-6}, {5e-6, 5e-6, 20e-6}}, 2e-6, 0, {1e-13, 1e-13}, {1e-25, 1e-25});
  ContactList c;
  auto add = [&](std::size_t x, std::size_t y) {
    c.body_a.push_back(static_cast<std::int32_t>(x));
    c.body_b.push_back(static_cast<std::int32_t>(y));
    c.point.push_back({});
    c.normal_force.push_back({});
    c.tangential_force.push_back({});
  };
  for (std::size_t i = 0; i + 1 < 5; ++i)
    add(i, i + 1);
  add(6, 0);  // the fibre's second node (x = 5 um) on the first sphere
  const std::array<bool, 3> per{true, true, false};
  const std::array<double, 3> lo{0, 0, 0}, hi{100e-6, 10e-6, 0};
  // Whole bed: 5 contacts, 6 particles.
  EXPECT_DOUBLE_EQ(coordinationNumber(b, c).coordination_number, 10.0 / 6.0);
  // Box x in [35, 55) um: spheres at 40 and 50 um, 2 contacts each.
  BoxUm mid{{35, 0, 0}, {55, 10, 100}};
  auto z = coordinationNumberInBox(b, c, mid, per, lo, hi);
  EXPECT_EQ(z.particles, 2u);
  EXPECT_EQ(z.contacts, 3u);  // 30-40, 40-50, 50-60
  EXPECT_DOUBLE_EQ(z.coordination_number, 2.0);
  // Box x in [0, 25) um: the sphere at 20 um (2 contacts) and the fibre (centre x = 0 by
  // the minimum image, wrapped to 0; 1 contact).
  BoxUm left{{0, 0, 0}, {25, 10, 100}};
  z = coordinationNumberInBox(b, c, left, per, lo, hi);
  EXPECT_EQ(z.particles, 2u);
  EXPECT_DOUBLE_EQ(z.coordination_number, 3.0 / 2.0);
  // Without periodicity the fibre's centre is at x = 50 um, out of that box.
  z = coordinationNumberInBox(b, c, left, {false, false, false}, lo, hi);
  EXPECT_EQ(z.particles, 1u);
  EXPECT_DOUBLE_EQ(z.coordination_number, 2.0);
  // A box over everything gives the whole bed's 2 C / N.
  BoxUm all{{-1000, -1000, -1000}, {1000, 1000, 1000}};
  EXPECT_DOUBLE_EQ(coordinationNumberInBox(b, c, all, per, lo, hi).coordination_number, 10.0 / 6.0);
}

TEST(VdbAnalysis, PeriodicSphereIsCountedOnce) {
  BodyStore b;
  b.addSphere({10e-6, 1e-6, 50e-6}, 8e-6, 0, 1000);  // crosses y = 0
  PeriodicFrame frame;
  frame.periodic = {false, true, false};
  frame.hi = {0, 100e-6, 0};
  MaterialTable mats;
  BoxUm box{{0, 0, 0}, {100, 100, 100}};
  const auto e = packingDensityExact(particleSolids(b, mats, frame), frame, box);
  EXPECT_NEAR(e.solid_volume_um3 / (4.0 / 3.0 * kPi * 512.0), 1.0, 1e-9);
  const auto vb = voxelise(solidPrimitives(b, frame), VoxelOptions{});
  const auto por = porosityFields(*vb.fraction, 1.5, box, 10);
  EXPECT_NEAR(por.solid_volume_um3 / (4.0 / 3.0 * kPi * 512.0), 1.0, 0.005);
}

TEST(VdbAnalysis, FindsTheCavityOfMissingSpheres) {
  // Simple cubic lattice of touching spheres r = 10 um: its widest gap admits a sphere of
  // radius (sqrt 3 - 1) r = 7.3 um, so no void of radius 9 um exists. Taking out the
  // 2 x 2 x 2 spheres around the centre leaves one cavity there.
  const double r = 10.0;
  auto lattice = [&](bool hole) {
    std::vector<SolidPrimitive> s;
    for (int i = 0; i < 8; ++i)
      for (int j = 0; j < 8; ++j)
        for (int k = 0; k < 8; ++k) {
          if (hole && i >= 3 && i <= 4 && j >= 3 && j <= 4 && k >= 3 && k <= 4) continue;
          const std::array<double, 3> c{(2 * i + 1) * r, (2 * j + 1) * r, (2 * k + 1) * r};
          s.push_back({c, c, r, 0});
        }
    return s;
  };
  VoxelOptions vo;
  vo.voxel_um = 1.0;
  vo.exterior_band_um = 10.0;
  vo.fraction = false;
  const BoxUm box{{4, 4, 4}, {156, 156, 156}};
  EXPECT_TRUE(findVoids(*voxelise(lattice(false), vo).sdf, 1.0, box, 9.0, 0.0).empty());
  const auto voids = findVoids(*voxelise(lattice(true), vo).sdf, 1.0, box, 9.0, 0.0);
  ASSERT_EQ(voids.size(), 1u);
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(voids[0].centroid[k], 80.0, 0.5);
  EXPECT_FALSE(voids[0].touches_top);
  // The cavity is bounded by the removed block (a 40 um cube less the corners of the
  // remaining spheres): its volume lies between that of the inscribed region and the cube.
  EXPECT_GT(voids[0].volume_um3, 0.4 * 40.0 * 40.0 * 40.0);
  EXPECT_LT(voids[0].volume_um3, 40.0 * 40.0 * 40.0 * 1.2);
}

TEST(VdbAnalysis, FibreOrientationOfKnownFibres) {
  BodyStore b;
  b.addFibre({{0, 10e-6, 10e-6}, {50e-6, 10e-6, 10e-6}, {100e-6, 10e-6, 10e-6}}, 4e-6, 0,
             {1e-13, 1e-13, 1e-13}, {1e-25, 1e-25, 1e-25});
  b.addFibre({{0, 40e-6, 10e-6}, {50e-6, 90e-6, 10e-6}}, 4e-6, 0, {1e-13, 1e-13}, {1e-25, 1e-25});
  const auto o = fibreOrientation(b, PeriodicFrame{}, BoxUm{{-1e3, -1e3, -1e3}, {1e3, 1e3, 1e3}});
  ASSERT_EQ(o.fibres, 2u);
  EXPECT_NEAR(o.angle_to_x_deg[0], 0.0, 1e-9);
  EXPECT_NEAR(o.angle_to_x_deg[1], 45.0, 1e-9);
  // Length-weighted: 100 um along x, 70.7 um at 45 degrees in x-y.
  const double l2 = 50.0 * std::sqrt(2.0);
  EXPECT_NEAR(o.tensor[0], (100.0 + 0.5 * l2) / (100.0 + l2), 1e-9);
  EXPECT_NEAR(o.tensor[4], 0.5 * l2 / (100.0 + l2), 1e-9);
  EXPECT_NEAR(o.tensor[1], 0.5 * l2 / (100.0 + l2), 1e-9);
  EXPECT_NEAR(o.tensor[8], 0.0, 1e-12);
}

}  // namespace
}  // namespace powderbed::vdb

namespace powderbed::vdb {

// Contacts of particles that came without a contact list (a list from another code): a
// simple cubic lattice of 50 um spheres at 49.5 um, 6 x 6 in a periodic box of 6 spacings
// and 4 layers high. Each sphere touches its 4 neighbours in its layer through the
// periodic faces and the 1 or 2 above and below: C = 2 x 36 x 4 + 36 x 3 = 396 contacts,
// Z = 2 C / N = 5.5 (without the periodic images: 348 and 4.83). At 50.4 um the spheres
// stand 0.4 um apart: no contacts, unless the gap allowed is 0.5 um.
namespace {

BodyStore cubicLattice(double a, double r) {
  BodyStore b;
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 6; ++j)
      for (int i = 0; i < 6; ++i)
        b.addSphere({(i + 0.5) * a, (j + 0.5) * a, r + k * a}, r, 0, 1000);
  return b;
}

// A particle list through load_particles, kept in a box from 0 to `side` in x and y
// (periodic) and to `height` in z (um), then bed_analyser up to `top` (um) with the real
// binary: the analyser's metrics.
YAML::Node analyseList(const powderbed::testing::TempDir& tmp, const std::string& list, double side,
                       double height, double top, double voxel) {
  const auto um = [](double v) { return std::to_string(v) + " um"; };
  const std::string pipeline = tmp.write("p.yaml", R"(
nodes:
  bed:
    module: load_particles
    params:
      file: ')" + list + R"('
      box_min: [0 um, 0 um, 0 um]
      box_max: [)" + um(side) + ", " + um(side) + ", " +
                                                       um(height) + R"(]
      periodic_x: true
      periodic_y: true
  analyse:
    module: bed_analyser
    inputs: {bed: bed.particles}
    params: {top: )" + um(top) + ", voxel_size: " + um(voxel) +
                                                       R"(, voids: false}
)");
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  const std::string out = (tmp.path() / "run").string();
  EXPECT_EQ(std::system((bin + " run " + pipeline + " --out " + out + " --log-level warn").c_str()),
            0);
  return YAML::LoadFile(out + "/metrics.json")["metrics"]["analyse"];
}

PeriodicFrame latticeFrame(double a, bool periodic) {
  PeriodicFrame f;
  f.periodic = {periodic, periodic, false};
  f.lo = {0, 0, 0};
  f.hi = {6 * a, 6 * a, 1e-3};
  return f;
}

}  // namespace

TEST(OverlapContacts, APeriodicCubicLatticeHasItsCoordinationNumber) {
  const double r = 25e-6, a = 49.5e-6;
  const BodyStore b = cubicLattice(a, r);
  const ContactList c = contactsByOverlap(b, latticeFrame(a, true), 0.0);
  EXPECT_EQ(c.size(), 396u);
  const auto z = coordinationNumber(b, c);
  EXPECT_EQ(z.particles, 144u);
  EXPECT_DOUBLE_EQ(z.coordination_number, 5.5);
  // Every contact point lies midway across the overlap: 0.25 um inside each sphere.
  for (std::size_t k = 0; k < c.size(); ++k) {
    const auto A = static_cast<std::size_t>(c.body_a[k]), B = static_cast<std::size_t>(c.body_b[k]);
    for (std::size_t s : {A, B}) {
      double d2 = 0.0;
      const double p[3] = {b.px[s], b.py[s], b.pz[s]};
      for (int q = 0; q < 3; ++q) {
        double d = c.point[k][q] - p[q];
        d -= q < 2 ? 6 * a * std::nearbyint(d / (6 * a)) : 0.0;  // nearest image
        d2 += d * d;
      }
      EXPECT_NEAR(std::sqrt(d2), r - 0.25e-6, 1e-12) << "contact " << k;
    }
  }
  EXPECT_EQ(contactsByOverlap(b, latticeFrame(a, false), 0.0).size(), 348u);
  const BodyStore apart = cubicLattice(50.4e-6, r);
  EXPECT_EQ(contactsByOverlap(apart, latticeFrame(50.4e-6, true), 0.0).size(), 0u);
  EXPECT_EQ(contactsByOverlap(apart, latticeFrame(50.4e-6, true), 0.5e-6).size(), 396u);
}

// A fibre across the periodic face x = 0 meets a sphere on the other side only through
// the image; clump members each make their own contact, as the engine lists them.
TEST(OverlapContacts, FibresAndClumpsMeetThroughPeriodicImages) {
  BodyStore b;
  const auto f = b.addFibre({{190e-6, 50e-6, 50e-6}, {230e-6, 50e-6, 50e-6}}, 4e-6, 0,
                            {1e-13, 1e-13}, {1e-25, 1e-25});
  const auto node = static_cast<std::size_t>(b.bond_a[b.fibre_first_bond[f]]);
  const auto s = b.addSphere({10e-6, 50e-6, 50e-6 + 4e-6 + 10e-6 - 0.2e-6}, 10e-6, 0, 1000);
  MassProperties mp{1e-12, {1e-22, 1e-22, 1e-22}};
  const std::vector<ClumpMember> two{{{-5e-6, 0, 0}, 6e-6}, {{5e-6, 0, 0}, 6e-6}};
  b.addClump({100e-6, 150e-6, 50e-6}, {1, 0, 0, 0}, two, mp, 0);
  b.addClump({100e-6, 150e-6 + 11.5e-6, 50e-6}, {1, 0, 0, 0}, two, mp, 0);
  PeriodicFrame frame;
  frame.periodic = {true, false, false};
  frame.lo = {0, 0, 0};
  frame.hi = {200e-6, 1e-3, 1e-3};
  const ContactList c = contactsByOverlap(b, frame, 0.0);
  ASSERT_EQ(c.size(), 3u);  // fibre-sphere, and member with member twice
  std::size_t fibre_sphere = 0;
  for (std::size_t k = 0; k < c.size(); ++k)
    fibre_sphere += (static_cast<std::size_t>(c.body_a[k]) == node &&
                     static_cast<std::size_t>(c.body_b[k]) == s) ||
                    (static_cast<std::size_t>(c.body_b[k]) == node &&
                     static_cast<std::size_t>(c.body_a[k]) == s);
  EXPECT_EQ(fibre_sphere, 1u);
  frame.periodic = {false, false, false};
  EXPECT_EQ(contactsByOverlap(b, frame, 0.0).size(), 2u);
}

// The same lattice as a particle file through load_particles, wrapped into its periodic
// box, then bed_analyser: the list's periodic box and its overlaps reach Eq. (19).
TEST(OverlapContacts, AnImportedPeriodicListHasItsCoordinationNumber) {
  powderbed::testing::TempDir tmp("imported");
  const double r = 25.0, a = 49.5;  // um
  std::string text;
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 6; ++j)
      for (int i = 0; i < 6; ++i) {
        char row[128];
        std::snprintf(row, sizeof row, "%.17g %.17g %.17g %.17g\n", (i + 0.5) * a * 1e-6,
                      (j + 0.5) * a * 1e-6, (r + k * a) * 1e-6, r * 1e-6);
        text += row;
      }
  const auto m = analyseList(tmp, tmp.write("lattice.txt", text), 6 * a, 1000.0, 200.0, 3.0);
  EXPECT_DOUBLE_EQ(m["coordination_number_bed"]["value"].as<double>(), 5.5);
  EXPECT_DOUBLE_EQ(m["coordination_number"]["value"].as<double>(), 5.5);
  EXPECT_DOUBLE_EQ(m["particles_in_box"]["value"].as<double>(), 144.0);
}

// The settled 16,000-sphere bed of the engine benchmark (periodic in x and y over 1.2 mm)
// read as a list, against LIGGGHTS 3.8's count of its pair contacts in the same file
// (compute contact/atom after run 0; validation/liggghts/contacts_bed16k/run.sh, stored
// in tests/data): the same contacts, so the same Eq. (19), to the last bit.
TEST(OverlapContacts, ASettledBedHasTheContactsLiggghtsCounts) {
  const std::string src = POWDERBED_SOURCE_DIR;
  std::ifstream ref(src + "/tests/data/bed16k_liggghts_contacts.csv");
  ASSERT_TRUE(ref);
  double atoms = 0, sum = 0;
  for (std::string line; std::getline(ref, line);) {
    if (line.rfind("atoms,", 0) == 0) atoms = std::stod(line.substr(6));
    if (line.rfind("contact_sum,", 0) == 0) sum = std::stod(line.substr(12));
  }
  ASSERT_EQ(atoms, 16000.0);
  powderbed::testing::TempDir tmp("bed16k_contacts");
  const auto m = analyseList(tmp, src + "/../shared/data/bed16k.xyz", 1200.0, 3600.0, 400.0, 6.0);
  EXPECT_DOUBLE_EQ(m["coordination_number_bed"]["value"].as<double>(), sum / atoms);
}

}  // namespace powderbed::vdb
