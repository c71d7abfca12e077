// The bed on OpenVDB grids: the solid of a bed (spheres, clump members, fibre capsules)
// voxelised into a narrow-band signed-distance level set and a solid-fraction grid.
//
// Grids are in micrometres (OpenVDB's transforms reject micrometre voxels in metres):
// voxel (i, j, k) has its centre at (i, j, k) * voxel_um and covers the cube of side
// voxel_um around it (OpenVDB's cell-centred convention).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <openvdb/openvdb.h>

#include "powderbed/bodies.hpp"
#include "powderbed/body_primitives.hpp"

namespace powderbed::vdb {

/// One convex piece of the solid, micrometres: a sphere (a == b) or a capsule (the
/// points within r of the segment a-b), of body `body` (body_primitives.hpp).
using SolidPrimitive = Primitive;

/// Signed distance of p to the primitive (negative inside), micrometres.
double signedDistance(const SolidPrimitive& s, const std::array<double, 3>& p);

/// Where the solid lies: periodic axes of the bed (with their [lo, hi] in metres) get
/// image copies of primitives that cross the boundary, and centres are wrapped into
/// [lo, hi), so a bed analysed over its full periodic width is seamless.
using powderbed::ParticlePrimitives;
using powderbed::PeriodicFrame;

/// The particles of the bed in micrometres, each in one periodic image
/// (powderbed::particlePrimitives with scale 1e6).
std::vector<ParticlePrimitives> bedPrimitives(const BodyStore& bodies, const PeriodicFrame& frame);

/// The solid of every body not removed: spheres, clump members at their world positions,
/// one capsule per fibre bond (radius of the fibre), plus the periodic images of the
/// primitives that cross a periodic face. Micrometres.
std::vector<SolidPrimitive> solidPrimitives(const BodyStore& bodies, const PeriodicFrame& frame);

struct VoxelOptions {
  double voxel_um = 1.5;        // voxel edge
  int supersample = 4;          // n: cut voxels are sampled at n^3 points
  double band_voxels = 3.0;     // narrow band half-width of the level set, in voxels
  double exterior_band_um = 0;  // wider outer band (distance to the solid wanted further out)
  bool fraction = true;         // also build the solid-fraction grid
};

/// The solid on two grids. `sdf` is a level set (GRID_LEVEL_SET): active voxels within the
/// band hold the signed distance (um) to the union of primitives, inactive ones +/- the
/// background. `fraction` holds the volume fraction of each voxel inside the solid
/// (0 in the background; 1 deep inside).
struct VoxelBed {
  openvdb::FloatGrid::Ptr sdf;
  openvdb::FloatGrid::Ptr fraction;
  double voxel_um = 0.0;
};

/// Voxelises the primitives (TBB-parallel over leaf nodes; the result does not depend
/// on the thread count). Voxels deeper than half a voxel diagonal inside (outside) the
/// union are full (empty); the others are sampled at supersample^3 points.
VoxelBed voxelise(const std::vector<SolidPrimitive>& solid, const VoxelOptions& options);

/// Calls openvdb::initialize() once (idempotent, thread-safe).
void ensureOpenVdb();

}  // namespace powderbed::vdb
