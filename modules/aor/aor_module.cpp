#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "aor/aor.hpp"
#include "bed_io/bed_io.hpp"
#include "dem/contact_params.hpp"
#include "dem/engine.hpp"
#include "dem/kept_bed.hpp"
#include "dem/settle_rule.hpp"
#include "dem/step_driver.hpp"
#include "dem/time_step_params.hpp"
#include "powderbed/body_primitives.hpp"
#include "powderbed/interrupt.hpp"
#include "powderbed/output_file.hpp"
#include "powderbed/param_table.hpp"

namespace powderbed {

namespace {
// The highest contact-sphere surface above z0 in each (sector, radial bin) around the
// axis (cx, cy), sector-major; -1 where a cell holds nothing.
std::vector<double> surfaceTops(const BodyStore& bodies, double cx, double cy, double z0,
                                double bin, int nbins, int sectors) {
  std::vector<Primitive> prims;
  std::vector<std::int32_t> owner;
  storePrimitives(bodies, prims, owner);
  std::vector<double> top(static_cast<std::size_t>(nbins * sectors), -1.0);
  for (const auto& p : prims)
    for (const auto& e : {p.a, p.b}) {
      const double dx = e[0] - cx, dy = e[1] - cy;
      const double r = std::hypot(dx, dy);
      const int k = static_cast<int>(r / bin);
      if (k >= nbins) continue;
      double phi = std::atan2(dy, dx);
      if (phi < 0) phi += 2 * M_PI;
      const int s = std::min(sectors - 1, static_cast<int>(phi / (2 * M_PI) * sectors));
      auto& h = top[static_cast<std::size_t>(s * nbins + k)];
      h = std::max(h, e[2] + p.r - z0);
    }
  return top;
}
}  // namespace

ReposeAngle measureReposeAngle(const BodyStore& bodies, double cx, double cy, double z0,
                               double r_lo, double r_hi, double bin, int sectors) {
  if (!(r_hi > r_lo) || !(bin > 0) || sectors < 1)
    throw std::invalid_argument("angle of repose: bad fit range, bin or sector count");
  const int nbins = static_cast<int>(std::ceil(r_hi / bin));
  const std::vector<double> top = surfaceTops(bodies, cx, cy, z0, bin, nbins, sectors);
  ReposeAngle out;
  for (int s = 0; s < sectors; ++s) {
    double n = 0, sr = 0, sh = 0, srr = 0, srh = 0;
    for (int k = 0; k < nbins; ++k) {
      const double r = (k + 0.5) * bin, h = top[static_cast<std::size_t>(s * nbins + k)];
      if (r < r_lo || r > r_hi || h < 0) continue;
      n += 1, sr += r, sh += h, srr += r * r, srh += r * h;
    }
    if (n < 3) continue;
    const double slope = (n * srh - sr * sh) / (n * srr - sr * sr);
    out.sector_angle.push_back(std::atan(-slope));
  }
  if (out.sector_angle.empty())
    throw std::runtime_error(
        "angle of repose: no sector has three surface points in the fit range");
  double m = 0;
  for (double a : out.sector_angle)
    m += a / out.sector_angle.size();
  double v = 0;
  for (double a : out.sector_angle)
    v += (a - m) * (a - m);
  const double ns = static_cast<double>(out.sector_angle.size());
  out.angle = m;
  out.standard_error = ns > 1 ? std::sqrt(v / (ns - 1) / ns) : 0.0;
  for (int k = 0; k < nbins; ++k) {
    double h = 0;
    int c = 0;
    for (int s = 0; s < sectors; ++s) {
      const double t = top[static_cast<std::size_t>(s * nbins + k)];
      if (t >= 0) h += t, ++c;
    }
    out.radius.push_back((k + 0.5) * bin);
    out.height.push_back(c ? h / c : 0.0);
  }
  return out;
}

double fillHeight(const BodyStore& bodies, double tube_radius, double cell) {
  const int n = std::max(1, static_cast<int>(std::ceil(tube_radius / cell)));
  const int side = 2 * n;  // cells [-n, n) on each axis cover the tube's square
  std::vector<double> top(static_cast<std::size_t>(side * side), 0.0);
  for (std::size_t i = 0; i < bodies.size(); ++i) {
    const int cx = static_cast<int>(std::floor(bodies.px[i] / cell)) + n;
    const int cy = static_cast<int>(std::floor(bodies.py[i] / cell)) + n;
    if (cx < 0 || cy < 0 || cx >= side || cy >= side) continue;
    double& t = top[static_cast<std::size_t>(cy * side + cx)];
    t = std::max(t, bodies.pz[i] + bodies.radius[i]);
  }
  double sum = 0.0;
  int cells = 0;
  for (int cy = 0; cy < side; ++cy)
    for (int cx = 0; cx < side; ++cx) {
      // Cells whose centre a body's centre can reach: half a cell in from the wall (the
      // ring against it is part empty, as no centre lies within a radius of the wall).
      if (std::hypot((cx - n + 0.5) * cell, (cy - n + 0.5) * cell) >= tube_radius - 0.5 * cell)
        continue;
      sum += top[static_cast<std::size_t>(cy * side + cx)];
      ++cells;
    }
  return cells ? sum / cells : 0.0;
}

PileAngle measurePile(const BodyStore& bodies, double plate_radius, double bin, double fit_lo,
                      double fit_hi, int sectors) {
  PileAngle out;
  // The pile's edge: going out from the axis, the last radial bin of the first run of
  // bins that are pile: whose highest top exceeds one bin (two particle radii) and
  // where at least half of 16 sectors hold powder, ended by two bins running that are
  // not. Lone particles that rolled out farther are not the pile: they used to set its
  // radius, which moved the fit range onto the plate (a pile of 35 deg measured 0 deg).
  constexpr int kSectors = 16;
  const int nbins = static_cast<int>(std::ceil(plate_radius / bin));
  const std::vector<double> top = surfaceTops(bodies, 0, 0, 0, bin, nbins, kSectors);
  int below = 0;
  for (int k = 0; k < nbins && below < 2; ++k) {
    double highest = -1;
    int occupied = 0;
    for (int s = 0; s < kSectors; ++s) {
      const double t = top[static_cast<std::size_t>(s * nbins + k)];
      highest = std::max(highest, t);
      occupied += t >= 0;
    }
    if (highest > bin && 2 * occupied >= kSectors) {
      out.pile_radius = (k + 0.5) * bin;
      below = 0;
    } else if (out.pile_radius > 0) {
      ++below;
    }
  }
  if (out.pile_radius <= 0)
    throw std::runtime_error("no pile formed (the powder ran off the plate)");
  out.angle = measureReposeAngle(bodies, 0, 0, 0, fit_lo * out.pile_radius,
                                 fit_hi * out.pile_radius, bin, sectors);
  return out;
}

namespace {

using dem::Engine;
using dem::WallSpec;

struct AorConfig {
  double tube_radius = 0, plate_radius = 0, lift_speed = 0, lift_height = 0;
  bool lift_auto = true;
  dem::SettleRule settle;
  double output_interval = 0.5e-3;
  double bin = 0;  // auto: 0
  int sectors = 8;
  double fit_lo = 0.25, fit_hi = 0.8;  // of the pile radius
  std::string material = "steel_316L";
  double checkpoint_interval = 600.0;
  dem::EngineSettings engine;
};

class AorModule final : public Module {
 public:
  explicit AorModule(AorConfig c) : c_(std::move(c)) {}

