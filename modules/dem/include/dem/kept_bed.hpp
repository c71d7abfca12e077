// The bed a process module passes on: the bodies of the engine's snapshot that stay.
// Removed bodies (off the substrate, off the plate) never do; a module may drop more
// (spread: the bodies beyond the substrate's ends). dem, spread and aor share it, so the
// three hand on the same product: bodies with their flags cleared, the contacts among
// them (renumbered), the walls and the time.
#pragma once

#include <cstddef>
#include <functional>

#include "powderbed/products.hpp"

namespace powderbed::dem {

/// The bodies of `snap` that are not removed and for which `stays` holds (every one when
/// `stays` is empty), flags cleared (the next node decides what is frozen), with the
/// contacts between two of them, the walls, the time and, for the keyed history of the
/// next node, the engine's state. Layer, domain and periodicity are left to the caller.
BedProduct keptBed(const BedProduct& snap,
                   const std::function<bool(const BodyStore&, std::size_t)>& stays = {});

}  // namespace powderbed::dem
