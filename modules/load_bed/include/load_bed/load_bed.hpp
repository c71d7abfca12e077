// The `load_bed` module (load_bed_module.cpp): restarts, analysis of old runs.
#pragma once

#include "powderbed/module.hpp"

namespace powderbed {

void registerLoadBedModule(ModuleRegistry& registry);

}  // namespace powderbed
