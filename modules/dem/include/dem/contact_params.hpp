// The contact-model parameters of the engine (cohesion, Eq. 6; the fibre bonds' damping,
// Eq. 12), declared once for every module that runs the engine (dem, spread, aor).
#pragma once

#include "dem/engine.hpp"
#include "powderbed/param_table.hpp"

namespace powderbed::dem {

/// cohesion and bond_damping, read into the engine's settings.
ParamTable<EngineSettings> contactTable();

}  // namespace powderbed::dem
