// The `dem` module: runs the engine on a pipeline's particles or bed until a time or a
// kinetic-energy or particle-speed threshold, writing bed snapshots (HDF5) and a time series (CSV).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>

#include "bed_io/bed_io.hpp"
#include "dem/contact_params.hpp"
#include "dem/dem_module.hpp"
#include "dem/engine.hpp"
#include "dem/settle_rule.hpp"
#include "dem/step_driver.hpp"
#include "dem/time_step_params.hpp"
#include "powderbed/interrupt.hpp"
#include "powderbed/param_table.hpp"

namespace powderbed {
namespace {

using dem::Engine;
using dem::EngineSettings;
using dem::WallSpec;

// A wall as the config gives it: its material by name, found when the node runs.
struct WallEntry {
  WallSpec spec;
  std::string material;
};

ParamTable<WallEntry> wallTable() {
  using Shape = WallSpec::Shape;
  auto spec = [](auto member) {
    return [member](WallEntry & w) -> auto& {
      return std::invoke(member, w.spec);
    };
  };
  ParamTable<WallEntry> t;
  t.add(param::string("name", "wall name (used in the time series columns)").def("wall"),
        spec(&WallSpec::name));
  t.add(param::choice("shape", {"plane", "box", "cylinder"}, "wall shape").def("plane"),
        spec(&WallSpec::shape), {Shape::kPlane, Shape::kBox, Shape::kCylinder});
  t.add(param::string("material", "material name").def("steel_316L").material(),
        &WallEntry::material);
  t.add(param::vector3("position", UnitKind::kLength,
                       "plane: a point on it; box: its centre; cylinder: a point on its axis")
            .def("[0 um, 0 um, 0 um]"),
        spec(&WallSpec::position));
  t.add(param::vector3("direction", UnitKind::kDimensionless,
                       "plane: normal towards the particles; cylinder: axis")
            .def("[0, 0, 1]"),
        spec(&WallSpec::direction));
  t.add(
      param::vector3("half_extent", UnitKind::kLength, "box: half sizes").def("[0 um, 0 um, 0 um]"),
      spec(&WallSpec::half_extent));
  t.add(param::real("radius", UnitKind::kLength, "cylinder radius").def("0 um").nonNegative(),
        spec(&WallSpec::radius));
  t.add(param::real("half_length", UnitKind::kLength, "cylinder half length (0: infinite)")
            .def("0 um")
            .nonNegative(),
        spec(&WallSpec::half_length));
  t.add(param::boolean("inside", "cylinder: particles are inside a hollow tube").def("false"),
        spec(&WallSpec::inside));
  t.add(param::vector3("velocity", UnitKind::kVelocity, "prescribed translation")
            .def("[0 m/s, 0 m/s, 0 m/s]"),
        spec(&WallSpec::velocity));
  t.add(param::vector3("angular_velocity", UnitKind::kAngularVelocity,
                       "prescribed rotation about its position")
            .def("[0 rad/s, 0 rad/s, 0 rad/s]"),
        spec(&WallSpec::angular_velocity));
  return t;
}

struct DemConfig {
  EngineSettings engine;
  std::vector<WallEntry> walls;
  double duration = 0.0, output_interval = 0.0, ke_threshold = -1.0, min_duration = 0.0;
  bool ke_translational = false;  // ke_energy: translational
  double speed_threshold = -1.0;
  bool speed_mean = false;  // speed_measure: mean
  bool speed_leave_out_rolling = true;  // speed_rolling: leave_out
  bool snapshots = true;
  double checkpoint_interval = 600.0;
};

class DemModule final : public Module {
 public:
  explicit DemModule(DemConfig c) : c_(std::move(c)) {}

