// The `bed_analyser` module. The grids it hands on are in bed_analyser/bed_grids.hpp.
#pragma once

#include "powderbed/module.hpp"

namespace powderbed {

void registerBedAnalyserModule(ModuleRegistry& registry);

}  // namespace powderbed
