#include "powderbed/pipeline.hpp"
#include "sweep_expand.hpp"

#include "powderbed/param_table.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <set>

namespace powderbed {
namespace {

bool isName(const std::string& s) {
  if (s.empty() || !(std::isalpha((unsigned char)s[0]) || s[0] == '_')) return false;
  for (unsigned char c : s)
    if (!(std::isalnum(c) || c == '_')) return false;
  return true;
}

// A pipeline name becomes a folder name (runs/<name>-<time>): letters, digits, _, - and .
// as in "binary_e0.5", starting with a letter, digit or _ (no hidden or relative folder).
bool isPipelineName(const std::string& s) {
  if (s.empty() || !(std::isalnum((unsigned char)s[0]) || s[0] == '_')) return false;
  for (unsigned char c : s)
    if (!(std::isalnum(c) || c == '_' || c == '-' || c == '.')) return false;
  return true;
}

const char* const kReserved[] = {"index", "count", "pi"};

struct Parser {
  std::string file;
  std::vector<Diagnostic> errors;

  void err(const SourceMark& m, const std::string& node, const std::string& key,
           const std::string& msg) {
    errors.push_back({m, node, key, msg});
  }

  void unknownKeys(const ConfigNode& map, const std::vector<std::string>& allowed,
                   const std::string& node, const std::string& what) {
    for (const auto& e : map.entries()) {
      if (std::find(allowed.begin(), allowed.end(), e.key) != allowed.end()) continue;
      std::string list;
      for (const auto& a : allowed)
        list += (list.empty() ? "" : ", ") + a;
      err(e.key_mark, node, e.key, "unknown key in " + what + " (allowed: " + list + ")");
    }
  }

  std::optional<PortRef> portRef(const ConfigNode& v, const std::string& port,
                                 const std::string& node) {
    if (!v.isScalar() || v.text().empty()) {
      err(v.mark(), node, port, "expected 'node.port', got " + v.describe());
      return std::nullopt;
    }
    const std::string& t = v.text();
    const auto dot = t.find('.');
    PortRef r;
    r.mark = v.mark();
    if (dot == std::string::npos) {
      r.node = t;
      r.port = port;
    } else {
      r.node = t.substr(0, dot);
      r.port = t.substr(dot + 1);
    }
    if (!isName(r.node) || !isName(r.port)) {
      err(v.mark(), node, port, "'" + t + "' is not of the form node.port");
      return std::nullopt;
    }
    return r;
  }

  std::vector<std::pair<std::string, PortRef>> ports(const ConfigNode* m, const std::string& node,
                                                     const char* section) {
    std::vector<std::pair<std::string, PortRef>> out;
    if (!m || m->isNull()) return out;
    if (!m->isMap()) {
      err(m->mark(), node, section,
          std::string("expected a map of port: node.port, got ") + m->describe());
      return out;
    }
    for (const auto& e : m->entries())
      if (auto r = portRef(e.value, e.key, node)) out.emplace_back(e.key, *r);
    return out;
  }

  std::vector<ConfigNode::Entry> variables(const ConfigNode* m, const std::string& node) {
    std::vector<ConfigNode::Entry> out;
    if (!m || m->isNull()) return out;
    if (!m->isMap()) {
      err(m->mark(), node, "variables", "expected a map of name: value, got " + m->describe());
      return out;
    }
    for (const auto& e : m->entries()) {
      if (!isName(e.key)) {
        err(e.key_mark, node, e.key, "a variable name must be letters, digits and _");
        continue;
      }
      if (std::find(std::begin(kReserved), std::end(kReserved), e.key) != std::end(kReserved)) {
        err(e.key_mark, node, e.key, "'" + e.key + "' is a reserved name");
        continue;
      }
      if (!e.value.isScalar()) {
        err(e.value.mark(), node, e.key,
            "a variable must be a single value, got " + e.value.describe());
        continue;
      }
      out.push_back(e);
    }
    return out;
  }

  std::vector<NodeSpec> nodes(const ConfigNode& m, bool inside_repeat) {
    std::vector<NodeSpec> out;
    if (!m.isMap()) {
      err(m.mark(), "", "nodes", "expected a map of node name: node, got " + m.describe());
      return out;
    }
    for (const auto& e : m.entries()) {
      NodeSpec n;
      n.name = e.key;
      n.mark = e.key_mark;
      if (!isName(n.name)) {
        err(e.key_mark, n.name, "", "a node name must be letters, digits and _");
        continue;
      }
      const ConfigNode& body = e.value;
      if (!body.isMap()) {
        err(body.mark(), n.name, "",
            "expected a map with 'module' or 'repeat', got " + body.describe());
        continue;
      }
      const ConfigNode* module = body.find("module");
      const ConfigNode* repeat = body.find("repeat");
      if (module && repeat) {
        err(n.mark, n.name, "", "a node has either 'module' or 'repeat', not both");
        continue;
      }
      if (!module && !repeat) {
        err(n.mark, n.name, "", "missing 'module' (or 'repeat' for a repeated sub-graph)");
        continue;
      }
      n.inputs = ports(body.find("inputs"), n.name, "inputs");
      if (module) {
        unknownKeys(body, {"module", "params", "inputs"}, n.name, "a module node");
        if (!module->isScalar()) {
          err(module->mark(), n.name, "module", "expected a module name");
          continue;
        }
        n.module = module->text();
        n.module_mark = module->mark();
        if (const ConfigNode* p = body.find("params")) n.params = *p;
      } else {
        unknownKeys(body, {"repeat", "variables", "inputs", "nodes", "outputs"}, n.name,
                    "a repeat node");
        n.is_repeat = true;
        if (inside_repeat) {
          err(n.mark, n.name, "repeat", "a repeat inside a repeat is not supported");
          continue;
        }
        n.count = *repeat;
        n.variables = variables(body.find("variables"), n.name);
        const ConfigNode* children = body.find("nodes");
        if (!children) {
          err(n.mark, n.name, "nodes", "a repeat needs the 'nodes' it repeats");
        } else {
          n.children = nodes(*children, true);
        }
        n.outputs = ports(body.find("outputs"), n.name, "outputs");
      }
      out.push_back(std::move(n));
    }
    return out;
  }