  void run(RunContext& ctx, PortData& io) override {
    const auto input = io.bedInput("particles");
    BodyStore bodies = input->bodies;
    // A bed that carries the engine's state goes on from it: bit for bit when the bodies,
    // walls and time step are the same, else with its contact history (engine.hpp).
    const EngineState* resume = input->engine_state.get();
    MaterialTable& mats = ctx.materials();
    std::vector<WallSpec> walls;
    for (const WallEntry& w : c_.walls) {
      walls.push_back(w.spec);
      walls.back().material = mats.find(w.material);
      if (walls.back().material < 0)
        throw std::runtime_error("wall '" + w.spec.name + "': unknown material '" + w.material +
                                 "'");
    }
    EngineSettings s = c_.engine;
    s.threads = ctx.threads();
    // On --resume, the checkpoint this node left: the engine goes on from it exactly.
    dem::StepDriver driver(ctx, mats, "dem", c_.checkpoint_interval);
    const std::optional<dem::Checkpoint> ck = driver.resumeFrom();
    const std::unique_ptr<Engine> engine =
        driver.makeEngine(ck, std::move(bodies), resume, s, walls, "domain_max");
    Engine& eng = *engine;
    ctx.info("dt " + formatQuantity(eng.dt(), UnitKind::kTime) + " (stable estimate " +
             formatQuantity(dem::ruleTimeStep(eng.bodies(), mats, s.dt_rule, s.dt_fraction),
                            UnitKind::kTime) +
             "), " + std::to_string(eng.bodies().size()) + " bodies, " +
             std::to_string(eng.wallCount()) + " walls" +
             (!resume                ? ""
              : eng.resumedExactly() ? "; going on exactly from the input bed's state at t = " +
                                           formatQuantity(eng.time(), UnitKind::kTime)
                                     : "; the input bed's contact history carried over"));

    // The time series: one row per output interval.
    const auto series = std::make_shared<TimeSeriesProduct>();
    series->names = {"time", "kinetic_energy", "coordination_number", "contacts"};
    series->units = {"s", "J", "1", "1"};
    // Wall loads: means over every step of the output interval, and the peak |F|.
    std::vector<int> wall_loads;
    for (std::size_t w = 0; w < eng.wallCount(); ++w) {
      wall_loads.push_back(eng.watchLoads({w}));
      for (const char* q : {"fx", "fy", "fz", "tx", "ty", "tz", "f_peak"}) {
        series->names.push_back(eng.wall(w).name + "_" + q);
        series->units.push_back(q[0] == 'f' ? "N" : "N m");
      }
    }
    series->columns.assign(series->names.size(), {});
    const auto dir = ctx.nodeDir();
    std::ofstream csv(dir / "timeseries.csv");
    for (std::size_t k = 0; k < series->names.size(); ++k)
      csv << (k ? "," : "") << series->names[k] << " [" << series->units[k] << "]";
    csv << "\n";
    int snapshot_index = 0;
    auto writeRow = [&](const std::vector<double>& row) { dem::appendRow(*series, csv, row); };
    auto record = [&]() {
      std::vector<double> row = {eng.time(), eng.kineticEnergy(), eng.coordinationNumber(),
                                 static_cast<double>(eng.contactCount())};
      for (std::size_t w = 0; w < eng.wallCount(); ++w) {
        const Engine::Loads L = eng.loads(wall_loads[w]);
        row.insert(row.end(), {L.force[0], L.force[1], L.force[2], L.torque[0], L.torque[1],
                               L.torque[2], L.peak});
      }
      eng.resetLoads();
      writeRow(row);
      csv << std::flush;
      if (c_.snapshots) driver.snapshot(eng, snapshot_index);
      ++snapshot_index;
    };

    // duration and min_duration count from here (a resumed engine starts at its own
    // time; a resumed checkpoint from where its first try started).
    long long first_step = eng.stepCount();
    double t0 = eng.time();
    if (ck) {
      first_step = static_cast<long long>(ck->loop.get("first_step"));
      t0 = ck->loop.get("t0");
      snapshot_index = static_cast<int>(ck->loop.get("snapshot_index"));
      for (const auto& row : ck->loop.rows)
        writeRow(row);
      csv << std::flush;
    } else {
      record();
    }
    // Step counts are whole numbers of steps: refuse what no run could reach (and what
    // would overflow the count) instead of stopping at t = 0.
    for (const auto& [key, span] : {std::pair<const char*, double>{"duration", c_.duration},
                                    {"output_interval", c_.output_interval}})
      if (!(span / eng.dt() <= 1e15)) {
        char msg[200];
        std::snprintf(msg, sizeof msg,
                      "key '%s': %g s is %.3g steps of dt %g s; more than 1e15 steps cannot be "
                      "run",
                      key, span, span / eng.dt(), eng.dt());
        throw std::runtime_error(msg);
      }
    const long long total = static_cast<long long>(std::ceil(c_.duration / eng.dt() - 1e-9));
    const long long per_output =
        std::max(1LL, static_cast<long long>(std::llround(c_.output_interval / eng.dt())));
    auto stepsDone = [&]() { return eng.stepCount() - first_step; };
    driver.start(
        eng, static_cast<std::uint64_t>(total),
        [&](dem::LoopState& st) {
          st.set("first_step", static_cast<double>(first_step));
          st.set("t0", t0);
          st.set("snapshot_index", snapshot_index);
          st.rows = dem::seriesRows(*series);
        },
        [&]() {
          record();
          writeFinal(eng, mats, dir);
        },
        "during the DEM run");
    if (ck) driver.resume(*ck);
    std::string why_stopped = "reached the duration";
    try {
      while (driver.resumingInside() || stepsDone() < total) {
        driver.advance(std::min(per_output, total - stepsDone()));
        record();
        if (eng.time() - t0 >= c_.min_duration && c_.ke_threshold >= 0 &&
            eng.kineticEnergy(c_.ke_translational) < c_.ke_threshold) {
          why_stopped = "kinetic energy below the threshold";
          break;
        }
        if (eng.time() - t0 >= c_.min_duration && c_.speed_threshold > 0) {
          const auto v = eng.particleSpeeds(c_.speed_leave_out_rolling
                                                ? dem::SettleRule::kRollingSlip * c_.speed_threshold
                                                : -1.0);
          if ((c_.speed_mean ? v.mean : v.max) < c_.speed_threshold) {
            why_stopped = std::string(c_.speed_mean ? "mean" : "largest") +
                          " particle speed below the threshold" +
                          dem::rollingNote(v.rolling, v.rolling_max);
            break;
          }
        }
      }
    } catch (const dem::EngineError& e) {
      csv.flush();
      throw driver.lastGood(e);
    }
    ctx.info("stopped at t = " + formatQuantity(eng.time(), UnitKind::kTime) + " (" + why_stopped +
             "), " + std::to_string(eng.stepCount()) + " steps, " +
             std::to_string(eng.stats().rebuilds) + " neighbour rebuilds");
    auto bed = std::make_shared<BedProduct>(eng.snapshot());
    writeFinal(eng, mats, dir);
    ctx.metric("simulated_time", eng.time(), "s");
    ctx.metric("steps", static_cast<double>(eng.stepCount()), "1");
    ctx.metric("time_step", eng.dt(), "s");
    ctx.metric("kinetic_energy", eng.kineticEnergy(), "J");
    ctx.metric("coordination_number", eng.coordinationNumber(), "1");
    ctx.metric("contact_count", static_cast<double>(eng.contactCount()), "1");
    io.setOutput("bed", bed);
    io.setOutput("timeseries", series);
    driver.finish();
  }

