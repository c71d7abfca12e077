// `packing_density`: Eq. (17) of the spec, phi = V_p / (L W H), with every sphere's
// volume clipped exactly to the analysis box. Spheres only: clumps (overlapping
// members) and fibres need the voxel analyser.
#pragma once

#include <array>

#include "powderbed/bodies.hpp"
#include "powderbed/geometry.hpp"
#include "powderbed/module.hpp"

namespace powderbed {

struct PackingResult {
  double solid_volume = 0.0;  // m^3 inside the box
  double packing_density = 0.0;
  std::size_t bodies_touching = 0;
};

/// Periodic axes of the bodies' domain: along each, the bodies repeat every
/// period[k] = hi - lo (a bed's domain_min / domain_max).
struct Periodicity {
  std::array<bool, 3> periodic{};
  std::array<double, 3> period{};
};

/// Exact solid volume of the spheres inside `box`, every periodic image counted (a sphere
/// cut by a periodic boundary has its other part on the far side). Throws if a body is
/// not a sphere.
PackingResult spherePackingDensity(const BodyStore& bodies, const Box& box,
                                   const Periodicity& periodicity = {});

void registerPackingDensityModule(ModuleRegistry& registry);

}  // namespace powderbed
