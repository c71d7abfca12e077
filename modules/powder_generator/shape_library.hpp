// Multi-sphere shape templates for polymer particles (spec Section 2.2, Figure 2(c)).
//
// A template is a set of overlapping member spheres scaled to unit size, where size is
// the diameter of the smallest sphere enclosing all members (the spec's particle size),
// centred on that sphere. Its volume, centre of mass and principal inertia come from
// the voxel integration of Eq. 7 (clumpMassProperties, the routine the engine uses) and
// scale with the particle size d and density rho as V d^3, rho V d^3, rho I d^5.
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "powderbed/bodies.hpp"

namespace powderbed {

struct ShapeTemplate {
  std::string name;
  std::string source;                // file, or how it was built
  std::vector<ClumpMember> members;  // unit enclosing diameter, enclosing centre at 0
  double volume = 0.0;               // at unit diameter
  std::array<double, 3> centre_of_mass{};
  std::array<double, 3> principal_inertia{};  // unit diameter, unit density
  std::array<double, 4> orientation{1, 0, 0, 0};
  std::vector<ClumpMember> principal_members;  // principal frame, origin at the COM
  double min_member_radius = 0.0;              // at unit diameter
  bool isSphere() const { return members.size() == 1; }
};

/// Smallest sphere enclosing all member spheres (exact: support sets of up to four
/// members are enumerated). Returns centre and radius.
struct Ball {
  std::array<double, 3> centre{};
  double radius = 0.0;
};
Ball minimalEnclosingBall(const std::vector<ClumpMember>& members);

/// Normalises `members` (any size, any position) to unit enclosing diameter and computes
/// the mass properties on a grid of `resolution` cells along the longest edge.
ShapeTemplate makeShapeTemplate(std::string name, std::string source,
                                std::vector<ClumpMember> members, int resolution = 96);

/// The members of a template file as written: '#' comments, a header `x, y, z, r`, one
/// member per row (any consistent length unit). Errors (std::invalid_argument) name file
/// and line. What `validate` reads; loadShapeFile adds the mass properties.
std::vector<ClumpMember> readShapeMembers(const std::filesystem::path& file);
/// Reads a template file (readShapeMembers) and normalises it to unit size, with its
/// voxel mass properties (Eqs. 7-8) at `resolution`.
ShapeTemplate loadShapeFile(const std::filesystem::path& file, int resolution = 96);

/// The shipped library: the nine files in `dir`, in their numbered order.
std::vector<ShapeTemplate> loadShapeLibrary(const std::filesystem::path& dir, int resolution = 96);

/// A superquadric solid |x/a|^n + |y/b|^n + |z/c|^n <= 1 (n = 2: ellipsoid).
struct SuperquadricSpec {
  std::array<double, 3> semi_axes{1, 1, 1};
  double exponent = 2.0;
  int spheres = 8;      // members to place
  int resolution = 64;  // voxels along the longest axis for the filling
};
double superquadricVolume(const SuperquadricSpec& s);

struct SphereFillResult {
  ShapeTemplate shape;
  double solid_volume = 0.0;  // analytic, in the solid's own units
  double clump_volume = 0.0;  // union of the members after the volume match
  double volume_error = 0.0;  // (clump - solid) / solid
  double shape_error = 0.0;   // symmetric difference / solid volume
  double coverage = 0.0;      // fraction of the solid inside the members before matching
};
/// Fills the solid with spheres (greedy: at each step the inscribed sphere, centred on
/// the medial axis, that covers most of the still uncovered solid), then grows or
/// shrinks all radii by one common offset so that the union's volume equals the
/// solid's (bisection), as Schiochet Nasato and Poeschel (2020) keep the volume.
SphereFillResult sphereFill(const std::string& name, const SuperquadricSpec& spec);

}  // namespace powderbed
