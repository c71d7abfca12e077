#include "powderbed/calibrator.hpp"

#include <algorithm>
#include <boost/math/tools/minima.hpp>
#include <boost/math/tools/roots.hpp>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <map>
#include <nlopt.hpp>
#include <set>

#include "powderbed/cli.hpp"
#include "powderbed/interrupt.hpp"
#include "powderbed/json.hpp"
#include "powderbed/output_file.hpp"
#include "sweep_parts.hpp"

namespace powderbed {

namespace fs = std::filesystem;

namespace {

ConfigNode innerRoot(const PipelineSpec& spec) {
  ConfigNode root = spec.root;
  auto& entries = root.entries();
  entries.erase(std::remove_if(entries.begin(), entries.end(),
                               [](const ConfigNode::Entry& e) { return e.key == "calibrate"; }),
                entries.end());
  return root;
}

// The file with the parameters at x: what fitted_materials.yaml is made from.
ConfigNode rootAt(const PipelineSpec& spec, const std::vector<double>& x) {
  const CalibrationSpec& c = *spec.calibrate;
  ConfigNode root = innerRoot(spec);
  for (std::size_t k = 0; k < c.parameters.size(); ++k) {
    const CalibrationParameter& p = c.parameters[k];
    applyOverride(root, p.key, ConfigNode::scalar(calibrationValueText(x[k], p.dim), p.mark),
                  p.mark);
  }
  return root;
}

std::string fixed(double v, int digits = 6) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

std::string exact(double v) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

struct TargetStat {
  double mean = 0.0, se = 0.0;
  int n = 0;
};

struct Evaluation {
  int index = 0;  // 1-based, the folder's number
  std::string stage;
  std::vector<double> x;
  std::vector<TargetStat> stats;
  double objective = 0.0;
  bool within = false;
  double wall_s = 0.0;
};

// Ends a local search from inside its objective (converged, budget spent, or a failure
// kept in `failure`).
struct StopSearch {};

class Calibrator {
 public:
  Calibrator(const PipelineSpec& spec, const ModuleRegistry& registry, const RunOptions& options,
             const MpiWorld& world)
      : spec_(spec), c_(*spec.calibrate), registry_(registry), options_(options), world_(world) {}

  RunResult run();

 private:
  const PipelineSpec& spec_;
  const CalibrationSpec& c_;
  const ModuleRegistry& registry_;
  const RunOptions& options_;
  const MpiWorld& world_;
  std::vector<Evaluation> evals_;
  std::string stop_reason_;
  // A failure inside a local search: rethrown once the optimiser has returned.
  std::exception_ptr failure_;
  bool metric_names_checked_ = false;

  Logger& log() { return *options_.logger; }
  bool rank0() const { return world_.rank == 0; }
  std::size_t n() const { return c_.parameters.size(); }

  std::vector<double> fromUnit(const std::vector<double>& u) const {
    std::vector<double> x(n());
    for (std::size_t k = 0; k < n(); ++k) {
      const auto& p = c_.parameters[k];
      x[k] = p.min + std::clamp(u[k], 0.0, 1.0) * (p.max - p.min);
    }
    return x;
  }
  std::vector<double> toUnit(const std::vector<double>& x) const {
    std::vector<double> u(n());
    for (std::size_t k = 0; k < n(); ++k) {
      const auto& p = c_.parameters[k];
      u[k] = (x[k] - p.min) / (p.max - p.min);
    }
    return u;
  }

  // The experiment of case k of a batch: calibrationCases() lays out every point's
  // cases experiment by experiment, `replicates` seeds each.
  std::size_t experimentOf(std::size_t k) const {
    const std::size_t reps = static_cast<std::size_t>(c_.replicates);
    return (k % (c_.experiments.size() * reps)) / reps;
  }

  bool budgetLeft() const { return static_cast<int>(evals_.size()) < c_.max_evaluations; }
  const Evaluation* best() const;
  const Evaluation* firstWithin() const {
    for (const auto& e : evals_)
      if (e.within) return &e;
    return nullptr;
  }

