// Contacts of a bed that came without a contact list (a particle list from another code,
// a CT scan, a generator's cloud): every pair of particles whose surfaces overlap or lie
// within a given gap, periodic images included, so that Eq. (19) can be taken on it.
#pragma once

#include "powderbed/body_primitives.hpp"
#include "powderbed/products.hpp"

namespace powderbed::vdb {

/// One contact per pair of contact pieces (spheres, clump members, fibre capsules) of two
/// different particles whose gap is at most `gap` (m; 0: touching or overlapping), in
/// their nearest periodic image along the frame's periodic axes, as the engine lists its
/// element pairs. Each contact names the bodies of the two pieces (a capsule: its bond's
/// first node) and the point midway across the gap; its forces are zero (none are known).
/// Removed bodies have none. A pair that meets through two images (a box under two
/// particles wide) has a contact in each.
ContactList contactsByOverlap(const BodyStore& bodies, const PeriodicFrame& frame, double gap);

}  // namespace powderbed::vdb
