// The `calibrate` section of a pipeline: parameters to fit within bounds, metric targets
// (each in an experiment, a set of overrides such as a fibre fraction), replicate seeds,
// a coarse grid and a local optimiser.
//
//   calibrate:
//     method: auto                   # auto (brent for 1 parameter, bobyqa for more),
//                                    # brent, bobyqa, cobyla, or grid (the grid only)
//     parameters:
//       materials.beads.rolling_friction: [0.02, 0.4]
//       aor.lift_speed: {min: 10 mm/s, max: 50 mm/s, start: 20 mm/s}
//     targets:
//       - {metric: aor.angle_of_repose_deg, value: 27.5, tolerance: 0.5}
//       - {metric: aor.angle_of_repose_deg, value: 31, tolerance: 0.5, set: {w: 10 %}}
//     replicates: 3                  # seeds pipeline.seed, +1, +2 at every evaluation
//     grid: 4                        # points per parameter before the optimiser (0: none)
//     max_evaluations: 30
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "powderbed/config_tree.hpp"
#include "powderbed/expression.hpp"
#include "powderbed/units.hpp"

namespace powderbed {

struct CalibrationParameter {
  std::string key;  // node.param, materials.NAME.property, or a pipeline variable
  SourceMark mark;
  double min = 0.0, max = 0.0;  // SI
  std::optional<double> start;  // SI
  Dimension dim;                // of the bounds: the values are written into the file with it
};

/// A set of overrides the inner pipeline runs with for some targets (one of the spec's
/// experiments: w = 10 %, say). Targets with the same overrides share an experiment.
struct CalibrationExperiment {
  std::string name;  // "" when there is one experiment; exp1, exp2, ... otherwise
  std::vector<std::pair<std::string, ConfigNode>> set;
};

struct CalibrationTarget {
  std::string metric;  // node.metric, as in metrics.json
  SourceMark mark;
  double value = 0.0;      // in the metric's own unit (metrics.json); may use variables
  double tolerance = 0.0;  // same unit
  std::size_t experiment = 0;
};

enum class CalibrationMethod { kAuto, kBrent, kBobyqa, kCobyla, kGrid };

struct CalibrationSpec {
  CalibrationMethod method = CalibrationMethod::kAuto;
  std::vector<CalibrationParameter> parameters;
  std::vector<CalibrationTarget> targets;
  std::vector<CalibrationExperiment> experiments;
  int replicates = 3;
  int grid = 3;
  int max_evaluations = 30;
  SourceMark mark;

  /// The method that runs after the grid: kAuto resolved by the parameter count.
  CalibrationMethod localMethod() const;
};

/// Reads the `calibrate` section; its numbers may use the pipeline's variables (`scope`),
/// so that measured targets can be given with --set. Every problem found is appended to
/// `errors`.
std::optional<CalibrationSpec> parseCalibration(const ConfigNode& section,
                                                const VariableScope& scope,
                                                std::vector<Diagnostic>& errors);

/// "brent", "bobyqa", "cobyla", "grid" or "auto".
const char* calibrationMethodName(CalibrationMethod m);

/// A parameter value as config text that reads back to the same double with the
/// parameter's dimension ("0.15", "0.050000000000000003 m/s").
std::string calibrationValueText(double value_si, const Dimension& dim);

}  // namespace powderbed
