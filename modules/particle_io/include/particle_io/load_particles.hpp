// The `load_particles` module (load_particles_module.cpp).
#pragma once

#include "powderbed/module.hpp"

namespace powderbed {

void registerLoadParticlesModule(ModuleRegistry& registry);

}  // namespace powderbed