  // Runs the points as one batch of cases (every point's experiments and replicates side
  // by side); returns the evaluations' indices in evals_.
  std::vector<std::size_t> evaluate(const std::vector<std::vector<double>>& points,
                                    const std::string& stage);
  // The objective of one point, for a local search: an earlier evaluation at exactly the
  // same point is reused. Throws StopSearch when the search must end.
  double objective(const std::vector<double>& x, const std::string& stage);
  const Evaluation& evaluationAt(const std::vector<double>& x, const std::string& stage);
  // One parameter, one target: the bracket (in unit coordinates) of two evaluations
  // whose metric lies on either side of the target, adjacent in the parameter.
  bool bracket(double& a, double& b, double& ga, double& gb) const;
  void checkMetricNames(const std::vector<SweepCase>& cases,
                        const std::vector<std::optional<RunResult>>& results);
  std::string describe(const Evaluation& e) const;

  void gridStage();
  void brentStage();
  void nloptStage(CalibrationMethod method);

  void writeCsv() const;
  void writeFiles(const RunResult& result) const;
};

const Evaluation* Calibrator::best() const {
  if (const Evaluation* w = firstWithin()) return w;
  const Evaluation* b = nullptr;
  for (const auto& e : evals_)
    if (!b || e.objective < b->objective) b = &e;
  return b;
}

std::string Calibrator::describe(const Evaluation& e) const {
  std::string s = "evaluation " + std::to_string(e.index) + " (" + e.stage + "):";
  for (std::size_t k = 0; k < n(); ++k)
    s += " " + c_.parameters[k].key + " = " + fixed(e.x[k]);
  s += " ->";
  for (std::size_t t = 0; t < c_.targets.size(); ++t) {
    const auto& tg = c_.targets[t];
    const auto& exp = c_.experiments[tg.experiment];
    s += " " + tg.metric + (exp.name.empty() ? "" : "[" + exp.name + "]") + " " +
         fixed(e.stats[t].mean, 4) + " +- " + fixed(e.stats[t].se, 2) + " (target " +
         fixed(tg.value, 4) + " +- " + fixed(tg.tolerance, 2) + ")";
  }
  s += "; objective " + fixed(e.objective, 4) + (e.within ? ", within the targets" : "");
  return s;
}

void Calibrator::checkMetricNames(const std::vector<SweepCase>& cases,
                                  const std::vector<std::optional<RunResult>>& results) {
  if (metric_names_checked_) return;
  metric_names_checked_ = true;
  for (const auto& tg : c_.targets) {
    // The first finished case of the target's experiment tells what the pipeline gives.
    for (std::size_t i = 0; i < cases.size(); ++i) {
      if (!results[i] || results[i]->status != RunResult::Status::kOk) continue;
      if (experimentOf(i) != tg.experiment) continue;
      const std::string node = tg.metric.substr(0, tg.metric.rfind('.'));
      std::string names;
      bool found = false;
      for (const auto& m : results[i]->metrics) {
        if (m.node + "." + m.metric.name == tg.metric) found = true;
        if (m.node == node) names += (names.empty() ? "" : ", ") + m.metric.name;
      }
      if (found) break;
      throw ConfigError(tg.mark, "", "calibrate.targets.metric",
                        "the pipeline produces no metric '" + tg.metric + "'" +
                            (names.empty() ? " (node '" + node + "' recorded no metrics)"
                                           : "; node '" + node + "' gives " + names));
    }
  }
}

std::vector<std::size_t> Calibrator::evaluate(const std::vector<std::vector<double>>& points,
                                              const std::string& stage) {
  std::vector<SweepCase> cases;
  std::vector<std::size_t> first_case;
  for (std::size_t i = 0; i < points.size(); ++i) {
    char folder[32];
    std::snprintf(folder, sizeof folder, "eval_%03zu", evals_.size() + i + 1);
    first_case.push_back(cases.size());
    auto more = calibrationCases(spec_, points[i], folder);
    cases.insert(cases.end(), std::make_move_iterator(more.begin()),
                 std::make_move_iterator(more.end()));
  }
  first_case.push_back(cases.size());
  const auto results = sweep_detail::runCasesOverRanks(cases, registry_, options_, world_, nullptr);
  for (std::size_t i = 0; i < cases.size(); ++i) {
    if (!results[i]) throw Interrupted{"in calibration"};
    if (results[i]->status == RunResult::Status::kInterrupted) throw Interrupted{"in calibration"};
    if (results[i]->status == RunResult::Status::kFailed) {
      RunResult r = *results[i];
      r.message = cases[i].name + ": " + r.message;
      throw r;
    }
  }
  checkMetricNames(cases, results);

  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < points.size(); ++i) {
    Evaluation e;
    e.index = static_cast<int>(evals_.size()) + 1;
    e.stage = stage;
    e.x = points[i];
    double sum = 0.0;
    for (const auto& tg : c_.targets) {
      std::vector<double> v;
      for (std::size_t k = first_case[i]; k < first_case[i + 1]; ++k) {
        if (experimentOf(k) != tg.experiment) continue;
        for (const auto& m : results[k]->metrics)
          if (m.node + "." + m.metric.name == tg.metric) v.push_back(m.metric.value);
      }
      TargetStat st;
      st.n = static_cast<int>(v.size());
      for (double a : v)
        st.mean += a / st.n;
      double ss = 0.0;
      for (double a : v)
        ss += (a - st.mean) * (a - st.mean);
      st.se = st.n > 1 ? std::sqrt(ss / (st.n - 1) / st.n) : 0.0;
      e.stats.push_back(st);
      const double d = (st.mean - tg.value) / tg.tolerance;
      sum += d * d;
    }
    e.objective = sum / static_cast<double>(c_.targets.size());
    e.within = true;
    for (std::size_t t = 0; t < c_.targets.size(); ++t)
      e.within = e.within && std::abs(e.stats[t].mean - c_.targets[t].value) <=
                                 std::max(c_.targets[t].tolerance, e.stats[t].se);
    for (std::size_t k = first_case[i]; k < first_case[i + 1]; ++k)
      for (const auto& [node, seconds] : results[k]->wall_times)
        e.wall_s += seconds;
    evals_.push_back(e);
    out.push_back(evals_.size() - 1);
    log().info("calibrate", describe(evals_.back()));
  }
  writeCsv();
  return out;
}

const Evaluation& Calibrator::evaluationAt(const std::vector<double>& x, const std::string& stage) {
  // Boost's Brent starts at the end of its bracket, a grid point already run: a point
  // within 1e-9 of the range of one evaluated is that point.
  for (const auto& e : evals_) {
    bool same = true;
    for (std::size_t k = 0; k < n(); ++k)
      same =
          same && std::abs(e.x[k] - x[k]) <= 1e-9 * (c_.parameters[k].max - c_.parameters[k].min);
    if (same) return e;
  }
  if (!budgetLeft()) {
    stop_reason_ = "the evaluation budget (" + std::to_string(c_.max_evaluations) + ") is spent";
    throw StopSearch{};
  }
  const Evaluation& e = evals_[evaluate({x}, stage).front()];
  if (e.within) {
    stop_reason_ = "every target is within its tolerance or replicate error";
    throw StopSearch{};
  }
  return e;
}

double Calibrator::objective(const std::vector<double>& x, const std::string& stage) {
  return evaluationAt(x, stage).objective;
}

void Calibrator::gridStage() {
  const int g = c_.grid;
  std::size_t total = 1;
  for (std::size_t k = 0; k < n(); ++k)
    total *= static_cast<std::size_t>(g);
  std::vector<std::vector<double>> points;
  for (std::size_t i = 0; i < total; ++i) {
    std::vector<double> u(n());
    std::size_t rest = i;
    for (std::size_t k = n(); k-- > 0;) {
      u[k] = (static_cast<double>(rest % g) + 0.5) / g;  // cell centres
      rest /= g;
    }
    points.push_back(fromUnit(u));
  }
  log().info("calibrate", "coarse grid: " + std::to_string(total) + " evaluation(s), " +
                              std::to_string(g) + " per parameter");
  evaluate(points, "grid");
  if (firstWithin()) stop_reason_ = "every target is within its tolerance or replicate error";
}

bool Calibrator::bracket(double& a, double& b, double& ga, double& gb) const {
  std::vector<const Evaluation*> sorted;
  for (const auto& e : evals_)
    sorted.push_back(&e);
  std::sort(sorted.begin(), sorted.end(),
            [](const Evaluation* l, const Evaluation* r) { return l->x[0] < r->x[0]; });
  const double target = c_.targets.front().value;
  // Of the adjacent pairs that straddle the target, the one with the best point.
  double best_j = HUGE_VAL;
  for (std::size_t k = 0; k + 1 < sorted.size(); ++k) {
    const double g0 = sorted[k]->stats[0].mean - target, g1 = sorted[k + 1]->stats[0].mean - target;
    if (g0 * g1 > 0.0) continue;
    const double j = std::min(sorted[k]->objective, sorted[k + 1]->objective);
    if (j >= best_j) continue;
    best_j = j;
    a = toUnit(sorted[k]->x).front(), b = toUnit(sorted[k + 1]->x).front();
    ga = g0, gb = g1;
  }
  return best_j < HUGE_VAL;
}

void Calibrator::brentStage() {
  const auto& p = c_.parameters.front();
  try {
    if (c_.targets.size() == 1) {
      // Matching one metric is finding the root of (metric - target). The ends of the
      // range are run first when there is no grid to find the bracket in.
      if (evals_.size() < 2) {
        std::vector<std::vector<double>> ends;
        for (double u : {0.0, 1.0}) {
          bool have = false;
          for (const auto& e : evals_)
            have = have || toUnit(e.x).front() == u;
          if (!have) ends.push_back(fromUnit({u}));
        }
        if (static_cast<int>(evals_.size() + ends.size()) > c_.max_evaluations) {
          stop_reason_ =
              "the evaluation budget (" + std::to_string(c_.max_evaluations) + ") is spent";
          return;
        }
        evaluate(ends, "bracket");
        if (firstWithin()) {
          stop_reason_ = "every target is within its tolerance or replicate error";
          return;
        }
      }
      double a = 0, b = 1, ga = 0, gb = 0;
      if (bracket(a, b, ga, gb)) {
        const double target = c_.targets.front().value;
        log().info("calibrate", "TOMS 748 root finding (Boost.Math, Brent's successor) on " +
                                    p.key + " in [" + fixed(fromUnit({a}).front()) + ", " +
                                    fixed(fromUnit({b}).front()) + "]");
        std::uintmax_t iterations = static_cast<std::uintmax_t>(c_.max_evaluations);
        boost::math::tools::toms748_solve(
            [&](double u) { return evaluationAt(fromUnit({u}), "toms748").stats[0].mean - target; },
            a, b, ga, gb, [](double l, double r) { return std::abs(r - l) < 1e-9; }, iterations);
        if (stop_reason_.empty())
          stop_reason_ =
              "the bracket closed: the metric crosses its target there, but not "
              "within the tolerance (raise the replicates)";
        return;
      }
      log().info("calibrate",
                 "no two evaluations lie on either side of the target: minimising "
                 "the distance to it instead");
    }
    double a = 0.0, b = 1.0;
    if (c_.grid > 0 && !evals_.empty()) {
      // The grid's best cell and its neighbours.
      const double u = toUnit(best()->x).front();
      a = std::max(0.0, u - 1.0 / c_.grid);
      b = std::min(1.0, u + 1.0 / c_.grid);
    }
    log().info("calibrate", "Brent's minimisation (Boost.Math) on " + p.key + " in [" +
                                fixed(fromUnit({a}).front()) + ", " + fixed(fromUnit({b}).front()) +
                                "]");
    std::uintmax_t iterations = static_cast<std::uintmax_t>(c_.max_evaluations);
    boost::math::tools::brent_find_minima(
        [&](double u) { return objective(fromUnit({u}), "brent"); }, a, b,
        std::numeric_limits<double>::digits / 2, iterations);
    if (stop_reason_.empty()) stop_reason_ = "Brent's method converged";
  } catch (const StopSearch&) {
  }
}

void Calibrator::nloptStage(CalibrationMethod method) {
  const bool bobyqa = method == CalibrationMethod::kBobyqa;
  nlopt::opt opt(bobyqa ? nlopt::LN_BOBYQA : nlopt::LN_COBYLA, static_cast<unsigned>(n()));
  opt.set_lower_bounds(std::vector<double>(n(), 0.0));
  opt.set_upper_bounds(std::vector<double>(n(), 1.0));
  std::vector<double> u(n(), 0.5);
  bool all_start = true;
  for (const auto& p : c_.parameters)
    all_start = all_start && p.start.has_value();
  if (all_start) {
    std::vector<double> x;
    for (const auto& p : c_.parameters)
      x.push_back(*p.start);
    u = toUnit(x);
  } else if (!evals_.empty()) {
    u = toUnit(best()->x);
  }
  // A first step of half a grid cell (a quarter of the range without a grid), kept inside
  // the bounds as BOBYQA requires.
  std::vector<double> step(n(), c_.grid > 0 ? 0.5 / c_.grid : 0.25);
  for (std::size_t k = 0; k < n(); ++k)
    step[k] = std::max(1e-3, std::min({step[k], u[k], 1.0 - u[k]}));
  opt.set_initial_step(step);
  opt.set_xtol_abs(1e-4);
  opt.set_maxeval(std::max(1, c_.max_evaluations - static_cast<int>(evals_.size()) + 1));
  const std::string stage = bobyqa ? "bobyqa" : "cobyla";
  opt.set_min_objective(
      [](const std::vector<double>& uu, std::vector<double>&, void* self) -> double {
        auto* me = static_cast<Calibrator*>(self);
        try {
          return me->objective(me->fromUnit(uu), me->c_.localMethod() == CalibrationMethod::kBobyqa
                                                     ? "bobyqa"
                                                     : "cobyla");
        } catch (const StopSearch&) {
          throw nlopt::forced_stop();
        } catch (...) {
          me->failure_ = std::current_exception();
          throw nlopt::forced_stop();
        }
      },
      this);
  log().info(
      "calibrate", "NLopt " + std::string(bobyqa ? "BOBYQA" : "COBYLA") + " from" + [&] {
        std::string s;
        const auto x = fromUnit(u);
        for (std::size_t k = 0; k < n(); ++k)
          s += " " + c_.parameters[k].key + " = " + fixed(x[k]);
        return s;
      }());
  double f = 0.0;
  try {
    const nlopt::result r = opt.optimize(u, f);
    if (stop_reason_.empty())
      stop_reason_ =
          r == nlopt::MAXEVAL_REACHED
              ? "the evaluation budget (" + std::to_string(c_.max_evaluations) + ") is spent"
              : "NLopt " + stage + " converged (code " + std::to_string(r) + ")";
  } catch (const nlopt::forced_stop&) {
  } catch (const nlopt::roundoff_limited&) {
    if (stop_reason_.empty()) stop_reason_ = "NLopt " + stage + " stopped at its round-off limit";
  }
  if (failure_) std::rethrow_exception(failure_);
}

void Calibrator::writeCsv() const {
  if (!rank0()) return;
  std::string csv = "evaluation,stage";
  for (const auto& p : c_.parameters)
    csv += "," + csvField(p.key + " [" + siSymbol(p.dim) + "]");
  for (std::size_t t = 0; t < c_.targets.size(); ++t) {
    const auto& tg = c_.targets[t];
    const std::string& exp = c_.experiments[tg.experiment].name;
    const std::string name = tg.metric + (exp.empty() ? "" : "[" + exp + "]");
    csv += "," + csvField(name + " mean") + "," + csvField(name + " se") + "," +
           csvField(name + " target") + "," + csvField(name + " tolerance");
  }
  csv += ",objective,within,wall_time [s],commit\n";
  for (const auto& e : evals_) {
    csv += std::to_string(e.index) + "," + e.stage;
    for (double v : e.x)
      csv += "," + exact(v);
    for (std::size_t t = 0; t < c_.targets.size(); ++t)
      csv += "," + exact(e.stats[t].mean) + "," + exact(e.stats[t].se) + "," +
             exact(c_.targets[t].value) + "," + exact(c_.targets[t].tolerance);
    csv += "," + exact(e.objective) + "," + (e.within ? "1" : "0") + "," + fixed(e.wall_s, 4) +
           "," + csvField(commitString()) + "\n";
  }
  writeFileAtomically(options_.run_dir / "calibration.csv", csv);
}

void Calibrator::writeFiles(const RunResult& result) const {
  if (!rank0()) return;
  writeCsv();
  Json j = Json::object();
  j["pipeline"] = spec_.name;
  j["status"] = result.status == RunResult::Status::kOk       ? "ok"
                : result.status == RunResult::Status::kFailed ? "failed"
                                                              : "interrupted";
  if (!result.message.empty()) j["message"] = result.message;
  j["seed"] = static_cast<long long>(spec_.seed);
  j["commit"] = commitString();
  Json& cal = j["calibration"];
  cal = Json::object();
  cal["method"] = calibrationMethodName(c_.localMethod());
  cal["replicates"] = static_cast<long long>(c_.replicates);
  cal["evaluations"] = static_cast<long long>(evals_.size());
  cal["stop"] = stop_reason_;
  const Evaluation* b = best();
  if (b) {
    cal["best_evaluation"] = static_cast<long long>(b->index);
    cal["within"] = b->within;
    cal["objective"] = b->objective;
    Json& ps = cal["parameters"];
    ps = Json::object();
    for (std::size_t k = 0; k < n(); ++k) {
      Json& p = ps[c_.parameters[k].key];
      p["value"] = b->x[k];
      p["unit"] = siSymbol(c_.parameters[k].dim);
      p["min"] = c_.parameters[k].min;
      p["max"] = c_.parameters[k].max;
    }
    Json& ts = cal["targets"];
    ts = Json::array();
    for (std::size_t t = 0; t < c_.targets.size(); ++t) {
      const auto& tg = c_.targets[t];
      Json one = Json::object();
      one["metric"] = tg.metric;
      one["experiment"] = c_.experiments[tg.experiment].name;
      one["target"] = tg.value;
      one["tolerance"] = tg.tolerance;
      one["mean"] = b->stats[t].mean;
      one["se"] = b->stats[t].se;
      ts.push(one);
    }
  }
  double wall = 0.0;
  for (const auto& e : evals_)
    wall += e.wall_s;
  j["wall_time_s"] = Json::object();
  j["wall_time_s"]["cases"] = wall;
  writeFileAtomically(options_.run_dir / "metrics.json", j.dump() + "\n");
  if (!b) return;

  // The fitted file: every material of the pipeline at the best values, in full, so that
  // a later pipeline reads it with `materials: {include: fitted_materials.yaml}`.
  const PipelineSpec fitted = parsePipeline(rootAt(spec_, b->x), spec_.file);
  std::vector<Diagnostic> errors;
  const MaterialTable table = buildMaterials(fitted, errors);
  std::string y =
      "# Fitted by powderbed (pipeline " + spec_.name + ", " + commitString() + "): evaluation " +
      std::to_string(b->index) + " of " + std::to_string(evals_.size()) + ", " +
      (b->within ? "within the targets" : "the closest to the targets") +
      ".\n# A later pipeline reads it with: materials: {include: " + "fitted_materials.yaml}\n";
  for (std::size_t k = 0; k < n(); ++k)
    y += "#   " + c_.parameters[k].key + " = " + exact(b->x[k]) +
         (c_.parameters[k].dim.dimensionless() ? "" : " " + siSymbol(c_.parameters[k].dim)) + "\n";
  y += "materials:\n";
  const ConfigNode* mats = fitted.root.find("materials");
  if (mats && mats->isMap())
    for (const auto& e : mats->entries()) {
      if (e.key == "include") continue;
      const std::int32_t id = table.find(e.key);
      if (id < 0) continue;
      const Material& m = table[id];
      y += "  " + m.name + ":\n";
      y += "    density: " + formatQuantity(m.density, UnitKind::kDensity) + "\n";
      y += "    youngs_modulus: " + formatQuantity(m.youngs_modulus, UnitKind::kPressure) + "\n";
      y += "    poisson_ratio: " + exact(m.poisson_ratio) + "\n";
      y += "    restitution: " + exact(m.restitution) + "\n";
      y += "    friction: " + exact(m.friction) + "\n";
      y += "    surface_energy: " + formatQuantity(m.surface_energy, UnitKind::kSurfaceEnergy) +
           "\n";
      y += "    rolling_friction: " + exact(m.rolling_friction) + "\n";
    }
  writeFileAtomically(options_.run_dir / "fitted_materials.yaml", y);
}

RunResult Calibrator::run() {
  RunResult result;
  if (rank0())
    writeFileAtomically(
        options_.run_dir / "config.resolved.yaml",
        "# " + spec_.name + " calibration: the file as run\n" + emitYaml(spec_.root));
  const std::size_t runs = c_.experiments.size() * static_cast<std::size_t>(c_.replicates);
  log().info(
      "calibrate",
      std::to_string(n()) + " parameter(s), " + std::to_string(c_.targets.size()) + " target(s), " +
          std::to_string(runs) + " run(s) per evaluation (" +
          std::to_string(c_.experiments.size()) + " experiment(s) x " +
          std::to_string(c_.replicates) + " seed(s)), at most " +
          std::to_string(c_.max_evaluations) + " evaluations; method " +
          calibrationMethodName(c_.localMethod()) +
          (c_.grid > 0 ? " after a grid of " + std::to_string(c_.grid) + " per parameter" : ""));
  try {
    if (c_.grid > 0) gridStage();
    if (stop_reason_.empty()) {
      switch (c_.localMethod()) {
        case CalibrationMethod::kGrid:
          stop_reason_ = "the grid is done (method grid)";
          break;
        case CalibrationMethod::kBrent:
          brentStage();
          break;
        default:
          nloptStage(c_.localMethod());
      }
    }
  } catch (const Interrupted& i) {
    result.status = RunResult::Status::kInterrupted;
    result.message = std::string("interrupted ") + (i.where ? i.where : "");
    stop_reason_ = "interrupted";
  } catch (const RunResult& failed) {
    result = failed;
    result.metrics.clear();
    result.wall_times.clear();
    stop_reason_ = "an inner run failed";
  } catch (const ConfigError& e) {
    result.status = RunResult::Status::kFailed;
    result.bad_input = true;
    result.message = e.diagnostics().empty() ? e.what() : e.diagnostics().front().str();
    stop_reason_ = "bad input";
  }
  if (const Evaluation* b = best(); b && result.status == RunResult::Status::kOk) {
    log().info("calibrate", "stopped: " + stop_reason_ + "; best: " + describe(*b));
    if (!b->within)
      log().warn("calibrate",
                 "no evaluation met every target; fitted_materials.yaml holds "
                 "the closest (widen the bounds, raise max_evaluations or the "
                 "replicates)");
    for (std::size_t k = 0; k < n(); ++k)
      result.metrics.push_back(
          {"calibrate", -1, {c_.parameters[k].key, b->x[k], siSymbol(c_.parameters[k].dim)}});
  }
  try {
    writeFiles(result);
  } catch (const std::exception& e) {
    result.status = RunResult::Status::kFailed;
    result.message = result.message.empty() ? e.what() : result.message + "; and " + e.what();
  }
  if (rank0() && !evals_.empty()) sweep_detail::finish(registry_, options_);
  return result;
}

}  // namespace

