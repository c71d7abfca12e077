// A sweep's cases with their problems collected rather than thrown, so that `validate`
// and `run` can check the cases that did expand as well (cli.cpp). Internal to the
// framework; expandSweep (pipeline.hpp) is the throwing form.
#pragma once

#include <vector>

#include "powderbed/pipeline.hpp"

namespace powderbed {

/// The cases of `spec`'s sweep whose overrides all apply and that parse; the problems of
/// the others go to `errors`, each once. Throws ConfigError only for the sweep's shape
/// (a grid over 10,000 cases, zip lists of different lengths).
std::vector<SweepCase> expandSweepCases(const PipelineSpec& spec, std::vector<Diagnostic>& errors);

}  // namespace powderbed
