#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "powderbed/calibration.hpp"
#include "powderbed/expression.hpp"

namespace powderbed {

namespace {

struct Reader {
  std::vector<Diagnostic>& errors;
  const VariableScope& scope;  // the pipeline's variables (targets may be set by --set)

  void err(const SourceMark& mark, const std::string& key, const std::string& msg) {
    errors.push_back({mark, "", key, msg});
  }

  void unknownKeys(const ConfigNode& m, std::initializer_list<const char*> known,
                   const std::string& where) {
    for (const auto& e : m.entries()) {
      bool ok = false;
      std::string list;
      for (const char* k : known) {
        ok = ok || e.key == k;
        list += (list.empty() ? "" : ", ") + std::string(k);
      }
      if (!ok) err(e.key_mark, where, "unknown key '" + e.key + "' (known: " + list + ")");
    }
  }

  std::optional<Quantity> quantity(const ConfigNode& v, const std::string& key) {
    if (!v.isScalar()) {
      err(v.mark(), key, "expected a number, got " + v.describe());
      return std::nullopt;
    }
    try {
      return evaluateExpression(v.text(), scope);
    } catch (const ExpressionError& e) {
      err(v.mark(), key, e.what());
      return std::nullopt;
    }
  }

  // A bare number: the targets are in the metric's own unit as metrics.json records it.
  std::optional<double> bareNumber(const ConfigNode& v, const std::string& key) {
    if (!v.isScalar()) {
      err(v.mark(), key, "expected a number, got " + v.describe());
      return std::nullopt;
    }
    bool dimensioned = false;
    try {
      const Quantity q = evaluateExpression(v.text(), scope, &dimensioned);
      if (dimensioned) {
        err(v.mark(), key,
            "give a bare number in the unit metrics.json gives the metric in (27.5 for "
            "angle_of_repose_deg, not '" +
                v.text() + "')");
        return std::nullopt;
      }
      return q.value;
    } catch (const ExpressionError& e) {
      err(v.mark(), key, e.what());
      return std::nullopt;
    }
  }

  std::optional<long long> integer(const ConfigNode& v, const std::string& key, long long lo,
                                   long long hi) {
    const std::string& t = v.text();
    char* end = nullptr;
    errno = 0;
    const long long n = v.isScalar() && !t.empty() ? std::strtoll(t.c_str(), &end, 10) : 0;
    if (!v.isScalar() || t.empty() || *end != '\0' || errno == ERANGE || n < lo || n > hi) {
      err(v.mark(), key,
          "expected a whole number from " + std::to_string(lo) + " to " + std::to_string(hi) +
              (v.isScalar() ? ", got '" + t + "'" : ", got " + v.describe()));
      return std::nullopt;
    }
    return n;
  }

  std::optional<CalibrationParameter> parameter(const ConfigNode::Entry& e) {
    const std::string key = "calibrate.parameters." + e.key;
    CalibrationParameter p;
    p.key = e.key;
    p.mark = e.key_mark;
    if (e.key == "pipeline.seed") {
      err(e.key_mark, key, "the seed is not a parameter to fit; 'replicates' sets the seeds");
      return std::nullopt;
    }
    const ConfigNode* lo = nullptr;
    const ConfigNode* hi = nullptr;
    const ConfigNode* start = nullptr;
    if (e.value.isSequence() && e.value.items().size() == 2) {
      lo = &e.value.items()[0];
      hi = &e.value.items()[1];
    } else if (e.value.isMap()) {
      unknownKeys(e.value, {"min", "max", "start"}, key);
      lo = e.value.find("min");
      hi = e.value.find("max");
      start = e.value.find("start");
    }
    if (!lo || !hi) {
      err(e.value.mark(), key, "expected bounds [min, max] or {min: .., max: .., start: ..}");
      return std::nullopt;
    }
    const auto qlo = quantity(*lo, key), qhi = quantity(*hi, key);
    if (!qlo || !qhi) return std::nullopt;
    if (!(qlo->dim == qhi->dim)) {
      err(hi->mark(), key,
          "the bounds have different dimensions (" + describeDimension(qlo->dim) + " and " +
              describeDimension(qhi->dim) + ")");
      return std::nullopt;
    }
    if (!std::isfinite(qlo->value) || !std::isfinite(qhi->value) || !(qlo->value < qhi->value)) {
      err(e.value.mark(), key,
          "empty bounds: min (" + lo->text() + ") must be below max (" + hi->text() + ")");
      return std::nullopt;
    }
    p.min = qlo->value;
    p.max = qhi->value;
    p.dim = qlo->dim;
    if (start) {
      const auto qs = quantity(*start, key);
      if (!qs) return std::nullopt;
      if (!(qs->dim == p.dim) || !(qs->value >= p.min && qs->value <= p.max)) {
        err(start->mark(), key,
            "start '" + start->text() + "' must lie within the bounds, in the same unit");
        return std::nullopt;
      }
      p.start = qs->value;
    }
    return p;
  }
};

}  // namespace

CalibrationMethod CalibrationSpec::localMethod() const {
  if (method != CalibrationMethod::kAuto) return method;
  return parameters.size() == 1 ? CalibrationMethod::kBrent : CalibrationMethod::kBobyqa;
}

const char* calibrationMethodName(CalibrationMethod m) {
  switch (m) {
    case CalibrationMethod::kAuto:
      return "auto";
    case CalibrationMethod::kBrent:
      return "brent";
    case CalibrationMethod::kBobyqa:
      return "bobyqa";
    case CalibrationMethod::kCobyla:
      return "cobyla";
    case CalibrationMethod::kGrid:
      return "grid";
  }
  return "?";
}

std::string calibrationValueText(double v, const Dimension& dim) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  if (dim.dimensionless()) return buf;
  return std::string("(") + buf + ") * 1 " + siSymbol(dim);
}

