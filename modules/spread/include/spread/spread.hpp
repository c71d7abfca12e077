// The spreading process (spec Section 3.2, Figure 6): a pile settles on the substrate,
// a counter-rotating roller (or a blade) drives across it at a gap above the substrate,
// the spread layer settles. Layer by layer through the framework's `repeat`.
#pragma once

#include "powderbed/module.hpp"

namespace powderbed {

void registerSpreadModule(ModuleRegistry& registry);

}  // namespace powderbed
