// Placing generated bodies without overlaps: random sequential addition (RSA) on a
// cell grid, and where RSA cannot reach the target solid fraction, insertion into a
// taller (looser) region followed by a stepwise vertical compression in which overlaps
// are removed by projection (rigid translations, Jacobi-averaged), until the region has
// its target height. Seeded, single-threaded, deterministic.
#pragma once

#include <array>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "powderbed/bodies.hpp"
#include "powderbed/body_primitives.hpp"

namespace powderbed {

/// A convex region: an axis-aligned box cut by optional heap slopes.
struct Region {
  std::array<double, 3> lo{}, hi{};
  // Heap: z - lo.z <= tan(angle) * min(x - lo.x, hi.x - x) when heap_angle > 0.
  double heap_angle = 0.0;
  double volume() const;
  /// Largest amount by which the sphere (c, r) sticks out, along the worst face normal
  /// (<= 0 when inside); `push` gets the outward normal of that face.
  double violation(const std::array<double, 3>& c, double r, std::array<double, 3>* push) const;
  /// The region stretched vertically by `s` about its bottom.
  Region stretched(double s) const;
};

struct PlacementItem {
  std::vector<Primitive> prims;  // relative to the reference point
  double bounding_radius = 0.0;  // about the reference point
  double volume = 0.0;           // sets the insertion order (bulkier first)
};

struct PlacementOptions {
  int attempts = 200;           // random positions tried per body before giving up
  double loosen_factor = 1.25;  // region height growth per failed RSA pass
  double max_stretch = 6.0;     // give up if RSA fails even at this height factor
  double compress_step = 0.97;  // height factor per compression step
  int relax_iterations = 400;   // projection sweeps allowed per compression step
  bool reorient = true;         // draw a new random orientation at every attempt
};

struct PlacementResult {
  std::vector<std::array<double, 3>> positions;  // per item, same order as given
  /// Rotation applied to each item's primitives (about its reference point) before it
  /// was placed, (w, x, y, z); identity unless options.reorient.
  std::vector<std::array<double, 4>> rotations;
  bool compressed = false;
  double stretch = 1.0;  // height factor at which RSA succeeded
  int compression_steps = 0;
  int relax_sweeps = 0;
};

/// Places every item inside `region` with no overlap with each other or with the
/// `obstacles` (fixed). Throws std::runtime_error with a sentence saying what could not
/// be reached. `progress(fraction)` is called now and then; it may throw to stop.
PlacementResult placeItems(const std::vector<PlacementItem>& items, const Region& region,
                           const std::vector<Primitive>& obstacles, std::mt19937_64& rng,
                           const PlacementOptions& options,
                           const std::function<void(double)>& progress);

}  // namespace powderbed
