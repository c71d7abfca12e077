// Bodies as the convex pieces of their contact surface: spheres (a == b) and capsules
// (the points within r of the segment a-b), for the code that tests bodies for overlap
// outside the engine (placement by the generator, the AoR module's tube fill).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "powderbed/bodies.hpp"

namespace powderbed {

/// A sphere (a == b) or a capsule (segment a-b of radius r), relative to the body's
/// reference point when it belongs to an item, in world coordinates for obstacles.
struct Primitive {
  std::array<double, 3> a{}, b{};
  double r = 0.0;
};

/// Signed gap between two primitives (negative: overlap) and the unit normal from q to p
/// at the closest points.
double primitiveGap(const Primitive& p, const Primitive& q, std::array<double, 3>* normal);

/// Every contact primitive of the bodies in a store, in world coordinates: spheres,
/// clump members, and one capsule per fibre bond. `owner` gets the body index (the
/// first node for a bond).
void storePrimitives(const BodyStore& bodies, std::vector<Primitive>& prims,
                     std::vector<std::int32_t>& owner);

}  // namespace powderbed
