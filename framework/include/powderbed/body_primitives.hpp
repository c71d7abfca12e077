// Bodies as the convex pieces of their contact surface: spheres (a == b) and capsules
// (the points within r of the segment a-b), for the code outside the engine that tests
// bodies for overlap (placement by the generator), finds their surface (the AoR module)
// or voxelises them (the bed analyser).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "powderbed/bodies.hpp"

namespace powderbed {

/// A sphere (a == b) or a capsule (segment a-b of radius r), relative to the body's
/// reference point when it belongs to an item, in world coordinates for obstacles.
/// `body`: the index of the body it belongs to (a fibre bond's first node), -1 for none.
struct Primitive {
  std::array<double, 3> a{}, b{};
  double r = 0.0;
  std::int32_t body = -1;
};

/// Signed gap between two primitives (negative: overlap) and the unit normal from q to p
/// at the closest points.
double primitiveGap(const Primitive& p, const Primitive& q, std::array<double, 3>* normal);

/// The periodic axes of a bed, with their [lo, hi] in metres (none: not periodic).
struct PeriodicFrame {
  std::array<bool, 3> periodic{};
  std::array<double, 3> lo{}, hi{};  // m
};

/// The primitives of one particle (a sphere, a clump, or a whole fibre) in one periodic
/// image. `fibre` is the fibre index or -1; `body` its (first) body.
struct ParticlePrimitives {
  std::vector<Primitive> prims;
  std::int32_t body = -1, fibre = -1;
};

/// Every particle of the bodies not removed, as its contact primitives: a sphere, the
/// clump's members at their world positions, one capsule per fibre bond (the fibre's
/// radius). On the frame's periodic axes a fibre's nodes are chained at the minimum
/// image from the previous one (a fibre across a face stays one piece), and every
/// particle is wrapped into [lo, hi) by its reference point (a fibre by its first node),
/// its pieces kept together. Coordinates and radii are multiplied by `scale` (1e6:
/// micrometres, as the analyser's grids are). Bodies first, in index order (a fibre of
/// one node among them, a sphere), then the fibres in order.
///
/// The one place that turns bodies into spheres and capsules outside the engine: the
/// generator's placement, the AoR module's pile surface and the analyser's voxeliser
/// use it. (The engine keeps its own element arrays: structure-of-arrays, re-sorted in
/// cell order with their neighbour lists, which a list of structs cannot be.)
std::vector<ParticlePrimitives> particlePrimitives(const BodyStore& bodies,
                                                   const PeriodicFrame& frame = {},
                                                   double scale = 1.0);

/// The same primitives appended to one list, metres, no periodic frame; `owner` gets
/// each one's body (the first node for a bond), as Primitive::body.
void storePrimitives(const BodyStore& bodies, std::vector<Primitive>& prims,
                     std::vector<std::int32_t>& owner);

}  // namespace powderbed