  std::optional<SweepSpec> sweep(const ConfigNode& m) {
    SweepSpec s;
    s.mark = m.mark();
    if (!m.isMap()) {
      err(m.mark(), "", "sweep",
          "expected a map with 'parameters' (and 'mode'), got " + m.describe());
      return std::nullopt;
    }
    unknownKeys(m, {"mode", "parameters"}, "", "sweep");
    if (const ConfigNode* mode = m.find("mode")) {
      if (mode->isScalar() && (mode->text() == "grid" || mode->text() == "zip")) {
        s.grid = mode->text() == "grid";
      } else {
        err(mode->mark(), "", "sweep.mode", "expected grid or zip");
      }
    }
    const ConfigNode* params = m.find("parameters");
    if (!params || !params->isMap() || params->entries().empty()) {
      err(params ? params->mark() : m.mark(), "", "sweep.parameters",
          "expected a map of key: [values]");
      return std::nullopt;
    }
    for (const auto& e : params->entries()) {
      SweepAxis a;
      a.key = e.key;
      a.mark = e.key_mark;
      const ConfigNode& v = e.value;
      if (v.isSequence() && !v.items().empty()) {
        a.values = v.items();
      } else if (v.isMap() && v.find("values")) {
        // {values: [0.05, 0.1], unit: m/s}: the unit applies to every value.
        unknownKeys(v, {"values", "unit"}, "", "sweep values");
        const ConfigNode* vals = v.find("values");
        const ConfigNode* unit = v.find("unit");
        if (!vals->isSequence() || vals->items().empty()) {
          err(vals->mark(), "", e.key, "expected a non-empty list of values");
          continue;
        }
        for (const auto& item : vals->items()) {
          if (!item.isScalar()) {
            err(item.mark(), "", e.key, "with 'unit', each value must be a single number");
            continue;
          }
          std::string text = item.text();
          if (unit && unit->isScalar()) {
            // A plain number reads as "-1 s" (as a message quotes it back); an expression
            // is bracketed first.
            char* end = nullptr;
            (void)std::strtod(text.c_str(), &end);
            const bool number = !text.empty() && end && *end == '\0';
            text = number ? text + " " + unit->text() : "(" + text + ") * 1 " + unit->text();
          }
          a.values.push_back(ConfigNode::scalar(text, item.mark()));
        }
      } else {
        err(v.mark(), "", e.key,
            "expected a non-empty list of values, got " +
                (v.isSequence() ? std::string("an empty list") : v.describe()));
        continue;
      }
      s.axes.push_back(std::move(a));
    }
    return s;
  }
};

ConfigNode* findNodeBody(ConfigNode& nodes, const std::string& name) {
  if (!nodes.isMap()) return nullptr;
  for (auto& e : nodes.entries()) {
    if (e.key == name) return &e.value;
    if (e.value.isMap())
      if (ConfigNode* children = e.value.find("nodes"))
        if (ConfigNode* found = findNodeBody(*children, name)) return found;
  }
  return nullptr;
}

}  // namespace

void expandMaterialIncludes(ConfigNode& root) {
  ConfigNode* mats = root.find("materials");
  if (!mats || !mats->isMap()) return;
  const ConfigNode* inc = mats->find("include");
  if (!inc) return;
  std::vector<const ConfigNode*> files;
  if (inc->isScalar()) {
    files.push_back(inc);
  } else if (inc->isSequence()) {
    for (const auto& f : inc->items())
      files.push_back(&f);
  }
  if (files.empty())
    throw ConfigError(inc->mark(), "", "materials.include",
                      "expected a file (or a list of files) with a materials: section");
  ConfigNode merged = ConfigNode::map(mats->mark());
  for (const ConfigNode* f : files) {
    if (!f->isScalar() || f->text().empty())
      throw ConfigError(f->mark(), "", "materials.include", "expected a file name");
    std::filesystem::path path = f->text();
    if (path.is_relative() && !f->mark().file.empty())
      path = std::filesystem::path(f->mark().file).parent_path() / path;
    ConfigNode other;
    try {
      other = loadConfigFile(path.string());
    } catch (const ConfigError& e) {
      std::vector<Diagnostic> d = e.diagnostics();
      d.insert(d.begin(), Diagnostic{f->mark(), "", "materials.include",
                                     "cannot use '" + f->text() + "' (the reason follows)"});
      throw ConfigError(d);
    }
    const ConfigNode* section = other.isMap() ? other.find("materials") : nullptr;
    if (!section || !section->isMap())
      throw ConfigError(f->mark(), "", "materials.include",
                        "'" + path.string() + "' has no materials: section (a map of materials)");
    if (section->find("include"))
      throw ConfigError(f->mark(), "", "materials.include",
                        "'" + path.string() + "' includes further files; include those directly");
    for (const auto& e : section->entries())
      merged.set(e.key, e.value, e.key_mark);
  }
  for (const auto& e : mats->entries())
    if (e.key != "include") merged.set(e.key, e.value, e.key_mark);
  *mats = std::move(merged);
}

PipelineSpec parsePipeline(const ConfigNode& root, const std::string& file) {
  Parser p{file, {}};
  PipelineSpec s;
  s.file = file;
  s.root = root;
  std::string stem = file;
  if (auto slash = stem.find_last_of('/'); slash != std::string::npos)
    stem = stem.substr(slash + 1);
  if (auto dot = stem.find_last_of('.'); dot != std::string::npos) stem = stem.substr(0, dot);
  s.name = stem.empty() ? "pipeline" : stem;
  if (!root.isMap()) {
    throw ConfigError(
        root.mark().line ? root.mark() : SourceMark{file, 0, 0}, "", "",
        "a pipeline file must be a map with a 'nodes' section, got " + root.describe());
  }
  p.unknownKeys(root, {"pipeline", "variables", "materials", "nodes", "sweep", "calibrate"}, "",
                "the file");
  if (const ConfigNode* meta = root.find("pipeline")) {
    if (!meta->isMap()) {
      p.err(meta->mark(), "", "pipeline", "expected a map (name, description, seed)");
    } else {
      p.unknownKeys(*meta, {"name", "description", "seed"}, "", "pipeline");
      if (const ConfigNode* n = meta->find("name")) {
        if (n->isScalar() && isPipelineName(n->text())) {
          s.name = n->text();
        } else {
          p.err(n->mark(), "", "pipeline.name",
                "a pipeline name must be letters, digits, _, - and . (it names the run "
                "folder), starting with a letter, digit or _");
        }
      }
      if (const ConfigNode* d = meta->find("description"); d && d->isScalar())
        s.description = d->text();
      if (const ConfigNode* seed = meta->find("seed")) {
        char* end = nullptr;
        const std::string& t = seed->text();
        const unsigned long long v = seed->isScalar() ? std::strtoull(t.c_str(), &end, 10) : 0;
        if (!seed->isScalar() || t.empty() || *end != '\0' || t[0] == '-') {
          p.err(seed->mark(), "", "pipeline.seed", "expected a non-negative whole number");
        } else {
          s.seed = v;
        }
      }
    }
  }
  s.variables = p.variables(root.find("variables"), "");
  if (const ConfigNode* m = root.find("materials")) {
    if (m->isMap() && m->find("include")) {
      try {
        expandMaterialIncludes(s.root);
      } catch (const ConfigError& e) {
        p.errors.insert(p.errors.end(), e.diagnostics().begin(), e.diagnostics().end());
      }
    }
    s.materials = *s.root.find("materials");
  }
  if (const ConfigNode* n = root.find("nodes")) {
    s.nodes = p.nodes(*n, false);
  } else {
    p.err({file, 1, 1}, "", "nodes", "the pipeline has no 'nodes' section");
  }
  if (const ConfigNode* sw = root.find("sweep")) s.sweep = p.sweep(*sw);
  if (const ConfigNode* cal = root.find("calibrate")) {
    // The variables' own problems are reported where they are evaluated.
    std::vector<Diagnostic> variable_errors;
    if (s.sweep)
      p.err(cal->mark(), "", "calibrate",
            "a pipeline has a sweep or a calibrate section, not both (a calibration runs its "
            "own cases)");
    else {
      const std::size_t before = p.errors.size();
      s.calibrate = parseCalibration(*cal, pipelineVariables(s, variable_errors), p.errors);
      // A target that reads a variable without a value: say why first.
      if (p.errors.size() != before)
        p.errors.insert(p.errors.begin() + static_cast<std::ptrdiff_t>(before),
                        variable_errors.begin(), variable_errors.end());
    }
  }
  if (!p.errors.empty()) throw ConfigError(p.errors);
  return s;
}

std::pair<std::string, ConfigNode> parseAssignment(const std::string& a,
                                                   const std::string& source) {
  const auto eq = a.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError({source, 0, 0}, "", "", "expected key=value, got '" + a + "'");
  std::string key = a.substr(0, eq);
  ConfigNode value = parseConfigText(a.substr(eq + 1), source);
  if (value.isNull()) value = ConfigNode::scalar("", {source, 0, 0});
  return {key, value};
}

void applyOverride(ConfigNode& root, const std::string& key, ConfigNode value,
                   const SourceMark& mark) {
  auto fail = [&](const std::string& msg) { throw ConfigError(mark, "", key, msg); };
  const auto dot = key.find('.');
  if (dot == std::string::npos) {
    ConfigNode* vars = root.find("variables");
    if (!vars || !vars->find(key))
      fail("no variable '" + key + "' is declared (declare it under 'variables:' first)");
    vars->set(key, std::move(value), mark);
    return;
  }
  const std::string node = key.substr(0, dot), param = key.substr(dot + 1);
  if (node == "sweep") {
    // sweep.AXIS: the values of one of the sweep's axes (a subset of a study, one seed of
    // it); the axis is a sweep key as written, dots and all (sweep.pipeline.seed).
    ConfigNode* sweep = root.find("sweep");
    ConfigNode* axes = sweep && sweep->isMap() ? sweep->find("parameters") : nullptr;
    if (!axes || !axes->isMap()) fail("the pipeline has no sweep");
    if (!axes->find(param)) {
      std::string names;
      for (const auto& e : axes->entries())
        names += (names.empty() ? "" : ", ") + e.key;
      fail("the sweep has no axis '" + param + "' (its axes: " + names + ")");
    }
    if (!value.isSequence() && !value.isMap())
      fail("a sweep axis takes a list of values ([a, b]) or {values: [...], unit: U}");
    axes->set(param, std::move(value), mark);
    return;
  }
  if (node == "materials") {
    // materials.NAME.property: a material of the file, or a Table 1 preset, which is then
    // added to the file as {preset: NAME, property: value}.
    const auto dot2 = param.find('.');
    const std::string name = param.substr(0, dot2);
    const std::string prop = dot2 == std::string::npos ? "" : param.substr(dot2 + 1);
    if (name.empty() || prop.empty() || prop.find('.') != std::string::npos)
      fail("expected materials.NAME.property (materials.glass_fibre.friction, say)");
    ConfigNode* mats = root.find("materials");
    ConfigNode* mat = mats && mats->isMap() ? mats->find(name) : nullptr;
    if (!mat) {
      if (!materialPreset(name))
        fail("the pipeline has no material '" + name + "' and no Table 1 preset has that name");
      if (!mats || mats->isNull()) mats = &root.set("materials", ConfigNode::map(mark), mark);
      if (!mats->isMap()) fail("the pipeline's materials section is not a map");
      mat = &mats->set(name, ConfigNode::map(mark), mark);
      mat->set("preset", ConfigNode::scalar(name, mark), mark);
    }
    if (!mat->isMap()) fail("material '" + name + "' is not a map of properties");
    mat->set(prop, std::move(value), mark);
    return;
  }
  if (param.empty() || param.find('.') != std::string::npos)
    fail(
        "expected node.parameter, materials.NAME.property, variable, pipeline.seed or "
        "sweep.AXIS");
  if (node == "pipeline") {
    if (param != "seed") fail("only pipeline.seed can be set this way");
    ConfigNode* meta = root.find("pipeline");
    if (!meta) meta = &root.set("pipeline", ConfigNode::map(mark), mark);
    meta->set("seed", std::move(value), mark);
    return;
  }
  ConfigNode* nodes = root.find("nodes");
  ConfigNode* body = nodes ? findNodeBody(*nodes, node) : nullptr;
  if (!body || !body->isMap()) fail("the pipeline has no node '" + node + "'");
  if (body->find("repeat")) {
    if (param != "repeat") fail("a repeat node takes only '" + node + ".repeat' (its count)");
    body->set("repeat", std::move(value), mark);
    return;
  }
  ConfigNode* params = body->find("params");
  if (!params || params->isNull()) params = &body->set("params", ConfigNode::map(mark), mark);
  if (!params->isMap()) fail("node '" + node + "' has params that are not a map");
  params->set(param, std::move(value), mark);
}

std::vector<SweepCase> expandSweep(const PipelineSpec& spec) {
  std::vector<Diagnostic> errors;
  std::vector<SweepCase> cases = expandSweepCases(spec, errors);
  if (!errors.empty()) throw ConfigError(errors);
  return cases;
}

std::vector<SweepCase> expandSweepCases(const PipelineSpec& spec, std::vector<Diagnostic>& errors) {
  std::vector<SweepCase> cases;
  if (!spec.sweep) return cases;
  const auto& axes = spec.sweep->axes;
  std::vector<std::vector<std::size_t>> combos;
  if (spec.sweep->grid) {
    std::size_t total = 1;
    for (const auto& a : axes)
      total *= a.values.size();
    if (total > 10000)
      throw ConfigError(spec.sweep->mark, "", "sweep",
                        "the grid has " + std::to_string(total) + " cases (over 10000)");
    for (std::size_t c = 0; c < total; ++c) {
      std::vector<std::size_t> idx(axes.size());
      std::size_t rest = c;
      for (std::size_t k = axes.size(); k-- > 0;) {
        idx[k] = rest % axes[k].values.size();
        rest /= axes[k].values.size();
      }
      combos.push_back(idx);
    }
  } else {
    const std::size_t n = axes.front().values.size();
    for (const auto& a : axes)
      if (a.values.size() != n)
        throw ConfigError(a.mark, "", a.key,
                          "zip mode needs lists of the same length (" +
                              std::to_string(a.values.size()) + " vs " + std::to_string(n) + ")");
    for (std::size_t c = 0; c < n; ++c)
      combos.emplace_back(axes.size(), c);
  }
  std::set<std::string> seen_errors;
  // The same key fails the same way in every case: report it once (a set, not a scan: a
  // fuzzed file of 2 KB made 50 cases x 150 problems, 10 s under ASan).
  auto report = [&](const ConfigError& e) {
    for (const auto& d : e.diagnostics())
      if (seen_errors.insert(d.str()).second) errors.push_back(d);
  };
  for (std::size_t c = 0; c < combos.size(); ++c) {
    ConfigNode root = spec.root;
    auto& entries = root.entries();
    entries.erase(std::remove_if(entries.begin(), entries.end(),
                                 [](const ConfigNode::Entry& e) { return e.key == "sweep"; }),
                  entries.end());
    SweepCase sc;
    char name[32];
    std::snprintf(name, sizeof name, "case_%03zu", c);
    sc.name = name;
    // Every axis is applied, so that a bad axis does not hide the next one's problems.
    bool ok = true;
    for (std::size_t k = 0; k < axes.size(); ++k) {
      const ConfigNode& v = axes[k].values[combos[c][k]];
      sc.values.emplace_back(axes[k].key, v.isScalar() ? v.text() : emitYaml(v));
      try {
        applyOverride(root, axes[k].key, v, axes[k].mark);
      } catch (const ConfigError& e) {
        report(e);
        ok = false;
      }
    }
    try {
      sc.spec = parsePipeline(root, spec.file);
    } catch (const ConfigError& e) {
      report(e);
      continue;
    }
    if (!ok) continue;
    sc.spec.name = spec.name;
    cases.push_back(std::move(sc));
  }
  return cases;
}

namespace {

// One entry of `materials:` as its config gives it: a preset's values, or none, overridden
// by the values given; the properties neither gives are `missing`.
struct MaterialInput {
  Material mat;
  bool has_preset = false;
  std::vector<std::string> missing;
  bool surface_energy_given = false, hamaker_given = false;
};

ParamTable<MaterialInput> materialTable() {
  using M = MaterialInput;
  // A property every material needs: from the preset unless given.
  auto needed = [](double Material::*field) {
    return [field](M& m, const Params& p, const std::string& name) {
      if (p.isSet(name))
        m.mat.*field = p.real(name);
      else if (!m.has_preset)
        m.missing.push_back(name);
    };
  };
  auto extra = [](double Material::*field, bool M::*given) {
    return [field, given](M& m, const Params& p, const std::string& name) {
      m.*given = p.isSet(name);
      if (m.*given) m.mat.*field = p.real(name);
    };
  };
  ParamTable<M> t;
  t.addWith(
      param::choice("preset", materialPresetNames(), "start from this Table 1 material").optional(),
      [](M& m, const Params& p, const std::string& name) {
        m.has_preset = p.isSet(name);
        if (m.has_preset) m.mat = *materialPreset(p.string(name));
      });
  t.addWith(param::real("density", UnitKind::kDensity, "density rho").positive().optional(),
            needed(&Material::density));
  t.addWith(
      param::real("youngs_modulus", UnitKind::kPressure, "Young's modulus E").positive().optional(),
      needed(&Material::youngs_modulus));
  t.addWith(param::real("poisson_ratio", UnitKind::kDimensionless, "Poisson ratio nu")
                .min(-1.0, true)
                .max(0.5, true)
                .optional(),
            needed(&Material::poisson_ratio));
  t.addWith(param::real("restitution", UnitKind::kDimensionless, "coefficient of restitution")
                .min(0.0, true)
                .max(1.0)
                .optional(),
            needed(&Material::restitution));
  t.addWith(param::real("friction", UnitKind::kDimensionless, "coefficient of friction")
                .nonNegative()
                .optional(),
            needed(&Material::friction));
  t.addWith(param::real("surface_energy", UnitKind::kSurfaceEnergy, "surface energy density gamma")
                .nonNegative()
                .optional(),
            extra(&Material::surface_energy, &M::surface_energy_given));
  t.addWith(
      param::real("hamaker_constant", UnitKind::kEnergy, "Hamaker constant A (gamma from Eq. 13)")
          .positive()
          .optional(),
      [](M& m, const Params& p, const std::string& name) {
        m.hamaker_given = p.isSet(name);
        if (m.hamaker_given) m.mat.hamaker = p.real(name);
      });
  t.addWith(param::real("rolling_friction", UnitKind::kDimensionless,
                        "rolling resistance mu_r (constant directional torque; not in the spec: 0)")
                .nonNegative()
                .optional(),
            [](M& m, const Params& p, const std::string& name) {
              if (p.isSet(name)) m.mat.rolling_friction = p.real(name);
            });
  return t;
}

}  // namespace

MaterialTable buildMaterials(const PipelineSpec& spec, std::vector<Diagnostic>& errors) {
  MaterialTable table;
  for (const auto& name : materialPresetNames())
    table.add(*materialPreset(name));
  const ConfigNode& m = spec.materials;
  if (m.isNull()) return table;
  if (!m.isMap()) {
    errors.push_back({m.mark(), "", "materials", "expected a map of name: properties"});
    return table;
  }
  // Values may use the pipeline's variables (a sweep or a calibration sets them); the
  // variables' own problems are reported where they are evaluated, not here again.
  std::vector<Diagnostic> variable_errors;
  const VariableScope scope = pipelineVariables(spec, variable_errors);
  const ParamTable<MaterialInput> fields = materialTable();
  for (const auto& e : m.entries()) {
    const std::string where = "materials." + e.key;
    const std::size_t before = errors.size();
    Params p = resolveParams(fields.specs(), &e.value, scope, where, e.key_mark, errors);
    if (errors.size() != before) continue;
    const MaterialInput in = fields.read(p);
    const bool redefines_preset = materialPreset(e.key).has_value();
    if (redefines_preset && !in.has_preset) {
      errors.push_back({e.key_mark, where, "",
                        "'" + e.key +
                            "' is a Table 1 preset; to change it, add "
                            "'preset: " +
                            e.key + "' or pick a new name"});
      continue;
    }
    Material mat = in.mat;
    mat.name = e.key;
    for (const std::string& key : in.missing)
      errors.push_back({e.value.mark(), where, key, "missing (give it, or a 'preset')"});
    if (in.hamaker_given && in.surface_energy_given)
      errors.push_back({p.markOf("hamaker_constant"), where, "hamaker_constant",
                        "give surface_energy or hamaker_constant, not both"});
    if (errors.size() != before) continue;
    try {
      if (redefines_preset) {
        // Replace the preset with the user's variant of it: rebuild without it.
        MaterialTable rebuilt;
        for (std::size_t i = 0; i < table.size(); ++i)
          if (table[static_cast<std::int32_t>(i)].name != mat.name)
            rebuilt.add(table[static_cast<std::int32_t>(i)]);
        rebuilt.add(mat);
        table = rebuilt;
      } else {
        table.add(mat);
      }
    } catch (const std::invalid_argument& ex) {
      errors.push_back({e.key_mark, where, "", ex.what()});
    }
  }
  return table;
}

namespace {
void evaluateInto(const std::vector<ConfigNode::Entry>& vars, VariableScope& scope,
                  const std::string& node, std::vector<Diagnostic>& errors) {
  for (const auto& v : vars) {
    if (v.value.isScalar() && !v.value.quoted() && v.value.text() == "required") {
      // A value the file cannot know (a measured angle): the user gives it.
      errors.push_back(
          {v.value.mark(), node, v.key,
           std::string(kRequiredVariableMessage) + ": give it with --set " + v.key + "=VALUE"});
      continue;
    }
    try {
      scope[v.key] = evaluateExpression(v.value.text(), scope);
    } catch (const ExpressionError& e) {
      errors.push_back(
          {v.value.mark(), node, v.key, std::string(e.what()) + " in '" + v.value.text() + "'"});
    }
  }
}
}  // namespace

VariableScope pipelineVariables(const PipelineSpec& spec, std::vector<Diagnostic>& errors) {
  VariableScope scope;
  evaluateInto(spec.variables, scope, "", errors);
  return scope;
}

long long repeatCount(const NodeSpec& r, const VariableScope& outer,
                      std::vector<Diagnostic>& errors) {
  const ConfigNode& c = r.count;
  if (c.isScalar()) {
    try {
      const Quantity q = evaluateExpression(c.text(), outer);
      if (q.dim.dimensionless() && q.value == std::round(q.value) && q.value >= 1 && q.value <= 1e6)
        return static_cast<long long>(q.value);
    } catch (const ExpressionError&) {
    }
  }
  errors.push_back({c.mark(), r.name, "repeat",
                    "expected a whole number of iterations >= 1, got " + c.describe()});
  return -1;
}

VariableScope repeatScope(const NodeSpec& r, long long index, long long count,
                          const VariableScope& outer, std::vector<Diagnostic>& errors) {
  VariableScope scope = outer;
  scope["index"] = {static_cast<double>(index), {}};
  scope["count"] = {static_cast<double>(count), {}};
  evaluateInto(r.variables, scope, r.name, errors);
  return scope;
}

std::vector<std::size_t> topologicalOrder(const std::vector<NodeSpec>& nodes,
                                          const std::string& enclosing,
                                          std::vector<Diagnostic>& errors) {
  const std::size_t n = nodes.size();
  auto indexOf = [&](const std::string& name) -> int {
    for (std::size_t i = 0; i < n; ++i)
      if (nodes[i].name == name) return static_cast<int>(i);
    return -1;
  };
  // deps[i]: siblings node i reads from. A repeat also depends on whatever its
  // children read from outside it.
  std::vector<std::set<std::size_t>> deps(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::vector<const PortRef*> refs;
    for (const auto& in : nodes[i].inputs)
      refs.push_back(&in.second);
    for (const auto& child : nodes[i].children)
      for (const auto& in : child.inputs)
        refs.push_back(&in.second);
    for (const PortRef* r : refs) {
      if (r->node == enclosing) continue;
      const int j = indexOf(r->node);
      if (j >= 0 && static_cast<std::size_t>(j) != i) deps[i].insert(static_cast<std::size_t>(j));
      if (j == static_cast<int>(i) && !nodes[i].is_repeat)
        errors.push_back({r->mark, nodes[i].name, "", "the node reads its own output (a cycle)"});
    }
  }
  std::vector<std::size_t> order;
  std::vector<bool> done(n, false);
  bool progress = true;
  while (order.size() < n && progress) {
    progress = false;
    for (std::size_t i = 0; i < n; ++i) {
      if (done[i]) continue;
      bool ready = true;
      for (auto d : deps[i])
        ready = ready && done[d];
      if (ready) {
        done[i] = true;
        order.push_back(i);
        progress = true;
        break;  // restart so declaration order wins among ready nodes
      }
    }
  }
  if (order.size() < n) {
    // Walk dependencies from an unfinished node until one repeats: that is a cycle.
    std::size_t start = 0;
    while (done[start])
      ++start;
    std::vector<std::size_t> path{start};
    std::set<std::size_t> on_path{start};
    while (true) {
      std::size_t next = n;
      for (auto d : deps[path.back()])
        if (!done[d]) {
          next = d;
          break;
        }
      if (next == n) break;
      if (on_path.count(next)) {
        auto it = std::find(path.begin(), path.end(), next);
        std::string cycle;
        for (auto p = it; p != path.end(); ++p)
          cycle += nodes[*p].name + " -> ";
        cycle += nodes[next].name;
        errors.push_back({nodes[next].mark, nodes[next].name, "", "cycle in the graph: " + cycle});
        break;
      }
      path.push_back(next);
      on_path.insert(next);
    }
  }
  return order;
}

namespace {

struct Validator {
  const PipelineSpec& spec;
  const ModuleRegistry& registry;
  std::vector<Diagnostic> errors;
  std::set<std::string> seen_names;
  MaterialTable materials;  // the presets and the pipeline's own, for names in parameters

