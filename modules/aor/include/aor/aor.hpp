// The angle-of-repose test (spec Section 3.1, Figure 4): powder in a cylinder standing
// on a circular plate; the cylinder is lifted slowly, the powder runs out into a pile;
// the angle is measured from the pile's surface.
#pragma once

#include <vector>

#include "powderbed/bodies.hpp"
#include "powderbed/module.hpp"

namespace powderbed {

/// The angle of a pile around the vertical axis through (cx, cy): the surface height
/// (highest contact-sphere surface) in `sectors` angular sectors and radial bins of
/// `bin` width; a straight line h = a - b r fitted in each sector over [r_lo, r_hi];
/// the angle is atan(b), averaged over the sectors, with the standard error of that
/// mean over sectors.
struct ReposeAngle {
  double angle = 0.0;           // rad
  double standard_error = 0.0;  // rad
  std::vector<double> sector_angle;
  std::vector<double> radius, height;  // the azimuthally averaged profile
};
ReposeAngle measureReposeAngle(const BodyStore& bodies, double cx, double cy, double z0,
                               double r_lo, double r_hi, double bin, int sectors);

/// The pile's angle as the aor module reports it: the pile's radius is where the
/// azimuthal mean surface (bins of `bin`) last stands above `bin`; the fit runs over
/// [fit_lo, fit_hi] of that radius in `sectors` sectors around the z axis, from z = 0.
struct PileAngle {
  ReposeAngle angle;
  double pile_radius = 0.0;
};
PileAngle measurePile(const BodyStore& bodies, double plate_radius, double bin, double fit_lo,
                      double fit_hi, int sectors);

/// How high the powder stands in a tube of radius `tube_radius` about the z axis: the
/// highest body top (centre z + radius, from z = 0) in square cells of `cell` side, over
/// the cells whose centre lies more than half a cell inside the tube's wall, averaged with
/// empty cells as 0.
double fillHeight(const BodyStore& bodies, double tube_radius, double cell);

void registerAorModule(ModuleRegistry& registry);

}  // namespace powderbed
