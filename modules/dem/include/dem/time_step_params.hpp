// The time-step parameters (dt, dt_rule, dt_fraction, force_dt), declared once for every
// module that runs the engine.
#pragma once

#include <vector>

#include "dem/engine.hpp"
#include "powderbed/params.hpp"

namespace powderbed::dem {

std::vector<ParamSpec> timeStepParams();
/// Reads them into `s` (dt 0 for auto).
void readTimeStep(const Params& p, EngineSettings& s);

}  // namespace powderbed::dem
