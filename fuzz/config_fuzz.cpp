// libFuzzer target: the pipeline-file reader (YAML, structure, variables, sweeps) and the
// expression evaluator on arbitrary bytes. Anything but a clean ConfigError /
// ExpressionError / std::exception is a bug: a crash, a hang, a sanitizer report.
// Build and run: fuzz/run.sh config [SECONDS]
#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>

#include "powderbed/config_tree.hpp"
#include "powderbed/expression.hpp"
#include "powderbed/pipeline.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  // The first line alone as an expression, with two variables in scope.
  try {
    powderbed::VariableScope vars;
    vars["H"] = powderbed::evaluateExpression("150 um");
    vars["v"] = powderbed::evaluateExpression("0.1 m/s");
    (void)powderbed::evaluateExpression(text.substr(0, text.find('\n')), vars);
  } catch (const std::exception&) {
  }
  try {
    const powderbed::ConfigNode root = powderbed::parseConfigText(text, "fuzz.yaml");
    const powderbed::PipelineSpec spec = powderbed::parsePipeline(root, "fuzz.yaml");
    (void)powderbed::expandSweep(spec);
    (void)powderbed::emitYaml(root);
  } catch (const std::exception&) {
  }
  return 0;
}
