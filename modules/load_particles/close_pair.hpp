// The first pair of particles in a list whose centres lie closer than the smaller of
// their radii: the pair overlaps by more than the larger radius, and no contact law starts
// from that (a duplicated row, a diameter read as a radius). Periodic axes measure the
// nearest image. Internal to the load_particles module.
#pragma once

#include <array>
#include <cstddef>
#include <optional>

#include "powderbed/bodies.hpp"

namespace powderbed {

struct ClosePair {
  std::size_t first = 0, second = 0;  // body indices, first < second
  double distance = 0.0;              // m, between the centres (nearest image)
};

/// Among the spheres of `b` (centres px, py, pz and radii, m; `periodic` axes wrap over
/// [lo, hi)), the pair closer than the smaller radius whose later index is smallest (then
/// the smallest earlier index): the list's first offending row, whatever the grid's order.
std::optional<ClosePair> findClosePair(const BodyStore& b, const std::array<bool, 3>& periodic,
                                       const std::array<double, 3>& lo,
                                       const std::array<double, 3>& hi);

}  // namespace powderbed