  // Parameters that name a material, in the node's own list and in its section lists.
  void checkMaterials(const std::vector<ParamSpec>& specs, const Params& p, const std::string& node,
                      std::vector<Diagnostic>& out) {
    for (const auto& sp : specs) {
      if (sp.type == ParamType::kSectionList && p.isSet(sp.name)) {
        for (const Params& sec : p.sections(sp.name))
          checkMaterials(sp.fields, sec, node, out);
        continue;
      }
      if (!sp.names_material || !p.isSet(sp.name)) continue;
      const std::string& name = p.string(sp.name);
      if (materials.find(name) >= 0) continue;
      std::vector<std::string> names = materialPresetNames();
      for (std::size_t k = 0; k < materials.size(); ++k) {
        const std::string& m = materials[static_cast<std::int32_t>(k)].name;
        if (std::find(names.begin(), names.end(), m) == names.end()) names.push_back(m);
      }
      std::string known;
      for (const auto& m : names)
        known += (known.empty() ? "" : ", ") + m;
      const std::string shown = name.size() > 60 ? name.substr(0, 60) + "..." : name;
      out.push_back({p.markOf(sp.name), node, sp.name,
                     "unknown material '" + shown + "' (known: " + known +
                         "; define others under 'materials')"});
    }
  }

  // Which nodes are visible from a scope, for resolving port references.
  struct Scope {
    const std::vector<NodeSpec>* nodes;
    const NodeSpec* repeat;  // the repeat these nodes are inside, or null
    const Scope* parent;
  };

