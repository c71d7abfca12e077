// `lattice`: spheres on a simple cubic, body-centred cubic or face-centred cubic
// lattice. A reference packing with a known solid fraction (pi/6, pi sqrt(3)/8,
// pi/(3 sqrt(2)) for touching spheres), used to check analysers and as a substrate.
#pragma once

#include <array>
#include <random>
#include <string>

#include "powderbed/bodies.hpp"
#include "powderbed/module.hpp"

namespace powderbed {

enum class LatticeType { kSimpleCubic, kBodyCentredCubic, kFaceCentredCubic };

struct LatticeSpec {
  LatticeType type = LatticeType::kFaceCentredCubic;
  double radius = 25e-6;
  double lattice_constant = 0.0;  // 0: spheres touch
  std::array<long long, 3> cells{4, 4, 4};
  std::array<double, 3> origin{};
  /// Random displacement of every site along each axis, as a fraction of
  /// latticeJitterLimit() (0: a perfect lattice; up to 1 the spheres never overlap).
  double jitter = 0.0;
};

/// Lattice constant at which nearest neighbours touch.
double touchingLatticeConstant(LatticeType type, double radius);
/// The largest displacement along each axis that every sphere may get independently
/// without any two overlapping: min over lattice vectors s of (|s| - 2 r) / (2 |s^|_1),
/// since two spheres' relative shift along s is at most 2 A |s^|_1 for shifts within
/// [-A, A]^3. Simple cubic: half the gap between axis neighbours (5 um for 50 um spheres
/// 60 um apart).
double latticeJitterLimit(LatticeType type, double radius, double lattice_constant);
/// Solid fraction of the infinite lattice with this lattice constant.
double latticeSolidFraction(LatticeType type, double radius, double lattice_constant);
/// Appends the lattice's spheres to `bodies` with the given material and density.
void buildLattice(const LatticeSpec& spec, std::int32_t material, double density, BodyStore& bodies,
                  std::mt19937_64* rng = nullptr);

void registerLatticeModule(ModuleRegistry& registry);

}  // namespace powderbed
