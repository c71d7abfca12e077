#include <gtest/gtest.h>

#include "powderbed/pipeline.hpp"
#include "test_modules.hpp"
#include "test_util.hpp"

using namespace powderbed;

namespace {

class Graph : public ::testing::Test {
 protected:
  void SetUp() override { powderbed::testing::registerTestModules(registry); }
  std::vector<Diagnostic> check(const std::string& yaml) {
    return validatePipeline(powderbed::testing::pipelineFromText(yaml, "g.yaml"), registry);
  }
  static std::string joined(const std::vector<Diagnostic>& d) {
    std::string s;
    for (const auto& x : d)
      s += x.str() + "\n";
    return s;
  }
  ModuleRegistry registry;
};

}  // namespace

TEST_F(Graph, ValidPipelinePasses) {
  const auto d = check(R"(
nodes:
  src: {module: t_source, params: {count: 3}}
  grow: {module: t_grow, inputs: {particles: src.particles}}
  sink: {module: t_sink, inputs: {particles: grow}}
)");
  EXPECT_TRUE(d.empty()) << joined(d);
}

TEST_F(Graph, DetectsCycles) {
  const auto d = check(R"(
nodes:
  a: {module: t_grow, inputs: {particles: b.particles}}
  b: {module: t_grow, inputs: {particles: a.particles}}
)");
  ASSERT_EQ(d.size(), 1u) << joined(d);
  EXPECT_NE(d[0].message.find("cycle in the graph: a -> b -> a"), std::string::npos) << joined(d);
}

TEST_F(Graph, MissingInputUnknownModuleTypeMismatchAllAtOnce) {
  const auto d = check(R"(
nodes:
  src: {module: t_source}
  lonely: {module: t_sink}
  bogus: {module: t_nothing}
  img: {module: t_images}
  wrong: {module: t_sink, inputs: {particles: img.images}}
  bed: {module: t_bed, inputs: {bed: src.particles}}
  nosrc: {module: t_sink, inputs: {particles: ghost.particles}}
  noport: {module: t_sink, inputs: {particles: src.bed}}
  badin: {module: t_source, inputs: {extra: src.particles}}
)");
  const std::string all = joined(d);
  EXPECT_EQ(d.size(), 7u) << all;
  EXPECT_NE(all.find("g.yaml:4:3: node 'lonely', key 'particles': required input 'particles' "
                     "(particles) is not connected"),
            std::string::npos)
      << all;
  EXPECT_NE(all.find("g.yaml:5:19: node 'bogus', key 'module': unknown module 't_nothing'"),
            std::string::npos)
      << all;
  EXPECT_NE(
      all.find("type mismatch: input 'particles' takes particles, but 'img.images' gives images"),
      std::string::npos)
      << all;
  EXPECT_NE(all.find("input 'bed' takes bed, but 'src.particles' gives particles"),
            std::string::npos)
      << all;
  EXPECT_NE(all.find("no node named 'ghost'"), std::string::npos) << all;
  EXPECT_NE(all.find("node 'src' (t_source) has no output 'bed' (it has: particles)"),
            std::string::npos)
      << all;
  EXPECT_NE(all.find("module 't_source' has no input 'extra'"), std::string::npos) << all;
}

TEST_F(Graph, StructureErrorsNameTheKey) {
  try {
    powderbed::testing::pipelineFromText(R"(
pipelin: {name: x}
nodes:
  a: {module: t_source, parms: {}}
  b: {}
  c: {module: t_source, repeat: 2}
)",
                                         "s.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    const std::string all = e.what();
    EXPECT_NE(all.find("s.yaml:2:1: key 'pipelin': unknown key in the file"), std::string::npos)
        << all;
    EXPECT_NE(all.find("node 'a', key 'parms': unknown key in a module node"), std::string::npos)
        << all;
    EXPECT_NE(all.find("node 'b': missing 'module'"), std::string::npos) << all;
    EXPECT_NE(all.find("node 'c': a node has either 'module' or 'repeat'"), std::string::npos)
        << all;
  }
}

TEST_F(Graph, TopologicalOrderFollowsEdgesThenDeclaration) {
  const PipelineSpec s = powderbed::testing::pipelineFromText(R"(
nodes:
  sink: {module: t_sink, inputs: {particles: grow.particles}}
  other: {module: t_source}
  grow: {module: t_grow, inputs: {particles: src.particles}}
  src: {module: t_source}
)");
  std::vector<Diagnostic> errors;
  const auto order = topologicalOrder(s.nodes, "", errors);
  ASSERT_TRUE(errors.empty());
  std::vector<std::string> names;
  for (auto i : order)
    names.push_back(s.nodes[i].name);
  EXPECT_EQ(names, (std::vector<std::string>{"other", "src", "grow", "sink"}));
}

TEST_F(Graph, RepeatValidatesEveryIterationAndItsPorts) {
  // Iteration 2 makes z negative... which t_grow accepts; `add` becomes -1 at index 2,
  // which it does not: the error names the iteration.
  const auto d = check(R"(
nodes:
  src: {module: t_source}
  layers:
    repeat: 3
    variables: {n: -index}
    inputs: {bed: src.particles}
    nodes:
      g: {module: t_grow, inputs: {particles: layers.bed}, params: {add: n + 1}}
      h: {module: t_grow, inputs: {particles: layers.nothing}}
    outputs: {bed: g.particles, bad: src.particles}
)");
  const std::string all = joined(d);
  EXPECT_NE(all.find("key 'add': value 'n + 1' is out of range: must be >= 0 (iteration 2)"),
            std::string::npos)
      << all;
  EXPECT_NE(all.find("repeat 'layers' has no input 'nothing'"), std::string::npos) << all;
  EXPECT_NE(all.find("an output must come from a node inside the repeat"), std::string::npos)
      << all;
}

