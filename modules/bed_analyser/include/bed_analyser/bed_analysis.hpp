// What users judge a bed by (spec Section 3.3): packing density (Eq. 17), height profile
// and roughness from rays cast onto the level set (Eq. 18), coordination number
// (Eq. 19), porosity fields, voids, and fibre orientation. Lengths in micrometres
// unless a name says otherwise.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "bed_analyser/voxel_bed.hpp"
#include "powderbed/materials.hpp"
#include "powderbed/products.hpp"

namespace powderbed::vdb {

/// Axis-aligned analysis box, micrometres.
struct BoxUm {
  std::array<double, 3> lo{}, hi{};
  double volume() const { return (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]); }
};

/// A particle as Eq. (19) and Eq. (17) count it: a sphere, a clump, or a whole fibre.
struct ParticleSolid {
  std::vector<SolidPrimitive> prims;  // um, one consistent periodic image
  double volume_um3 = 0.0;            // exact: sphere, clump mass / density, fibre capsules
  bool sphere = false;
};
std::vector<ParticleSolid> particleSolids(const BodyStore& bodies, const MaterialTable& materials,
                                          const PeriodicFrame& frame);

/// Eq. (17) from particle volumes: spheres clipped to the box exactly, other particles
/// entirely inside (outside) counted whole (not at all), and those cut by a face split by
/// a quadrature of their union on a 64-point-per-axis lattice. Periodic images included.
struct PackingExact {
  double solid_volume_um3 = 0.0;
  double packing_density = 0.0;
  std::size_t particles_cut = 0;  // particles cut by a face of the box
};
PackingExact packingDensityExact(const std::vector<ParticleSolid>& particles,
                                 const PeriodicFrame& frame, const BoxUm& box);

/// Solid fraction summed over the box (voxels cut by a face weighted by their overlap),
/// the z profile of the porosity per voxel layer, and a coarse porosity grid whose voxel
/// is `window` fine voxels (1 - mean solid fraction over the window, clipped to the box).
struct PorosityResult {
  double solid_volume_um3 = 0.0;
  double packing_density = 0.0;
  std::vector<double> z_um, porosity_z;  // profile: voxel-layer centres and porosity
  // Along x: the fine voxel columns' lower edges clipped to the box (x_lo_um[a], the box's
  // upper edge last, one more entry) and the solid volume of each column.
  std::vector<double> x_lo_um, solid_x_um3;
  openvdb::FloatGrid::Ptr porosity;      // coarse grid, active over the box
  double window_um = 0.0;
};
PorosityResult porosityFields(const openvdb::FloatGrid& fraction, double voxel_um, const BoxUm& box,
                              int window);

/// The packing density along x (Eq. 17 over the box's y-z section) in windows of about
/// `window_um` (the box's length cut into equal windows of whole voxel columns), from
/// porosityFields' columns: a bed that thins out or has a gap inside the box shows here
/// before it shows in the box's one number.
/// `thin` is the thinnest window where it holds under half the median window (with 3
/// windows or more; the median by powderbed::quantile), else -1: where the bed thins out
/// or breaks, or a fixed dose ran out, inside the box.
struct PackingProfile {
  std::vector<double> x0_um, x1_um, packing;
  double min = 0.0, max = 0.0, cv = 0.0;  // cv: standard deviation / mean over the windows
  double median = 0.0;
  int thin = -1;
};
PackingProfile packingProfileX(const PorosityResult& por, const BoxUm& box, double window_um);

/// Heights of the top surface from rays cast straight down onto the level set (OpenVDB's
/// LevelSetRayIntersector), on a regular grid over the box's x-y range; a ray that meets
/// no particle above `floor_um` reads floor_um (the substrate shows through).
struct HeightMap {
  double x0 = 0, y0 = 0;  // centre of the first sample, um
  double dx = 0, dy = 0;  // sample spacing, um (the requested spacing, fitted to the box)
  int nx = 0, ny = 0;
  std::vector<double> z;  // z[j * nx + i], um
  double at(int i, int j) const { return z[static_cast<std::size_t>(j) * nx + i]; }
};
HeightMap rayCastHeightMap(const openvdb::FloatGrid& sdf, const BoxUm& box, double spacing_um,
                           double floor_um);

/// The spec's profile along x: at each x the highest hit among the rows with y in [y0, y1].
std::vector<double> slabProfile(const HeightMap& map, double y0_um, double y1_um);

/// Eq. (18): sqrt(sum (h_i - h_a)^2 / (N - 1)).
double roughness(const std::vector<double>& h);
/// Areal parameters (ISO 25178): Sa = mean |z - mean|, Sq = sqrt(mean (z - mean)^2).
std::array<double, 2> arealRoughness(const std::vector<double>& z);

/// Eq. (19): Z = sum of contact numbers / particles. A clump is one particle whose contact
/// number is the sum over its members; the nodes of a fibre are one particle and contacts
/// between nodes (or segments) of the same fibre are not counted. Removed bodies are not
/// particles.
struct Coordination {
  double coordination_number = 0.0;
  std::size_t contacts = 0;   // counted contacts (each once)
  std::size_t particles = 0;  // N
};
Coordination coordinationNumber(const BodyStore& bodies, const ContactList& contacts);
/// Eq. (19) over the particles whose centre lies in `box` (um): Z = (their contacts, each
/// counted for each end in the box) / (their number); over the whole bed this is 2 C / N.
/// A clump's centre is its body's, a fibre's the mean of its nodes taken by the minimum
/// image along the periodic axes of the domain [domain_lo, domain_hi) (m).
Coordination coordinationNumberInBox(const BodyStore& bodies, const ContactList& contacts,
                                     const BoxUm& box, const std::array<bool, 3>& periodic,
                                     const std::array<double, 3>& domain_lo,
                                     const std::array<double, 3>& domain_hi);

/// Voids: empty regions a sphere of radius r_void can occupy (the morphological opening
/// of the pore space), connected through faces, inside the box. Found on the level set
/// `sdf` built with an exterior band of at least r_void; the plane z = floor_um (the
/// substrate) counts as solid. Bounding boxes are clipped to the box.
struct Void {
  double volume_um3 = 0.0;
  std::array<double, 3> centroid{}, lo{}, hi{};  // um
  bool touches_top = false, touches_bottom = false;
};
std::vector<Void> findVoids(const openvdb::FloatGrid& sdf, double voxel_um, const BoxUm& box,
                            double r_void_um, double min_volume_um3, double floor_um = -1e300);

/// Fibre orientation: the second-order tensor A = sum l u u^T / sum l over the bonds of
/// fibres whose mid node lies in the box, and the tip-to-tip angles to the spreading
/// direction x (0 = along x, 90 = across), in degrees.
struct FibreOrientation {
  std::array<double, 9> tensor{};  // row-major
  std::vector<double> angle_to_x_deg;
  std::size_t fibres = 0;
};
FibreOrientation fibreOrientation(const BodyStore& bodies, const PeriodicFrame& frame,
                                  const BoxUm& box);

}  // namespace powderbed::vdb
