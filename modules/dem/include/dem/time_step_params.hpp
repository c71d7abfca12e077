// The time-step parameters (dt, dt_rule, dt_fraction, force_dt), declared once for every
// module that runs the engine.
#pragma once

#include "dem/engine.hpp"
#include "powderbed/param_table.hpp"

namespace powderbed::dem {

/// dt (0 for auto), dt_rule, dt_fraction and force_dt, read into the engine's settings.
ParamTable<EngineSettings> timeStepTable();

}  // namespace powderbed::dem