std::optional<CalibrationSpec> parseCalibration(const ConfigNode& m, const VariableScope& scope,
                                                std::vector<Diagnostic>& errors) {
  Reader r{errors, scope};
  const std::size_t before = errors.size();
  CalibrationSpec s;
  s.mark = m.mark();
  if (!m.isMap()) {
    r.err(m.mark(), "calibrate", "expected a map with 'parameters' and 'targets'");
    return std::nullopt;
  }
  r.unknownKeys(m, {"method", "parameters", "targets", "replicates", "grid", "max_evaluations"},
                "calibrate");
  if (const ConfigNode* method = m.find("method")) {
    const std::string t = method->isScalar() ? method->text() : "";
    bool found = false;
    for (auto c : {CalibrationMethod::kAuto, CalibrationMethod::kBrent, CalibrationMethod::kBobyqa,
                   CalibrationMethod::kCobyla, CalibrationMethod::kGrid})
      if (t == calibrationMethodName(c)) s.method = c, found = true;
    if (!found)
      r.err(method->mark(), "calibrate.method", "expected auto, brent, bobyqa, cobyla or grid");
  }
  if (const ConfigNode* v = m.find("replicates"))
    if (auto n = r.integer(*v, "calibrate.replicates", 1, 1000))
      s.replicates = static_cast<int>(*n);
  if (const ConfigNode* v = m.find("grid"))
    if (auto n = r.integer(*v, "calibrate.grid", 0, 100)) s.grid = static_cast<int>(*n);
  if (const ConfigNode* v = m.find("max_evaluations"))
    if (auto n = r.integer(*v, "calibrate.max_evaluations", 1, 100000))
      s.max_evaluations = static_cast<int>(*n);

  const ConfigNode* params = m.find("parameters");
  if (!params || !params->isMap() || params->entries().empty()) {
    r.err(params ? params->mark() : m.mark(), "calibrate.parameters",
          "expected a map of key: [min, max] (a node.param, materials.NAME.property or variable)");
  } else {
    for (const auto& e : params->entries())
      if (auto p = r.parameter(e)) s.parameters.push_back(std::move(*p));
  }

  const ConfigNode* targets = m.find("targets");
  if (!targets || !targets->isSequence() || targets->items().empty()) {
    r.err(targets ? targets->mark() : m.mark(), "calibrate.targets",
          "expected a list of {metric: node.metric, value: .., tolerance: .., set: {..}}");
  } else {
    std::vector<std::string> experiment_keys;  // each experiment's overrides as YAML
    for (const auto& t : targets->items()) {
      if (!t.isMap()) {
        r.err(t.mark(), "calibrate.targets", "each target is a map, got " + t.describe());
        continue;
      }
      r.unknownKeys(t, {"metric", "value", "tolerance", "set"}, "calibrate.targets");
      CalibrationTarget tg;
      tg.mark = t.mark();
      const ConfigNode* metric = t.find("metric");
      const ConfigNode* value = t.find("value");
      const ConfigNode* tol = t.find("tolerance");
      bool ok = true;
      if (!metric || !metric->isScalar() || metric->text().find('.') == std::string::npos ||
          metric->text().front() == '.' || metric->text().back() == '.') {
        r.err(metric ? metric->mark() : t.mark(), "calibrate.targets.metric",
              "expected node.metric as in metrics.json (aor.angle_of_repose_deg, say)");
        ok = false;
      } else {
        tg.metric = metric->text();
      }
      if (!value) {
        r.err(t.mark(), "calibrate.targets.value", "missing: the measured value to match");
        ok = false;
      } else if (auto v = r.bareNumber(*value, "calibrate.targets.value")) {
        tg.value = *v;
      } else {
        ok = false;
      }
      if (!tol) {
        r.err(t.mark(), "calibrate.targets.tolerance",
              "missing: how close is close enough (the measurement's own error, say)");
        ok = false;
      } else if (auto v = r.bareNumber(*tol, "calibrate.targets.tolerance")) {
        if (!(*v > 0.0) || !std::isfinite(*v)) {
          r.err(tol->mark(), "calibrate.targets.tolerance", "must be > 0");
          ok = false;
        }
        tg.tolerance = *v;
      } else {
        ok = false;
      }
      CalibrationExperiment exp;
      if (const ConfigNode* set = t.find("set")) {
        if (!set->isMap()) {
          r.err(set->mark(), "calibrate.targets.set",
                "expected a map of key: value overrides (w: 10 %, say)");
          ok = false;
        } else {
          for (const auto& e : set->entries()) {
            if (e.key == "pipeline.seed") {
              r.err(e.key_mark, "calibrate.targets.set",
                    "the seed is not an experiment's setting; 'replicates' sets the seeds");
              ok = false;
            }
            exp.set.emplace_back(e.key, e.value);
          }
        }
      }
      if (!ok) continue;
      std::string key;
      for (const auto& [k, v] : exp.set)
        key += k + "=" + emitYaml(v) + "\n";
      std::size_t idx = 0;
      while (idx < experiment_keys.size() && experiment_keys[idx] != key)
        ++idx;
      if (idx == experiment_keys.size()) {
        experiment_keys.push_back(key);
        s.experiments.push_back(std::move(exp));
      }
      tg.experiment = idx;
      s.targets.push_back(std::move(tg));
    }
    if (s.experiments.size() > 1)
      for (std::size_t i = 0; i < s.experiments.size(); ++i)
        s.experiments[i].name = "exp" + std::to_string(i + 1);
  }

  // Overrides of an experiment must not fight the parameters being fitted.
  for (const auto& exp : s.experiments)
    for (const auto& [k, v] : exp.set)
      for (const auto& p : s.parameters)
        if (k == p.key)
          r.err(v.mark(), "calibrate.targets.set",
                "'" + k + "' is a parameter being fitted; an experiment cannot also set it");

  const std::size_t n = s.parameters.size();
  if (errors.size() == before && n > 0) {
    const CalibrationMethod local = s.localMethod();
    if (local == CalibrationMethod::kBrent && n != 1)
      r.err(m.find("method")->mark(), "calibrate.method",
            "brent fits one parameter; with " + std::to_string(n) + " use bobyqa or cobyla");
    if (local == CalibrationMethod::kBobyqa && n < 2)
      r.err(m.find("method")->mark(), "calibrate.method",
            "bobyqa needs at least two parameters; for one use brent (or auto)");
    if (local == CalibrationMethod::kGrid && s.grid < 1)
      r.err(m.find("method")->mark(), "calibrate.method",
            "method grid needs grid: N points per parameter (N >= 1)");
    double points = 1.0;
    for (std::size_t k = 0; k < n; ++k)
      points *= s.grid;
    const double room =
        local == CalibrationMethod::kGrid ? s.max_evaluations : s.max_evaluations - 1;
    if (s.grid > 0 && points > room)
      r.err(m.find("grid") ? m.find("grid")->mark() : m.mark(), "calibrate.grid",
            "the grid has " + std::to_string(static_cast<long long>(points)) +
                " evaluations, more than max_evaluations (" + std::to_string(s.max_evaluations) +
                ") leaves" + (local == CalibrationMethod::kGrid ? "" : " before the optimiser"));
  }
  if (errors.size() != before) return std::nullopt;
  return s;
}

}  // namespace powderbed
