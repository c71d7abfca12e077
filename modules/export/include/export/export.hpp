// The `export` module: a bed and its grids in the forms downstream codes read.
// docs/bed-export.md says what each file holds, with units and axes.
#pragma once

#include <string>
#include <vector>

#include "bed_analyser/bed_grids.hpp"
#include "powderbed/module.hpp"

namespace powderbed {

namespace exporter {

/// One sphere of the particle list: clumps are their member spheres, fibres chains of
/// spheres of the fibre radius along each bond, at most `spacing` apart (ends included).
struct ListSphere {
  std::array<double, 3> p{};  // m
  double r = 0.0;             // m
  std::int64_t body_id = 0;   // id of the body (a fibre: its first node's id)
  int kind = 0;               // 0 sphere, 1 clump member, 2 fibre
  int material = 0;
  std::array<double, 3> v{};  // velocity of the body, m/s
};
/// `fibre_spacing_factor`: the chain spacing as a multiple of the fibre radius (<= 2).
std::vector<ListSphere> expandToSpheres(const BodyStore& bodies, const vdb::PeriodicFrame& frame,
                                        double fibre_spacing_factor);

/// LIGGGHTS `dump custom` text: x y z radius id type (type = material + 1), SI or um.
void writeLiggghtsDump(const std::vector<ListSphere>& s, const BedProduct& bed, double scale,
                       const std::string& path);
/// CSV with the header `x,y,z,r` (scale 1: metres; 1e6: micrometres).
void writeParticleCsv(const std::vector<ListSphere>& s, double scale, const std::string& path);
/// glTF 2.0 binary (.glb), metres: one unit icosphere (42 vertices) per kind (sphere,
/// clump member, fibre; each its own colour) and one node per sphere that places and
/// scales it, under one root node "bed". Opens in Blender, three.js and other viewers.
void writeGltf(const std::vector<ListSphere>& s, const std::string& path);
/// VTK poly data (.vtp) of the sphere centres, micrometres, with radius, body id, kind,
/// material and velocity as point data (ParaView: Glyph by radius).
void writeParticlesVtp(const std::vector<ListSphere>& s, const std::string& path);

/// A dense block of a grid: voxels [i0, i0 + n) per axis, x fastest.
struct DenseBlock {
  std::string name;
  std::array<int, 3> i0{}, n{};
  double voxel_um = 0.0;
  std::array<double, 3> i0_world{};  // centre of voxel i0, um
  std::vector<float> values;
};
/// The voxels of `grid` that overlap the box (um), as a dense block.
DenseBlock denseBlock(const openvdb::FloatGrid& grid, const vdb::BoxUm& box);

/// The grids in one .vdb file, with file-level metadata (units, layer, box).
void writeVdb(const vdb::BedGrids& g, const std::string& path);
/// The blocks as 3-D datasets [nz][ny][nx] (x fastest) in HDF5, with origin and spacing
/// attributes, plus an XDMF file (3DCoRectMesh per resolution) ParaView opens directly.
void writeHdf5WithXdmf(const std::vector<DenseBlock>& blocks, int layer, const std::string& h5_path,
                       const std::string& xdmf_path);
/// VTK image data (.vti), micrometres: the blocks (same resolution) as point-data arrays.
void writeVti(const std::vector<DenseBlock>& blocks, const std::string& path);

}  // namespace exporter

void registerExportModule(ModuleRegistry& registry);

}  // namespace powderbed