std::vector<SweepCase> calibrationCases(const PipelineSpec& spec, const std::vector<double>& x,
                                        const std::string& folder) {
  const CalibrationSpec& c = *spec.calibrate;
  const ConfigNode at = rootAt(spec, x);
  std::vector<SweepCase> cases;
  for (const auto& exp : c.experiments) {
    ConfigNode root = at;
    for (const auto& [key, value] : exp.set)
      applyOverride(root, key, value, value.mark());
    for (int r = 0; r < c.replicates; ++r) {
      const std::uint64_t seed = spec.seed + static_cast<std::uint64_t>(r);
      ConfigNode one = root;
      applyOverride(one, "pipeline.seed", ConfigNode::scalar(std::to_string(seed), c.mark), c.mark);
      SweepCase sc;
      sc.name =
          folder + "/" + (exp.name.empty() ? "" : exp.name + "_") + "seed" + std::to_string(seed);
      for (std::size_t k = 0; k < c.parameters.size(); ++k)
        sc.values.emplace_back(c.parameters[k].key, exact(x[k]));
      for (const auto& [key, value] : exp.set)
        sc.values.emplace_back(key, value.isScalar() ? value.text() : emitYaml(value));
      sc.values.emplace_back("pipeline.seed", std::to_string(seed));
      sc.spec = parsePipeline(one, spec.file);
      sc.spec.name = spec.name;
      cases.push_back(std::move(sc));
    }
  }
  return cases;
}