  void run(RunContext& ctx, PortData& io) override {
    BodyStore bodies = *io.bodiesInput("powder");
    MaterialTable& mats = ctx.materials();
    const std::size_t n_in = bodies.size();
    double top = 0, rmax = 0, rsum = 0;
    for (std::size_t i = 0; i < bodies.size(); ++i) {
      top = std::max(top, bodies.pz[i] + bodies.radius[i]);
      rmax = std::max(rmax, std::hypot(bodies.px[i], bodies.py[i]) + bodies.radius[i]);
      rsum += bodies.radius[i];
    }
    if (rmax > c_.tube_radius)
      throw std::runtime_error("the powder reaches " + formatQuantity(rmax, UnitKind::kLength) +
                               " from the axis, outside the tube of radius " +
                               formatQuantity(c_.tube_radius, UnitKind::kLength) +
                               ": generate it inside the tube");
    const double mean_r = bodies.size() ? rsum / bodies.size() : 1e-5;
    const double tube_len = top + 4 * mean_r;
    std::vector<WallSpec> walls;
    const std::int32_t mat = mats.find(c_.material);
    if (mat < 0) throw std::runtime_error("unknown material '" + c_.material + "'");
    WallSpec plate;
    plate.name = "plate";
    plate.shape = WallSpec::Shape::kCylinder;
    plate.material = mat;
    plate.position = {0, 0, -50e-6};
    plate.direction = {0, 0, 1};
    plate.radius = c_.plate_radius;
    plate.half_length = 50e-6;
    walls.push_back(plate);
    WallSpec catchp;
    catchp.name = "catch";
    catchp.material = mat;
    catchp.position = {0, 0, -2e-3};
    walls.push_back(catchp);
    WallSpec tube;
    tube.name = "tube";
    tube.shape = WallSpec::Shape::kCylinder;
    tube.material = mat;
    tube.position = {0, 0, 0.5 * tube_len};
    tube.direction = {0, 0, 1};
    tube.radius = c_.tube_radius;
    tube.half_length = 0.5 * tube_len;
    tube.inside = true;
    walls.push_back(tube);
    dem::EngineSettings s = c_.engine;
    s.threads = ctx.threads();
    // On --resume, the checkpoint this node left: the engine goes on from it exactly.
    dem::StepDriver driver(ctx, mats, "aor", c_.checkpoint_interval);
    const std::optional<dem::Checkpoint> ck = driver.resumeFrom();
    const std::unique_ptr<Engine> engine =
        driver.makeEngine(ck, std::move(bodies), nullptr, s, walls);
    Engine& eng = *engine;
    const auto dir = ctx.nodeDir();
    std::ofstream csv(dir / "timeseries.csv");
    csv << "time [s],phase [1],tube_bottom [m],kinetic_energy [J],left_plate [1]\n";
    // The loop state: what a checkpoint keeps beside the engine (save() below).
    int phase = 0;
    double settle_t0 = 0.0;
    long long lift_k = 0;
    double fill_h = -1.0;  // the settled fill's height in the tube (fillHeight), once known
    std::vector<std::vector<double>> rows;  // the series as written, for a checkpoint
    std::size_t gone = 0;
    auto writeRow = [&](const std::vector<double>& row) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "%.10g,%d,%.10g,%.10g,%zu\n", row[0], static_cast<int>(row[1]),
                    row[2], row[3], static_cast<std::size_t>(row[4]));
      csv << buf;
      if (!csv) throw std::runtime_error(dem::seriesWriteError());
      rows.push_back(row);
    };
    auto record = [&]() {
      gone = eng.removeBodiesWhere(
          [](const BodyStore& b, std::size_t i) { return b.pz[i] < -100e-6; });
      writeRow({eng.time(), static_cast<double>(phase), eng.wall(2).position[2] - 0.5 * tube_len,
                eng.kineticEnergy(), static_cast<double>(gone)});
      csv << std::flush;
    };
    const long long per_output =
        std::max(1LL, static_cast<long long>(std::llround(c_.output_interval / eng.dt())));
    const double lift = c_.lift_auto ? tube_len + 2 * mean_r : c_.lift_height;
    const long long lift_steps = static_cast<long long>(std::ceil(lift / c_.lift_speed / eng.dt()));
    const long long settle_steps = static_cast<long long>(c_.settle.max_time / eng.dt());
    // At most: two full settlings and the lift; revised when the first settling ends.
    driver.start(
        eng, static_cast<std::uint64_t>(2 * settle_steps + lift_steps),
        [&](dem::LoopState& st) {
          st.set("phase", phase);
          st.set("settle_t0", settle_t0);
          st.set("lift_k", static_cast<double>(lift_k));
          st.set("fill_height", fill_h);
          st.rows = rows;
        },
        [&]() {
          record();
          writeBedFile(eng.snapshot(), mats, (dir / "bed_final.h5").string());
        },
        "during the angle-of-repose test");
    // Powder released from rest has little kinetic energy at first: the filled tube waits
    // at least until its highest body could have fallen to the plate (1.5 x the free-fall
    // time), as the spread module does for its pile.
    const double fall_wait = dem::fallWaitTime(top, c_.engine.gravity);
    const dem::SettleRule& rule = c_.settle;
    bool settle_resumed = false;  // a settle resumed from a checkpoint keeps its start
    auto settle = [&](const char* what, double wait) -> bool {
      if (!settle_resumed) settle_t0 = eng.time();
      settle_resumed = false;
      return driver.settle(rule, what, per_output, settle_t0, wait, record);
    };
    bool pile_rested = false;
    int resumed_phase = -1;
    if (ck) {
      resumed_phase = phase = static_cast<int>(ck->loop.get("phase"));
      settle_t0 = ck->loop.get("settle_t0");
      lift_k = static_cast<long long>(ck->loop.get("lift_k"));
      fill_h = ck->loop.get("fill_height", -1.0);  // absent from older checkpoints
      settle_resumed = phase != 1;
      for (const auto& row : ck->loop.rows)
        writeRow(row);
      csv << std::flush;
      driver.resume(*ck);
    }
    try {
      if (!ck) record();
      if (resumed_phase <= 0) {
        settle("filled tube", std::min(rule.max_time, std::max(rule.min_time, fall_wait)));
        fill_h = fillHeight(eng.snapshot().bodies, c_.tube_radius, 2 * mean_r);
        // A pile no higher than h over a base of the tube's radius R or more is no steeper
        // than atan(h / R): below half the radius (26.6 deg) a powder's angle cannot show.
        if (fill_h < 0.5 * c_.tube_radius)
          ctx.warn("the powder stands " + formatQuantity(fill_h, UnitKind::kLength) +
                   " high in the tube, less than half its radius " +
                   formatQuantity(c_.tube_radius, UnitKind::kLength) +
                   ": its pile can be no steeper than 26.6 deg, whatever the powder; fill the "
                   "tube to about its diameter (more powder, or a narrower tube)");
        driver.setExpected(
            static_cast<std::uint64_t>(driver.doneSteps() + lift_steps + settle_steps));
        phase = 1;
        lift_k = 0;
        eng.setWallMotion(2, {0, 0, c_.lift_speed}, {0, 0, 0});
      }
      if (resumed_phase <= 1) {
        while (lift_k < lift_steps) {
          const long long chunk = std::min(per_output, lift_steps - lift_k);
          driver.advance(chunk);
          lift_k += chunk;
          record();
        }
        eng.setWallMotion(2, {0, 0, 0}, {0, 0, 0});
        // Take the tube away entirely: it is above the pile now.
        eng.setWallPosition(2, {0, 0, 1.0});
        phase = 2;
      }
      pile_rested = settle("pile", rule.min_time);
    } catch (const dem::EngineError& e) {
      csv.flush();
      throw driver.lastGood(e);
    }
    auto bed = std::make_shared<BedProduct>(dem::keptBed(eng.snapshot()));
    writeBedFile(*bed, mats, (dir / "bed_final.h5").string());
    // The pile's radius: where the azimuthal mean surface falls below one particle.
    const double bin = c_.bin > 0 ? c_.bin : 2 * mean_r;
    const PileAngle pile =
        measurePile(bed->bodies, c_.plate_radius, bin, c_.fit_lo, c_.fit_hi, c_.sectors);
    const ReposeAngle& a = pile.angle;
    const double pile_r = pile.pile_radius;
    {
      OutputFile prof(dir / "profile.csv");
      prof << "radius [m],mean surface height [m]\n";
      for (std::size_t k = 0; k < a.radius.size(); ++k)
        prof << a.radius[k] << ',' << a.height[k] << '\n';
      prof.commit();
    }
    const double deg = 180.0 / M_PI;
    char msg[200];
    std::snprintf(msg, sizeof msg,
                  "angle of repose %.2f deg +- %.2f (standard error over %zu sectors), pile "
                  "radius %.0f um, %zu of %zu bodies ran off the plate",
                  a.angle * deg, a.standard_error * deg, a.sector_angle.size(), pile_r * 1e6, gone,
                  n_in);
    ctx.info(msg);
    // Powder that did not run out of the tube keeps its footprint: the slope measured is
    // the rim of the fill the tube held, not an angle the powder formed.
    if (pile_r < 1.25 * c_.tube_radius)
      ctx.warn("the pile reaches " + formatQuantity(pile_r, UnitKind::kLength) +
               " from the axis, under 1.25 tube radii (" +
               formatQuantity(c_.tube_radius, UnitKind::kLength) +
               "): the powder barely ran out of the tube, and the angle is its fill's rim "
               "rather than an angle of repose");
    ctx.metric("angle_of_repose", a.angle, "rad");
    ctx.metric("angle_of_repose_deg", a.angle * deg, "1");
    ctx.metric("angle_of_repose_error_deg", a.standard_error * deg, "1");
    ctx.metric("pile_radius", pile_r, "m");
    ctx.metric("bodies_left_plate", static_cast<double>(gone), "1");
    // The filled tube's powder height before the lift (fillHeight); unknown (absent) on a
    // resume from a checkpoint older than this metric.
    if (fill_h >= 0.0) ctx.metric("fill_height", fill_h, "m");
    // How long the pile settled after the lift, and whether it came to rest before
    // settle_max (1) or was cut there (0), as the spread module reports its settles.
    ctx.metric("pile_settle_time", eng.time() - settle_t0, "s");
    ctx.metric("pile_settled", pile_rested ? 1.0 : 0.0, "1");
    io.setOutput("bed", bed);
    driver.finish();
  }

