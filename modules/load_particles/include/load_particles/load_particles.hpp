// The `load_particles` module (load_particles_module.cpp): particle lists from elsewhere
// (particle_io) onto the graph.
#pragma once

#include "powderbed/module.hpp"

namespace powderbed {

void registerLoadParticlesModule(ModuleRegistry& registry);

}  // namespace powderbed