  const NodeSpec* findIn(const std::vector<NodeSpec>& v, const std::string& name) const {
    for (const auto& n : v)
      if (n.name == name) return &n;
    return nullptr;
  }

  // Product type on the port a reference points at, or "" (with a diagnostic).
  std::string typeOf(const PortRef& r, const Scope& s, const std::string& reader) {
    if (s.repeat && r.node == s.repeat->name) {
      for (const auto& in : s.repeat->inputs)
        if (in.first == r.port) return typeOf(in.second, *s.parent, s.repeat->name);
      errors.push_back({r.mark, reader, "",
                        "repeat '" + r.node + "' has no input '" + r.port +
                            "' (declare it under its 'inputs')"});
      return "";
    }
    if (const NodeSpec* n = findIn(*s.nodes, r.node)) {
      if (n->is_repeat) {
        for (const auto& out : n->outputs)
          if (out.first == r.port) {
            Scope inner{&n->children, n, &s};
            return typeOf(out.second, inner, n->name);
          }
        errors.push_back(
            {r.mark, reader, "", "repeat '" + r.node + "' has no output '" + r.port + "'"});
        return "";
      }
      const ModuleInfo* info = registry.find(n->module);
      if (!info) return "";  // reported where the node is checked
      for (const auto& out : info->outputs)
        if (out.name == r.port) return out.types[0];
      std::string names;
      for (const auto& out : info->outputs)
        names += (names.empty() ? "" : ", ") + out.name;
      errors.push_back({r.mark, reader, "",
                        "node '" + r.node + "' (" + n->module + ") has no output '" + r.port +
                            "' (it has: " + (names.empty() ? "none" : names) + ")"});
      return "";
    }
    if (s.parent) return typeOf(r, *s.parent, reader);
    errors.push_back({r.mark, reader, "", "no node named '" + r.node + "'"});
    return "";
  }

