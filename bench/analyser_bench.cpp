// Voxel bed analyser speed: about 7,000 particles (spheres 6-17 um and three-sphere
// clumps one per 36 um cell, three-segment fibres in lanes above them; no overlaps) in
// 1.98 x 0.65 x 0.3 mm, periodic in y, analysed over a 1800 x 650 x 300 um box at the
// default 1.5 um voxel: voxelisation (level set + solid fraction), exact and voxel packing
// density, 1 um rays, and the void search. Prints seconds per phase for 1 and 2 TBB
// threads, and the packing densities (the same for both).
#include <tbb/global_control.h>

#include <chrono>
#include <cstdio>
#include <random>

#include "bed_analyser/bed_analysis.hpp"
#include "bed_analyser/voxel_bed.hpp"
#include "powderbed/mass_properties.hpp"

int main() {
  using namespace powderbed;
  using Clock = std::chrono::steady_clock;
  // No overlaps, so that both packing densities measure the same solid: spheres and clumps
  // one per 36 um cell (jittered inside it), fibres in lanes above them.
  BodyStore b;
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double cell = 36e-6;
  int spheres = 0, clumps = 0, fibres = 0;
  for (int k = 0; k < 6; ++k)
    for (int j = 0; j < 18; ++j)
      for (int i = 0; i < 55; ++i) {
        const std::array<double, 3> c{(i + 0.5) * cell, (j + 0.5) * cell, (k + 0.5) * cell};
        if ((i + j + k) % 4 != 3) {
          const double r = 6e-6 + 11e-6 * u(rng), slack = 0.5 * cell - r;
          b.addSphere({c[0] + slack * (2 * u(rng) - 1) * 0.9, c[1] + slack * (2 * u(rng) - 1) * 0.9,
                       c[2] + slack * (2 * u(rng) - 1) * 0.9},
                      r, 0, 1020);
          ++spheres;
        } else {
          // Mass and inertia as every clump gets them: Eq. (7) voxel integration.
          const double rr = 5e-6 + 3e-6 * u(rng);
          const auto mp = clumpMassProperties(
              {{{-rr, 0, 0}, rr}, {{rr, 0, 0}, rr}, {{0, rr, 0}, 0.8 * rr}}, 1020.0);
          b.addClump({c[0] + mp.centre_of_mass[0], c[1] + mp.centre_of_mass[1],
                      c[2] + mp.centre_of_mass[2]},
                     mp.orientation, mp.principal_members, {mp.mass, mp.principal_inertia}, 0);
          ++clumps;
        }
      }
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 54; ++j)
      for (int i = 0; i < 18; ++i) {
        const std::array<double, 3> a{i * 110e-6 + 2e-6, j * 12e-6 + 6e-6, 230e-6 + k * 20e-6};
        b.addFibre({a, {a[0] + 35e-6, a[1], a[2]}, {a[0] + 70e-6, a[1], a[2] + 2e-6},
                    {a[0] + 100e-6, a[1], a[2] + 2e-6}},
                   4e-6, 0, {1e-13, 1e-13, 1e-13, 1e-13}, {1e-25, 1e-25, 1e-25, 1e-25});
        ++fibres;
      }
  MaterialTable mats;
  mats.find("PA12");
  vdb::PeriodicFrame frame;
  frame.periodic = {false, true, false};
  frame.hi = {0, 0.65e-3, 0};
  const vdb::BoxUm box{{100, 0, 0}, {1900, 650, 300}};
  std::printf(
      "analyser_bench: %d spheres, %d clumps, %d fibres (%zu bodies, no overlaps); box 1800 x "
      "650 x 300 um, voxel 1.5 um\n",
      spheres, clumps, fibres, b.size());
  for (int threads : {1, 2}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    auto t0 = Clock::now();
    auto lap = [&]() {
      const auto t = Clock::now();
      const double s = std::chrono::duration<double>(t - t0).count();
      t0 = t;
      return s;
    };
    const auto particles = vdb::particleSolids(b, mats, frame);
    const auto exact = vdb::packingDensityExact(particles, frame, box);
    const double t_exact = lap();
    const auto vb = vdb::voxelise(vdb::solidPrimitives(b, frame), vdb::VoxelOptions{});
    const double t_grid = lap();
    const auto por = vdb::porosityFields(*vb.fraction, 1.5, box, 10);
    const double t_por = lap();
    const auto map = vdb::rayCastHeightMap(*vb.sdf, box, 1.0, 0.0);
    const double t_rays = lap();
    vdb::VoxelOptions vo;
    vo.voxel_um = 3.0;
    vo.exterior_band_um = 18.0;
    vo.fraction = false;
    const auto voids = vdb::findVoids(*vdb::voxelise(vdb::solidPrimitives(b, frame), vo).sdf, 3.0,
                                      box, 15.0, 0.0, 0.0);
    const double t_voids = lap();
    std::printf(
        "  threads=%d exact %.2f s, grids %.2f s (%.1f M level-set voxels), porosity %.2f s, "
        "rays %.2f s (%d x %d), voids %.2f s (%zu); packing %.5f exact / %.5f voxel\n",
        threads, t_exact, t_grid, static_cast<double>(vb.sdf->activeVoxelCount()) * 1e-6, t_por,
        t_rays, map.nx, map.ny, t_voids, voids.size(), exact.packing_density,
        por.packing_density);
  }
  return 0;
}
