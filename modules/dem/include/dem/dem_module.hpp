// The `dem` pipeline module (the engine itself is dem/engine.hpp).
#pragma once

#include "powderbed/module.hpp"

namespace powderbed {

void registerDemModule(ModuleRegistry& registry);

}  // namespace powderbed