  void checkParams(const NodeSpec& n, const ModuleInfo& info, const VariableScope& scope,
                   const std::string& when) {
    std::vector<Diagnostic> local;
    Params p = resolveParams(info.params, &n.params, scope, n.name, n.mark, local);
    // An unknown key leaves every declared value resolved: the module's own checks of
    // their combination still run, so that one validate reports both.
    const std::size_t unknown =
        static_cast<std::size_t>(std::count_if(local.begin(), local.end(), [](const Diagnostic& d) {
          return d.message.rfind("unknown parameter (", 0) == 0;
        }));
    const std::size_t before = local.size();
    if (unknown == before) checkMaterials(info.params, p, n.name, local);
    if (unknown == before && local.size() == before) {
      try {
        info.make(p);
      } catch (const ParamError& e) {
        const SourceMark& m = p.markOf(e.key());
        local.push_back({m.line ? m : n.mark, n.name, e.key(), e.what()});
      } catch (const std::exception& e) {
        local.push_back({n.mark, n.name, "", e.what()});
      }
    }
    for (auto& d : local) {
      if (!when.empty()) d.message += " (" + when + ")";
      bool dup = false;
      for (const auto& o : errors)
        dup = dup || (o.mark.str() == d.mark.str() && o.key == d.key);
      if (!dup) errors.push_back(std::move(d));
    }
  }