 private:
  static void writeFinal(const Engine& eng, const MaterialTable& mats,
                         const std::filesystem::path& dir) {
    writeBedFile(eng.snapshot(), mats, (dir / "bed_final.h5").string());
  }

  DemConfig c_;
};

}  // namespace

void registerDemModule(ModuleRegistry& registry) {
  ModuleInfo m;
  m.name = "dem";
  m.summary = "DEM engine: Hertz-Mindlin + DMT contacts, clumps, walls, periodic boundaries";
  m.inputs = {{"particles",
               {product::kParticles, product::kBed},
               true,
               "bodies to simulate (generated particles, or a bed to continue)"}};
  m.outputs = {{"bed", {product::kBed}, true, "the bed at the end"},
               {"timeseries",
                {product::kTimeSeries},
                true,
                "kinetic energy, coordination number, contacts and wall loads per output"}};
  ParamTable<DemConfig> t;
  t.include(dem::timeStepTable(), &DemConfig::engine);
  auto engine = [](auto member) {
    return [member](DemConfig & c) -> auto& {
      return std::invoke(member, c.engine);
    };
  };
  t.add(param::vector3("gravity", UnitKind::kAcceleration, "gravitational acceleration")
            .def("[0 m/s^2, 0 m/s^2, -9.81 m/s^2]"),
        engine(&EngineSettings::gravity));
  t.add(param::real("duration", UnitKind::kTime, "simulated time to run (at most)").positive(),
        &DemConfig::duration);
  t.add(param::real("output_interval", UnitKind::kTime, "time between snapshots and series rows")
            .def("1 ms")
            .positive(),
        &DemConfig::output_interval);
  t.addAuto(param::real("ke_threshold", UnitKind::kEnergy,
                        "stop early once the kinetic energy is below this (checked at outputs)")
                .optional()
                .nonNegative(),
            &DemConfig::ke_threshold, -1.0);
  t.add(param::choice("ke_energy", {"total", "translational"},
                      "the kinetic energy ke_threshold bounds: translational + rotational, or "
                      "translational only (LIGGGHTS' ke; rolling spheres keep spinning)")
            .def("total"),
        &DemConfig::ke_translational, {false, true});
  t.addAuto(param::real("speed_threshold", UnitKind::kVelocity,
                        "stop early once the largest (or mean, speed_measure) particle speed is "
                        "below this (checked at outputs; a fibre moves at its centre of mass's "
                        "speed)")
                .optional()
                .positive(),
            &DemConfig::speed_threshold, -1.0);
  t.add(param::choice("speed_measure", {"max", "mean"}, "the speed speed_threshold bounds")
            .def("max"),
        &DemConfig::speed_mean, {false, true});
  t.add(param::choice("speed_rolling", {"leave_out", "count"},
                      "speed_threshold: leave out the spheres and fibres that roll freely on "
                      "walls (touching no other particle, moving at 1 % of speed_threshold or "
                      "more, their contact points moving with the wall to within that; with no "
                      "rolling resistance they roll on at constant speed), or count them")
            .def("leave_out"),
        &DemConfig::speed_leave_out_rolling, {true, false});
  t.add(param::real("min_duration", UnitKind::kTime,
                    "run at least this long before ke_threshold or speed_threshold applies")
            .def("0 s")
            .nonNegative(),
        &DemConfig::min_duration);
  for (int k = 0; k < 3; ++k)
    t.add(param::boolean(std::string("periodic_") + "xyz"[k],
                         std::string("periodic along ") + "xyz"[k])
              .def("false"),
          [k](DemConfig& c) -> bool& { return c.engine.periodic[k]; });
  t.add(param::vector3("domain_min", UnitKind::kLength, "lower corner of the periodic box")
            .def("[0 um, 0 um, 0 um]"),
        engine(&EngineSettings::periodic_lo));
  t.add(param::vector3("domain_max", UnitKind::kLength, "upper corner of the periodic box")
            .def("[0 um, 0 um, 0 um]"),
        engine(&EngineSettings::periodic_hi));
  t.check([](const DemConfig& c) {
    for (int k = 0; k < 3; ++k)
      if (c.engine.periodic[k] && !(c.engine.periodic_hi[k] > c.engine.periodic_lo[k]))
        throw ParamError("domain_max", std::string("periodic along ") + "xyz"[k] +
                                           " needs domain_max > domain_min along that axis");
  });
  t.addAuto(
      param::real("skin", UnitKind::kLength, "Verlet skin; auto: 0.2 x the smallest contact radius")
          .def("auto")
          .allowAuto()
          .positive(),
      engine(&EngineSettings::skin), 0.0);
  t.include(dem::contactTable(), &DemConfig::engine);
  t.add(param::real("max_speed", UnitKind::kVelocity,
                    "a body faster than this stops the run as unstable")
            .def("50 m/s")
            .positive(),
        engine(&EngineSettings::max_speed));
  t.add(param::boolean("snapshots", "write a bed file (HDF5) at every output").def("true"),
        &DemConfig::snapshots);
  t.add(dem::checkpointIntervalParam(), &DemConfig::checkpoint_interval);
  t.addSections(
      param::sectionList("walls", {}, "walls: planes, boxes and cylinders with motion").def("[]"),
      &DemConfig::walls, wallTable());
  t.check([](const DemConfig& c) {
    using Shape = WallSpec::Shape;
    for (std::size_t i = 0; i < c.walls.size(); ++i) {
      const WallSpec& w = c.walls[i].spec;
      if (w.shape == Shape::kBox &&
          !(w.half_extent[0] > 0 && w.half_extent[1] > 0 && w.half_extent[2] > 0))
        throw ParamError("walls",
                         "box wall " + std::to_string(i) + " needs a positive half_extent");
      if (w.shape == Shape::kCylinder && !(w.radius > 0))
        throw ParamError("walls",
                         "cylinder wall " + std::to_string(i) + " needs a positive radius");
      const auto& d = w.direction;
      if (w.shape != Shape::kBox && d[0] == 0 && d[1] == 0 && d[2] == 0)
        throw ParamError("walls", "wall " + std::to_string(i) + " needs a non-zero direction");
    }
  });
  m.params = t.specs();
  m.make = [t](const Params& p) -> std::unique_ptr<Module> {
    DemConfig c = t.read(p);
    return std::make_unique<DemModule>(std::move(c));
  };
  m.facts = [t](const Params& p, const PortFacts& in) {
    const ProductFacts powder = dem::inputFacts(in, "particles");
    const DemConfig c = t.read(p);
    for (int k = 0; k < 3; ++k)
      if (c.engine.periodic[k])
        dem::checkPeriodicLength(powder, c.engine.periodic_hi[k] - c.engine.periodic_lo[k],
                                 "xyz"[k], c.engine.skin, "domain_max");
    return PortFacts{{"bed", dem::movedBodies(powder)}};
  };
  m.cost = [t](const Params& p) {
    CostHint h;
    const DemConfig c = t.read(p);
    h.simulated_time = c.duration;
    h.time_step = c.engine.dt;
    return h;
  };
  registry.add(std::move(m));
}

}  // namespace powderbed