TEST_F(Graph, RepeatFeedbackTypesMustMatch) {
  const auto d = check(R"(
nodes:
  src: {module: t_source}
  layers:
    repeat: 2
    inputs: {bed: src.particles}
    nodes:
      m: {module: t_sink, inputs: {particles: layers.bed}}
    outputs: {bed: m.metrics}
)");
  EXPECT_NE(joined(d).find("output 'bed' (metrics) feeds input 'bed' (particles)"),
            std::string::npos)
      << joined(d);
}

TEST_F(Graph, SweepExpandsGridAndZip) {
  const std::string base = R"(
variables: {h: 100 um}
nodes:
  src: {module: t_source, params: {count: 2}}
  grow: {module: t_grow, inputs: {particles: src.particles}, params: {z: h}}
)";
  const PipelineSpec grid = powderbed::testing::pipelineFromText(
      base + "sweep:\n  parameters:\n    h: [100 um, 150 um, 200 um]\n    src.count: [1, 5]\n");
  const auto cases = expandSweep(grid);
  ASSERT_EQ(cases.size(), 6u);
  EXPECT_EQ(cases[0].name, "case_000");
  EXPECT_EQ(cases[1].values[0].second, "100 um");
  EXPECT_EQ(cases[1].values[1].second, "5");
  EXPECT_EQ(cases[5].values[0].second, "200 um");
  EXPECT_FALSE(cases[5].spec.sweep.has_value());
  std::vector<Diagnostic> errors;
  const VariableScope v = pipelineVariables(cases[5].spec, errors);
  EXPECT_DOUBLE_EQ(v.at("h").value, 200e-6);
  for (const auto& c : cases)
    EXPECT_TRUE(validatePipeline(c.spec, registry).empty());

  const PipelineSpec zip = powderbed::testing::pipelineFromText(
      base +
      "sweep:\n  mode: zip\n  parameters:\n    h: {values: [1, 2], unit: mm}\n"
      "    src.count: [3, 4]\n");
  const auto zc = expandSweep(zip);
  ASSERT_EQ(zc.size(), 2u);
  EXPECT_EQ(zc[1].values[0].second, "2 mm");  // as written, for summary.csv and messages
  errors.clear();
  EXPECT_DOUBLE_EQ(pipelineVariables(zc[1].spec, errors).at("h").value, 2e-3);

  const PipelineSpec bad = powderbed::testing::pipelineFromText(
      base + "sweep:\n  mode: zip\n  parameters:\n    h: [1 um, 2 um]\n    src.count: [3]\n");
  EXPECT_THROW(expandSweep(bad), ConfigError);
  const PipelineSpec unknown =
      powderbed::testing::pipelineFromText(base + "sweep:\n  parameters:\n    nobody.count: [3]\n");
  try {
    expandSweep(unknown);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("key 'nobody.count': the pipeline has no node 'nobody'"),
              std::string::npos)
        << e.what();
  }
  // An axis with no values says so (it said "got a list").
  try {
    powderbed::testing::pipelineFromText(base + "sweep:\n  parameters:\n    src.count: []\n");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(
                  "key 'src.count': expected a non-empty list of values, got an empty list"),
              std::string::npos)
        << e.what();
  }
}

TEST_F(Graph, OverridesReachNestedNodesVariablesAndCounts) {
  ConfigNode root = parseConfigText(R"(
variables: {h: 1 um}
nodes:
  src: {module: t_source}
  layers:
    repeat: 2
    inputs: {bed: src.particles}
    nodes:
      g: {module: t_grow, inputs: {particles: layers.bed}}
    outputs: {bed: g.particles}
)",
                                    "o.yaml");
  auto [k1, v1] = parseAssignment("g.add=4", "--set");
  applyOverride(root, k1, v1, {"--set", 0, 0});
  auto [k2, v2] = parseAssignment("layers.repeat=5", "--set");
  applyOverride(root, k2, v2, {"--set", 0, 0});
  auto [k3, v3] = parseAssignment("h=3 um", "--set");
  applyOverride(root, k3, v3, {"--set", 0, 0});
  const PipelineSpec s = parsePipeline(root, "o.yaml");
  EXPECT_EQ(s.nodes[1].children[0].params.find("add")->text(), "4");
  EXPECT_EQ(s.nodes[1].count.text(), "5");
  EXPECT_EQ(s.variables[0].value.text(), "3 um");
  EXPECT_THROW(applyOverride(root, "nope", ConfigNode::scalar("1"), {}), ConfigError);
  EXPECT_THROW(applyOverride(root, "layers.add", ConfigNode::scalar("1"), {}), ConfigError);
  EXPECT_THROW(parseAssignment("novalue", "--set"), ConfigError);
}

// A pipeline name names the run folder: dots and dashes as a file system allows them
// ("binary_e0.5"), but no hidden, relative or nested folder.
TEST_F(Graph, PipelineNamesMayHoldDotsAndDashesButNoPath) {
  for (const char* good : {"binary_e0.5", "roller-0.1ms", "_x", "3d_case"}) {
    const PipelineSpec s = powderbed::testing::pipelineFromText(
        std::string("pipeline: {name: '") + good + "'}\nnodes:\n  a: {module: t_source}\n",
        "n.yaml");
    EXPECT_EQ(s.name, good);
  }
  for (const char* bad : {".hidden", "..", "a/b", "-x", "a b", ""}) {
    try {
      powderbed::testing::pipelineFromText(
          std::string("pipeline: {name: '") + bad + "'}\nnodes:\n  a: {module: t_source}\n",
          "n.yaml");
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("n.yaml:1:"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("a pipeline name must be"), std::string::npos)
          << e.what();
    }
  }
}