  void checkNode(const NodeSpec& n, const Scope& s, const VariableScope& scope) {
    if (!seen_names.insert(n.name).second)
      errors.push_back({n.mark, n.name, "", "node names must be unique across the pipeline"});
    if (n.is_repeat) {
      const long long count = repeatCount(n, scope, errors);
      for (const auto& in : n.inputs)
        typeOf(in.second, s, n.name);
      Scope inner{&n.children, &n, &s};
      topologicalOrder(n.children, n.name, errors);  // reports cycles inside the repeat
      // Validate every iteration: parameters may depend on the index.
      for (long long it = 0; it < std::max(count, 1LL); ++it) {
        VariableScope is = repeatScope(n, it, std::max(count, 1LL), scope, errors);
        for (const auto& c : n.children) {
          if (it == 0) {
            checkNode(c, inner, is);
          } else if (!c.is_repeat) {
            if (const ModuleInfo* info = registry.find(c.module))
              checkParams(c, *info, is, "iteration " + std::to_string(it));
          }
        }
        if (count < 0) break;
      }
      for (const auto& out : n.outputs) {
        if (!findIn(n.children, out.second.node)) {
          errors.push_back({out.second.mark, n.name, out.first,
                            "an output must come from a node inside the repeat"});
          continue;
        }
        const std::string out_type = typeOf(out.second, inner, n.name);
        // Feedback: an output with the name of an input feeds the next iteration.
        for (const auto& in : n.inputs)
          if (in.first == out.first && !out_type.empty()) {
            const std::string in_type = typeOf(in.second, s, n.name);
            if (!in_type.empty() && in_type != out_type)
              errors.push_back({out.second.mark, n.name, out.first,
                                "output '" + out.first + "' (" + out_type + ") feeds input '" +
                                    in.first + "' (" + in_type +
                                    ") of the next iteration: the types differ"});
          }
      }
      return;
    }
    const ModuleInfo* info = registry.find(n.module);
    if (!info) {
      std::string names;
      for (const auto* m : registry.all())
        names += (names.empty() ? "" : ", ") + m->name;
      errors.push_back({n.module_mark, n.name, "module",
                        "unknown module '" + n.module + "' (available: " + names + ")"});
      return;
    }
    checkParams(n, *info, scope, "");
    for (const auto& in : n.inputs) {
      const PortSpec* port = nullptr;
      for (const auto& p : info->inputs)
        if (p.name == in.first) port = &p;
      if (!port) {
        std::string names;
        for (const auto& p : info->inputs)
          names += (names.empty() ? "" : ", ") + p.name;
        errors.push_back({in.second.mark, n.name, in.first,
                          "module '" + n.module + "' has no input '" + in.first +
                              "' (it has: " + (names.empty() ? "none" : names) + ")"});
        continue;
      }
      const std::string t = typeOf(in.second, s, n.name);
      if (!t.empty() && std::find(port->types.begin(), port->types.end(), t) == port->types.end()) {
        std::string accepted;
        for (const auto& a : port->types)
          accepted += (accepted.empty() ? "" : " or ") + a;
        errors.push_back({in.second.mark, n.name, in.first,
                          "type mismatch: input '" + in.first + "' takes " + accepted + ", but '" +
                              in.second.node + "." + in.second.port + "' gives " + t});
      }
    }
    for (const auto& p : info->inputs) {
      if (!p.required) continue;
      bool connected = false;
      for (const auto& in : n.inputs)
        connected = connected || in.first == p.name;
      if (!connected)
        errors.push_back({n.mark, n.name, p.name,
                          "required input '" + p.name + "' (" + p.types[0] + ") is not connected"});
    }
  }

