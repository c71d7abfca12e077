// Pipeline files: nodes (named module instances with their parameters), edges between
// ports, the `repeat` construct for layer-by-layer work, and the `sweep` section.
//
//   pipeline: {name: quickstart, seed: 1}
//   variables: {layer_thickness: 150 um}
//   materials: {powder: {preset: PA12, friction: 0.4}}
//   nodes:
//     gen:   {module: lattice, params: {radius: 25 um}}
//     layers:
//       repeat: 3                      # a sub-graph run 3 times
//       variables: {z0: index * layer_thickness}
//       inputs: {bed: gen.particles}   # iteration 0 gets this ...
//       nodes:
//         add: {module: lattice, inputs: {base: layers.bed}, params: {origin: [0 m, 0 m, z0]}}
//       outputs: {bed: add.particles}  # ... iteration k+1 gets iteration k's `bed`
//     stats: {module: packing_density, inputs: {particles: layers.bed}}
//   sweep:
//     mode: grid                       # or zip
//     parameters: {gen.radius: [20 um, 25 um]}
//   # or, instead of a sweep, a calibrate section (calibration.hpp)
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "powderbed/calibration.hpp"
#include "powderbed/config_tree.hpp"
#include "powderbed/expression.hpp"
#include "powderbed/materials.hpp"
#include "powderbed/module.hpp"

namespace powderbed {

/// A reference to a port: "node.port" (or "node", meaning the port of the same name).
struct PortRef {
  std::string node, port;
  SourceMark mark;
};

struct NodeSpec {
  std::string name;
  SourceMark mark;
  // Module node.
  std::string module;
  SourceMark module_mark;
  ConfigNode params;  // a map or null
  // Input port -> source, in file order.
  std::vector<std::pair<std::string, PortRef>> inputs;
  // Repeat node.
  bool is_repeat = false;
  ConfigNode count;  // an integer expression
  std::vector<ConfigNode::Entry> variables;
  std::vector<NodeSpec> children;
  std::vector<std::pair<std::string, PortRef>> outputs;
};

struct SweepAxis {
  std::string key;
  SourceMark mark;
  std::vector<ConfigNode> values;
};

struct SweepSpec {
  bool grid = true;  // false: zip the lists element by element
  std::vector<SweepAxis> axes;
  SourceMark mark;
};

struct PipelineSpec {
  std::string file;
  std::string name;
  std::string description;
  std::uint64_t seed = 1;
  ConfigNode root;  // the whole file after overrides
  ConfigNode materials;
  std::vector<ConfigNode::Entry> variables;
  std::vector<NodeSpec> nodes;
  std::optional<SweepSpec> sweep;
  std::optional<CalibrationSpec> calibrate;
};

/// Replaces `materials: {include: FILE, ...}` (FILE, or a list of files, relative to the
/// file that names it) by the materials of those files' own `materials:` sections, the
/// section's other entries after them and replacing any of the same name. Throws
/// ConfigError naming the file and line. A file without includes is left as it is.
void expandMaterialIncludes(ConfigNode& root);

/// Reads the structure of a pipeline (sections, nodes, edges, repeat, sweep). Problems
/// with the structure throw ConfigError with every problem found.
PipelineSpec parsePipeline(const ConfigNode& root, const std::string& file);

/// Splits "node.key=value" (value is YAML) into key and value node. Throws ConfigError.
std::pair<std::string, ConfigNode> parseAssignment(const std::string& assignment,
                                                   const std::string& source);
/// Sets `key` in the file tree: "node.param" (any depth of repeat), "node.repeat" (a
/// repeat's count), "pipeline.seed", or a bare name for a declared variable.
void applyOverride(ConfigNode& root, const std::string& key, ConfigNode value,
                   const SourceMark& mark);

/// One case of a sweep: its folder name, the values it sets, and its pipeline.
struct SweepCase {
  std::string name;
  std::vector<std::pair<std::string, std::string>> values;  // key, value as written
  PipelineSpec spec;
};
/// Expands the sweep section (grid or zip) into cases; a pipeline without a sweep
/// gives no cases. Throws ConfigError.
std::vector<SweepCase> expandSweep(const PipelineSpec& spec);

/// The materials of the pipeline: Table 1 presets plus the `materials` section.
MaterialTable buildMaterials(const PipelineSpec& spec, std::vector<Diagnostic>& errors);
/// The pipeline `variables`, evaluated in order.
VariableScope pipelineVariables(const PipelineSpec& spec, std::vector<Diagnostic>& errors);
/// The scope of iteration `index` of a repeat node: outer scope plus `index`, `count`
/// and the repeat's variables.
VariableScope repeatScope(const NodeSpec& repeat, long long index, long long count,
                          const VariableScope& outer, std::vector<Diagnostic>& errors);
/// The repeat count, or -1 with a diagnostic.
long long repeatCount(const NodeSpec& repeat, const VariableScope& outer,
                      std::vector<Diagnostic>& errors);

/// Checks everything that can be checked before running: modules exist, parameters
/// are valid for every repeat iteration, ports exist and their types match, required
/// inputs are connected, no cycles. Returns every problem found (empty if valid).
std::vector<Diagnostic> validatePipeline(const PipelineSpec& spec, const ModuleRegistry& registry);

/// Indices of `nodes` in an order where every node comes after the nodes it reads
/// from (declaration order among independent ones). Cycles are reported in `errors`.
std::vector<std::size_t> topologicalOrder(const std::vector<NodeSpec>& nodes,
                                          const std::string& enclosing_repeat,
                                          std::vector<Diagnostic>& errors);

/// The pipeline with every parameter present: user values as written, defaults filled.
ConfigNode resolvedConfig(const PipelineSpec& spec, const ModuleRegistry& registry);

}  // namespace powderbed