 private:
  AorConfig c_;
};

}  // namespace

void registerAorModule(ModuleRegistry& registry) {
  ModuleInfo m;
  m.name = "aor";
  m.summary =
      "angle-of-repose test: a tube of powder on a circular plate is lifted, the "
      "pile's surface angle is fitted";
  m.inputs = {{"powder",
               {product::kParticles, product::kBed},
               true,
               "the powder, inside the tube (axis: the z axis, from z = 0 up)"}};
  m.outputs = {{"bed", {product::kBed}, true, "the pile"}};
  ParamTable<AorConfig> t;
  t.add(dem::checkpointIntervalParam(), &AorConfig::checkpoint_interval);
  t.add(param::real("tube_radius", UnitKind::kLength, "inner radius of the tube").positive(),
        &AorConfig::tube_radius);
  t.add(param::real("plate_radius", UnitKind::kLength, "radius of the circular plate").positive(),
        &AorConfig::plate_radius);
  t.check([](const AorConfig& c) {
    if (c.plate_radius <= c.tube_radius)
      throw ParamError("plate_radius", "the plate must be wider than the tube");
  });
  t.add(param::real("lift_speed", UnitKind::kVelocity, "speed the tube is lifted at")
            .def("10 mm/s")
            .positive(),
        &AorConfig::lift_speed);
  t.add(param::real("output_interval", UnitKind::kTime, "time between series rows")
            .def("0.5 ms")
            .positive(),
        &AorConfig::output_interval);
  t.add(param::integer("sectors", "angular sectors fitted separately").def("8").min(1).max(64),
        &AorConfig::sectors);
  t.add(param::real("fit_from", UnitKind::kFraction, "fit range start, of the pile radius")
            .def("25 %")
            .min(0)
            .max(1),
        &AorConfig::fit_lo);
  t.add(param::real("fit_to", UnitKind::kFraction, "fit range end, of the pile radius")
            .def("80 %")
            .min(0)
            .max(1),
        &AorConfig::fit_hi);
  t.check([](const AorConfig& c) {
    if (!(c.fit_hi > c.fit_lo)) throw ParamError("fit_to", "fit_to must exceed fit_from");
  });
  t.add(param::string("material", "tube and plate material").def("steel_316L").material(),
        &AorConfig::material);
  t.include(dem::contactTable(), &AorConfig::engine);
  t.include(dem::settleTable("50 ms"), &AorConfig::settle);
  t.include(dem::timeStepTable(), &AorConfig::engine);
  m.params = t.specs();
  m.make = [t](const Params& p) -> std::unique_ptr<Module> {
    AorConfig c = t.read(p);
    return std::make_unique<AorModule>(std::move(c));
  };
  m.facts = [](const Params&, const PortFacts& in) {
    // The pile: the same bodies, moved.
    return PortFacts{{"bed", dem::movedBodies(dem::inputFacts(in, "powder"))}};
  };
  m.cost = [t](const Params& p) {
    CostHint h;
    const AorConfig c = t.read(p);
    h.simulated_time = 2.0 * c.settle.max_time;
    h.time_step = c.engine.dt;
    return h;
  };
  registry.add(std::move(m));
}

}  // namespace powderbed
