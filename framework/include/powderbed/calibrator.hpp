// Running a pipeline's `calibrate` section (calibration.hpp): every evaluation runs the
// inner pipeline once per experiment and replicate seed, in <run>/eval_NNN/<case>, the
// cases side by side on threads or over MPI ranks; a coarse grid first, then Boost's
// Brent (one parameter) or NLopt's BOBYQA or COBYLA (several). Writes calibration.csv,
// metrics.json, fitted_materials.yaml and, through the run finishers, the report.
#pragma once

#include <string>
#include <vector>

#include "powderbed/mpi_sweep.hpp"
#include "powderbed/pipeline.hpp"
#include "powderbed/runner.hpp"

namespace powderbed {

/// The inner pipeline's runs of one evaluation at parameter values `x` (SI, in the order
/// of the parameters): one case per experiment and replicate, experiment by experiment
/// (the calibrator finds a case's experiment from its place), named
/// "<folder>/[<experiment>_]seed<N>". Throws ConfigError when a parameter or an
/// experiment's key does not apply to the pipeline.
std::vector<SweepCase> calibrationCases(const PipelineSpec& spec, const std::vector<double>& x,
                                        const std::string& folder);

/// Checks the calibrate section against the pipeline before anything runs: the inner
/// pipeline must be valid at both ends of every parameter's bounds and in every
/// experiment, and every target's node must be a node of the pipeline.
std::vector<Diagnostic> validateCalibration(const PipelineSpec& spec,
                                            const ModuleRegistry& registry);

/// Runs the calibration of `spec` (which has a calibrate section) into options.run_dir.
/// Every rank of an MPI launch calls it; rank 0 writes the files. Resumable: with
/// options.resume the finished evaluations' cases are read back, not run again, and the
/// search (deterministic) takes the same path.
RunResult runCalibration(const PipelineSpec& spec, const ModuleRegistry& registry,
                         const RunOptions& options, const MpiWorld& world);

}  // namespace powderbed