  // ---- facts across nodes (ModuleInfo::facts), once every node's own checks passed ----
  struct FactFrame {
    std::map<std::string, PortFacts> nodes;  // node -> its outputs' facts
    const NodeSpec* repeat;
    PortFacts repeat_inputs;
    const FactFrame* parent;
  };

  static ProductFacts factsOf(const PortRef& r, const FactFrame& f) {
    if (f.repeat && r.node == f.repeat->name) {
      auto it = f.repeat_inputs.find(r.port);
      return it == f.repeat_inputs.end() ? ProductFacts{} : it->second;
    }
    auto it = f.nodes.find(r.node);
    if (it != f.nodes.end()) {
      auto p = it->second.find(r.port);
      return p == it->second.end() ? ProductFacts{} : p->second;
    }
    return f.parent ? factsOf(r, *f.parent) : ProductFacts{};
  }

  // Bounds over two products (iterations, feedback): a bound either one lacks is unknown;
  // lower bounds ("_lo") take the smaller, upper bounds the larger.
  static ProductFacts widest(const ProductFacts& a, const ProductFacts& b) {
    ProductFacts out;
    for (const auto& [k, v] : a) {
      auto it = b.find(k);
      if (it == b.end()) continue;
      const bool lower = k.size() > 3 && k.compare(k.size() - 3, 3, "_lo") == 0;
      out[k] = lower ? std::min(v, it->second) : std::max(v, it->second);
    }
    return out;
  }