std::vector<Diagnostic> validateCalibration(const PipelineSpec& spec,
                                            const ModuleRegistry& registry) {
  std::vector<Diagnostic> errors;
  const CalibrationSpec& c = *spec.calibrate;
  std::set<std::string> seen;
  auto add = [&](Diagnostic d, const std::string& where) {
    if (!seen.insert(d.str()).second) return;
    d.message += where;
    errors.push_back(std::move(d));
  };
  // Both ends of every bound: a value outside a parameter's allowed range is found now.
  std::vector<double> lo, hi;
  for (const auto& p : c.parameters)
    lo.push_back(p.min), hi.push_back(p.max);
  for (const auto* x : {&lo, &hi}) {
    try {
      const std::string first_seed = "seed" + std::to_string(spec.seed);
      for (const auto& sc : calibrationCases(spec, *x, "check")) {
        // One replicate per experiment: the seeds change nothing validation sees.
        if (sc.name.size() < first_seed.size() ||
            sc.name.compare(sc.name.size() - first_seed.size(), first_seed.size(), first_seed))
          continue;
        for (auto& d : validatePipeline(sc.spec, registry))
          add(d,
              std::string(" (calibration parameters at their ") + (x == &lo ? "min" : "max") + ")");
      }
    } catch (const ConfigError& e) {
      for (const auto& d : e.diagnostics())
        add(d, "");
    }
  }
  for (const auto& tg : c.targets) {
    const std::string node = tg.metric.substr(0, tg.metric.rfind('.'));
    const std::string top = node.substr(0, node.find('/'));
    bool found = false;
    for (const auto& nd : spec.nodes)
      found = found || nd.name == top;
    if (!found)
      add({tg.mark, "", "calibrate.targets.metric",
           "'" + tg.metric + "' names no node of the pipeline (node.metric, as in metrics.json)"},
          "");
  }
  return errors;
}

RunResult runCalibration(const PipelineSpec& spec, const ModuleRegistry& registry,
                         const RunOptions& options, const MpiWorld& world) {
  Calibrator cal(spec, registry, options, world);
  return cal.run();
}

}  // namespace powderbed