  void factsOfFrame(const std::vector<NodeSpec>& nodes, FactFrame& f, const VariableScope& scope,
                    const std::string& when) {
    std::vector<Diagnostic> ignored;  // cycles were reported already
    for (std::size_t i : topologicalOrder(nodes, f.repeat ? f.repeat->name : "", ignored)) {
      const NodeSpec& n = nodes[i];
      if (n.is_repeat) {
        factsOfRepeat(n, f, scope);
        continue;
      }
      const ModuleInfo* info = registry.find(n.module);
      PortFacts out;
      if (info && info->facts) {
        PortFacts in;
        for (const auto& [port, ref] : n.inputs)
          in[port] = factsOf(ref, f);
        std::vector<Diagnostic> local;
        const Params p = resolveParams(info->params, &n.params, scope, n.name, n.mark, local);
        try {
          if (local.empty()) out = info->facts(p, in);
        } catch (const ParamError& e) {
          const SourceMark& m = p.markOf(e.key());
          Diagnostic d{m.line ? m : n.mark, n.name, e.key(), e.what()};
          if (!when.empty()) d.message += " (" + when + ")";
          bool dup = false;
          for (const auto& o : errors)
            dup = dup || (o.node == d.node && o.key == d.key);
          if (!dup) errors.push_back(std::move(d));
        }
      }
      f.nodes[n.name] = std::move(out);
    }
  }

  void factsOfRepeat(const NodeSpec& n, FactFrame& f, const VariableScope& scope) {
    std::vector<Diagnostic> ignored;
    const long long count = std::max(1LL, repeatCount(n, scope, ignored));
    PortFacts inputs;
    for (const auto& [port, ref] : n.inputs)
      inputs[port] = factsOf(ref, f);
    PortFacts outputs;
    // Every iteration on the widest inputs so far; again while what feeds back widens them.
    for (int pass = 0; pass < 4; ++pass) {
      PortFacts outs;
      for (long long it = 0; it < count; ++it) {
        FactFrame inner{{}, &n, inputs, &f};
        factsOfFrame(n.children, inner, repeatScope(n, it, count, scope, ignored),
                     "iteration " + std::to_string(it));
        for (const auto& [name, ref] : n.outputs) {
          const ProductFacts o = factsOf(ref, inner);
          outs[name] = it == 0 ? o : widest(outs[name], o);
        }
      }
      outputs = outs;
      bool widened = false;
      for (auto& [port, in] : inputs) {
        auto fed = outputs.find(port);
        if (fed == outputs.end()) continue;
        ProductFacts w = widest(in, fed->second);
        if (w != in) in = std::move(w), widened = true;
      }
      if (!widened) break;
    }
    f.nodes[n.name] = std::move(outputs);
  }

  void run() {
    materials = buildMaterials(spec, errors);
    const VariableScope scope = pipelineVariables(spec, errors);
    Scope top{&spec.nodes, nullptr, nullptr};
    for (const auto& n : spec.nodes)
      checkNode(n, top, scope);
    topologicalOrder(spec.nodes, "", errors);
    if (errors.empty()) {
      FactFrame facts{{}, nullptr, {}, nullptr};
      factsOfFrame(spec.nodes, facts, scope, "");
    }
  }
};

}  // namespace

std::vector<Diagnostic> validatePipeline(const PipelineSpec& spec, const ModuleRegistry& registry) {
  Validator v{spec, registry, {}, {}, {}};
  v.run();
  return v.errors;
}

ConfigNode resolvedConfig(const PipelineSpec& spec, const ModuleRegistry& registry) {
  ConfigNode root = spec.root;
  ConfigNode* meta = root.find("pipeline");
  if (!meta) meta = &root.set("pipeline", ConfigNode::map());
  meta->set("name", ConfigNode::scalar(spec.name));
  meta->set("seed", ConfigNode::scalar(std::to_string(spec.seed)));
  std::function<void(ConfigNode&)> fill = [&](ConfigNode& nodes) {
    if (!nodes.isMap()) return;
    for (auto& e : nodes.entries()) {
      if (!e.value.isMap()) continue;
      if (ConfigNode* children = e.value.find("nodes")) {
        fill(*children);
        continue;
      }
      const ConfigNode* module = e.value.find("module");
      const ModuleInfo* info = module ? registry.find(module->text()) : nullptr;
      if (!info) continue;
      ConfigNode* params = e.value.find("params");
      if (!params || params->isNull()) params = &e.value.set("params", ConfigNode::map());
      for (const auto& s : info->params)
        if (!params->find(s.name) && s.default_text)
          params->set(s.name, parseConfigText(*s.default_text, "default"));
    }
  };
  if (ConfigNode* nodes = root.find("nodes")) fill(*nodes);
  return root;
}

}  // namespace powderbed
