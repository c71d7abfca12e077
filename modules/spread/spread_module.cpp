#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "bed_io/bed_io.hpp"
#include "dem/contact_params.hpp"
#include "dem/engine.hpp"
#include "dem/kept_bed.hpp"
#include "dem/settle_rule.hpp"
#include "dem/step_driver.hpp"
#include "dem/time_step_params.hpp"
#include "pile_cache.hpp"
#include "powderbed/interrupt.hpp"
#include "powderbed/param_table.hpp"
#include "powderbed/quantile.hpp"
#include "spread/spread.hpp"

namespace powderbed {
namespace {

using dem::Engine;
using dem::WallSpec;

// Particles taken out over the rear edge x0 (removed bodies stay where they left).
std::size_t lostBehind(const BodyStore& b, double x0) {
  return b.particleCount(
      [&](std::size_t i) { return (b.flags[i] & kBodyRemoved) && b.px[i] < x0; });
}

struct SpreadConfig {
  bool blade = false;
  double roller_radius = 10e-3;
  std::string rotation = "counter";
  double blade_thickness = 1e-3, blade_edge_radius = 0.0;
  double layer_thickness = 150e-6;
  long long layer_index = 0;
  double substrate_z = 0.0;
  double x0 = 0, x1 = 0, width = 650e-6;
  double speed = 0.1;
  bool start_auto = true, end_auto = true;
  double start_x = 0, end_x = 0;
  dem::SettleRule settle;
  bool settle_before = true;
  bool freeze_auto = true;
  double freeze_depth = 0;
  double output_interval = 0.2e-3;
  bool snapshots = false;
  std::vector<double> snapshot_times;  // s, increasing: a bed file at the first output at or
                                       // after each
  std::string recoater_material = "steel_316L", substrate_material = "steel_316L";
  // The back wall (feed side): none, a plane facing +x, or a box whose +x face is at
  // back_x; auto x: just behind the powder's rearmost point.
  enum class BackWall { kNone, kPlane, kBox } back_wall = BackWall::kNone;
  bool back_auto = true;
  double back_x = 0, back_height = 2e-3, back_thickness = 100e-6;
  std::string back_material = "steel_316L";
  bool pile_cache = true;
  double checkpoint_interval = 600.0;
  dem::EngineSettings engine;
};

// "12.5 ms": the snapshot times' log text.
std::string msText(double t) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g ms", t * 1e3);
  return text;
}

double bodyTop(const BodyStore& b, std::size_t i) {
  return b.pz[i] + b.radius[i];  // bounding radius for clumps
}

class SpreadModule final : public Module {
 public:
  explicit SpreadModule(SpreadConfig c) : c_(std::move(c)) {}

  // Everything but the bodies that shapes the pile's settle, for the pile cache's key
  // (the recoater only by kind: it waits out of reach; threads never change the bits).
  std::string settleText(const MaterialTable& mats) const {
    std::ostringstream t;
    t.precision(17);
    t << "spread pile v2 recoater " << (c_.blade ? "blade" : "roller") << " edge "
      << c_.blade_edge_radius << " substrate " << c_.substrate_z << " " << c_.x0 << " " << c_.x1
      << " " << c_.width << " " << c_.substrate_material << " back "
      << static_cast<int>(c_.back_wall) << " " << c_.back_auto << " " << c_.back_x << " "
      << c_.back_height << " " << c_.back_thickness << " " << c_.back_material << " settle "
      << static_cast<int>(c_.settle.measure) << " " << c_.settle.threshold << " "
      << c_.settle.translational << " " << c_.settle.min_time << " " << c_.settle.max_time
      << " rolling " << c_.settle.leave_out_rolling << " output " << c_.output_interval << " dt "
      << c_.engine.dt << " " << static_cast<int>(c_.engine.dt_rule) << " " << c_.engine.dt_fraction
      << " " << c_.engine.force_dt << " cohesion " << c_.engine.cohesion << " beta "
      << c_.engine.bond_damping << " g " << c_.engine.gravity[0] << " " << c_.engine.gravity[1]
      << " " << c_.engine.gravity[2] << " skin " << c_.engine.skin << " max_speed "
      << c_.engine.max_speed << " sort " << c_.engine.sort_every << " levels "
      << c_.engine.max_grid_levels << " materials";
    for (std::size_t i = 0; i < mats.size(); ++i) {
      const Material& m = mats[static_cast<std::int32_t>(i)];
      t << " " << m.name << " " << m.density << " " << m.youngs_modulus << " " << m.poisson_ratio
        << " " << m.restitution << " " << m.friction << " " << m.surface_energy << " "
        << m.rolling_friction;
    }
    return t.str();
  }

  void run(RunContext& ctx, PortData& io) override {
    const auto input = io.bedInput("powder");
    BodyStore bodies = input->bodies;
    // A bed with the engine's state (a pile settled by `dem`): its contact history goes on.
    const EngineState* resume = input->engine_state.get();
    MaterialTable& mats = ctx.materials();
    const std::size_t generated = bodies.size();
    const double lowest =
        c_.substrate_z + static_cast<double>(c_.layer_index + 1) * c_.layer_thickness;
    const double R = c_.blade ? c_.blade_edge_radius : c_.roller_radius;
    // The pass ends where the recoater's lowest point leaves the substrate.
    const double end = c_.end_auto ? c_.x1 : c_.end_x;
    // Until the pile has settled the recoater waits out of reach, high above.
    const double parked_z = lowest + (c_.blade ? 0.0 : R) + 1.0;
    // Deep layers frozen: tops more than freeze_depth below the previous layer's top.
    std::size_t frozen = 0;
    const double previous_top = lowest - c_.layer_thickness;
    if (!c_.freeze_auto && c_.layer_index > 0)
      for (std::size_t i = 0; i < bodies.size(); ++i)
        if (bodyTop(bodies, i) < previous_top - c_.freeze_depth) {
          bodies.flags[i] |= kBodyFrozen;
          bodies.vx[i] = bodies.vy[i] = bodies.vz[i] = 0;
          bodies.wx[i] = bodies.wy[i] = bodies.wz[i] = 0;
          ++frozen;
        }

    // Walls: the substrate (a plate from x0 to x1: powder pushed past x1, or slumping
    // off behind x0, falls off and is counted),
    // a catch plane below it, and the recoater.
    std::vector<WallSpec> walls;
    const double span = c_.x1 - c_.x0;
    {
      WallSpec s;
      s.name = "substrate";
      s.shape = WallSpec::Shape::kBox;
      s.material = mats.find(c_.substrate_material);
      s.position = {0.5 * (c_.x0 + c_.x1), 0.5 * c_.width, c_.substrate_z - 50e-6};
      s.half_extent = {0.5 * span, 10 * c_.width + 1e-3, 50e-6};
      walls.push_back(s);
      WallSpec k;
      k.name = "catch";
      k.material = s.material;
      k.position = {0, 0, c_.substrate_z - 2e-3};
      walls.push_back(k);
    }
    double back_x = c_.back_x;
    if (c_.back_wall != SpreadConfig::BackWall::kNone) {
      if (c_.back_auto) {
        // Just behind the rearmost point of the powder that is not frozen (1 um clear).
        back_x = 1e300;
        for (std::size_t i = 0; i < bodies.size(); ++i)
          if (!(bodies.flags[i] & kBodyFrozen))
            back_x = std::min(back_x, bodies.px[i] - bodies.radius[i] - 1e-6);
        if (back_x == 1e300) back_x = c_.x0;
      }
      if (back_x < c_.x0 || back_x >= c_.x1)
        throw std::runtime_error(
            "the back wall at x = " + formatQuantity(back_x, UnitKind::kLength) +
            " is not on the substrate [" + formatQuantity(c_.x0, UnitKind::kLength) + ", " +
            formatQuantity(c_.x1, UnitKind::kLength) + ")");
      for (std::size_t i = 0; i < bodies.size(); ++i)
        if (!(bodies.flags[i] & kBodyFrozen) && bodies.px[i] - bodies.radius[i] < back_x - 1e-9)
          throw std::runtime_error(
              "body id " + std::to_string(bodies.id[i]) +
              " at x = " + formatQuantity(bodies.px[i], UnitKind::kLength) +
              " reaches behind the back wall at x = " + formatQuantity(back_x, UnitKind::kLength));
      WallSpec bw;
      bw.name = "back_wall";
      bw.material = mats.find(c_.back_material);
      if (c_.back_wall == SpreadConfig::BackWall::kPlane) {
        bw.shape = WallSpec::Shape::kPlane;
        bw.position = {back_x, 0.5 * c_.width, c_.substrate_z};
        bw.direction = {1, 0, 0};
      } else {
        bw.shape = WallSpec::Shape::kBox;
        bw.position = {back_x - 0.5 * c_.back_thickness, 0.5 * c_.width,
                       c_.substrate_z + 0.5 * c_.back_height};
        bw.half_extent = {0.5 * c_.back_thickness, 10 * c_.width + 1e-3, 0.5 * c_.back_height};
      }
      walls.push_back(bw);
    }
    const int rec = static_cast<int>(walls.size());
    const double omega = c_.rotation == "counter"   ? -c_.speed / std::max(R, 1e-12)
                         : c_.rotation == "forward" ? c_.speed / std::max(R, 1e-12)
                                                    : 0.0;
    if (!c_.blade) {
      WallSpec r;
      r.name = "roller";
      r.shape = WallSpec::Shape::kCylinder;
      r.material = mats.find(c_.recoater_material);
      r.position = {c_.x0, 0.5 * c_.width, parked_z};
      r.direction = {0, 1, 0};
      r.radius = R;
      walls.push_back(r);
    } else {
      WallSpec bl;
      bl.name = "blade";
      bl.shape = WallSpec::Shape::kBox;
      bl.material = mats.find(c_.recoater_material);
      bl.position = {c_.x0, 0.5 * c_.width, parked_z + 5e-3};
      bl.half_extent = {0.5 * c_.blade_thickness, 10 * c_.width + 1e-3, 5e-3};
      walls.push_back(bl);
      if (c_.blade_edge_radius > 0) {
        WallSpec edge;
        edge.name = "blade_edge";
        edge.shape = WallSpec::Shape::kCylinder;
        edge.material = bl.material;
        edge.position = {c_.x0, 0.5 * c_.width, parked_z};
        edge.direction = {0, 1, 0};
        edge.radius = c_.blade_edge_radius;
        walls.push_back(edge);
      }
    }
    for (const auto& w : walls)
      if (w.material < 0)
        throw std::runtime_error("the " + w.name + "'s material is not in the material table");

    dem::EngineSettings s = c_.engine;
    s.threads = ctx.threads();
    s.periodic = {false, true, false};
    s.periodic_lo = {0, 0, 0};
    s.periodic_hi = {0, c_.width, 0};
    // The pile cache: the same bodies and the same settle give the same settled pile.
    std::string pile_key;
    CachedPile cached;
    bool reuse = false;
    std::unique_ptr<PileLock> pile_lock;
    // On --resume, the checkpoint this node left: the engine goes on from it exactly.
    dem::StepDriver driver(ctx, mats, "spread", c_.checkpoint_interval);
    const std::optional<dem::Checkpoint> ck = driver.resumeFrom();
    if (c_.pile_cache && c_.settle_before && !resume && !ck) {
      pile_key = pileKey(bodies, settleText(mats));
      reuse = findPile(ctx.cacheDir(), pile_key, mats, cached);
      if (!reuse) {
        // Another case of the sweep may be settling this very pile: wait for it.
        if (std::filesystem::exists(ctx.cacheDir() / ("pile_" + pile_key + ".lock")))
          ctx.info("pile: another case is settling the same pile; waiting for it");
        pile_lock = std::make_unique<PileLock>(ctx.cacheDir(), pile_key);
        if (!pile_lock->acquire([] { return stopRequested(); }))
          throw Interrupted{"while waiting for another case's pile"};
        reuse = findPile(ctx.cacheDir(), pile_key, mats, cached);
        if (reuse) pile_lock.reset();
      }
    }
    const std::unique_ptr<Engine> engine =
        reuse ? driver.makeEngine(ck, cached.bed.bodies, cached.bed.engine_state.get(), s, walls,
                                  "width")
              : driver.makeEngine(ck, std::move(bodies), resume, s, walls, "width");
    Engine& eng = *engine;
    if (reuse && !eng.resumedExactly())
      throw std::runtime_error((ctx.cacheDir() / ("pile_" + pile_key + ".h5")).string() +
                               " does not fit this case (another build or a damaged file): "
                               "delete it, or set pile_cache: false");
    const std::size_t nrec = eng.wallCount() - static_cast<std::size_t>(rec);
    {
      // A recoater that moves more than a twentieth of the smallest contact sphere's
      // radius in one step (or whose surface does) jumps over particles instead of
      // pushing them: refuse it rather than report a layer it never spread.
      double rmin = 1e300;
      const BodyStore& b = eng.bodies();
      for (std::size_t i = 0; i < b.size(); ++i)
        if (b.kind[i] != BodyKind::kClump) rmin = std::min(rmin, b.radius[i]);
      for (double r : b.member_r)
        rmin = std::min(rmin, r);
      const double per_step = c_.speed * eng.dt() * (c_.blade || c_.rotation == "none" ? 1 : 2);
      if (rmin < 1e300 && per_step > 0.05 * rmin)
        throw std::runtime_error(
            "key 'speed': at " + formatQuantity(c_.speed, UnitKind::kVelocity) +
            " the recoater's surface moves " + formatQuantity(per_step, UnitKind::kLength) +
            " per step of " + formatQuantity(eng.dt(), UnitKind::kTime) +
            ", more than a twentieth of the smallest particle radius " +
            formatQuantity(rmin, UnitKind::kLength) + "; lower the speed or the time step");
    }
    ctx.info("layer " + std::to_string(c_.layer_index) + ": " + std::to_string(generated) +
             " bodies (" + std::to_string(frozen) + " frozen), " + (c_.blade ? "blade" : "roller") +
             " lowest point at z = " + formatQuantity(lowest, UnitKind::kLength) + ", dt " +
             formatQuantity(eng.dt(), UnitKind::kTime));
    double start = c_.start_x;
    // Places the recoater at `start`: its lowest point at (start, lowest).
    auto placeRecoater = [&]() {
      if (!c_.blade) {
        eng.setWallPosition(rec, {start, 0.5 * c_.width, lowest + R});
      } else {
        const double bottom = lowest + c_.blade_edge_radius;
        eng.setWallPosition(rec, {start, 0.5 * c_.width, bottom + 5e-3});
        if (nrec > 1) eng.setWallPosition(rec + 1, {start, 0.5 * c_.width, bottom});
      }
    };

    const auto dir = ctx.nodeDir();
    const auto series = std::make_shared<TimeSeriesProduct>();
    series->names = {
        "time",           "phase",     "recoater_travel", "recoater_x",          "force_x",
        "force_y",        "force_z",   "force",           "force_peak",          "torque_y",
        "kinetic_energy", "max_speed", "mean_speed",      "coordination_number", "contacts",
        "left_domain"};
    series->units = {"s", "1",   "m", "m",   "N",   "N", "N", "N",
                     "N", "N m", "J", "m/s", "m/s", "1", "1", "1"};
    series->columns.assign(series->names.size(), {});
    std::ofstream csv(dir / "timeseries.csv");
    csv << "# phase: 0 settling the pile, 1 spreading, 2 settling the layer\n";
    for (std::size_t k = 0; k < series->names.size(); ++k)
      csv << (k ? "," : "") << series->names[k] << " [" << series->units[k] << "]";
    csv << "\n";
    // Bodies past the substrate's end or below it have left the domain: they are taken
    // out of the simulation where they are (no motion, no contacts) and counted.
    std::size_t gone_count = 0;
    auto leftDomain = [&]() {
      gone_count = eng.removeBodiesWhere([&](const BodyStore& b, std::size_t i) {
        return b.px[i] > c_.x1 || b.px[i] < c_.x0 || b.pz[i] < c_.substrate_z - 100e-6;
      });
      return gone_count;
    };
    auto writeRow = [&](const std::vector<double>& row) { dem::appendRow(*series, csv, row); };
    // The loop state: what a checkpoint keeps beside the engine (save() below).
    int phase = 0, snapshot = 0;
    double peak = 0.0, force_sum = 0.0;
    long long force_steps = 0;
    double settle_t0 = 0.0, settle_wait = 0.0;  // of the settle under way
    // How long the pile's settle took and whether it came to rest before settle_max
    // (-1: no settle; metrics pile_settle_time, pile_settled).
    double pile_time = -1.0, pile_rested = -1.0;
    // Particles (a fibre once) that went over the substrate's rear edge before the pass
    // (-1: not known, a checkpoint older than it; metric pile_lost_behind).
    double pile_lost = -1.0;
    long long travel_k = 0, travel_steps = 0;   // steps of the pass done, and in all
    std::vector<std::size_t> rec_walls;
    for (std::size_t w = 0; w < nrec; ++w)
      rec_walls.push_back(static_cast<std::size_t>(rec) + w);
    const int recoater_loads = eng.watchLoads(rec_walls);
    // snapshot_times: at the first output at or after each time, a bed file (the one of
    // `snapshots` where that is on). A time that went by unseen (in a reused pile's settle)
    // is skipped with a warning, never written late.
    std::size_t snap_next = 0;  // the next of snapshot_times to come
    auto timedSnapshots = [&]() {
      const double now = eng.time(), x = phase == 0 ? start : eng.wall(rec).position[0];
      bool wrote = false;
      std::string name;
      for (; snap_next < c_.snapshot_times.size() &&
             c_.snapshot_times[snap_next] <= now + 0.5 * eng.dt();
           ++snap_next) {
        const double t = c_.snapshot_times[snap_next];
        if (now - t > c_.output_interval + eng.dt()) {
          ctx.warn("snapshot_times " + msText(t) +
                   " went by before this run's first output after it (t = " + msText(now) +
                   "; in a reused pile's settle, or before a resume): no bed file for it");
          continue;
        }
        if (!wrote) {
          const int index = c_.snapshots ? snapshot - 1 : snapshot++;
          if (!c_.snapshots) driver.snapshot(eng, index);
          char file[32];
          std::snprintf(file, sizeof file, "bed_%04d.h5", index);
          name = file;
          wrote = true;
        }
        char where[64];
        if (phase == 0)
          std::snprintf(where, sizeof where, "pile settle, the recoater not yet placed");
        else
          std::snprintf(where, sizeof where, "%s, recoater at x = %.1f um",
                        phase == 1 ? "pass" : "layer settle", x * 1e6);
        ctx.info("snapshot_times " + msText(t) + ": " + name + " at t = " + msText(now) + " (" +
                 where + ")");
      }
    };
    auto record = [&]() {
      const double x = phase == 0 ? start : eng.wall(rec).position[0];
      // The recoater's load over every step of the interval: means and the peak.
      const Engine::Loads L = eng.loads(recoater_loads);
      eng.resetLoads();
      const auto& F = L.force;
      const auto& T = L.torque;
      const double mag = L.force_magnitude;
      const double gone = static_cast<double>(leftDomain());  // before the speeds
      const auto speeds = eng.particleSpeeds();
      if (phase == 1) {
        peak = std::max(peak, L.peak);
        force_sum += mag * static_cast<double>(L.steps);
        force_steps += L.steps;
      }
      const std::vector<double> row = {eng.time(),
                                       static_cast<double>(phase),
                                       x - start,
                                       x,
                                       F[0],
                                       F[1],
                                       F[2],
                                       mag,
                                       L.peak,
                                       T[1],
                                       eng.kineticEnergy(),
                                       speeds.max,
                                       speeds.mean,
                                       eng.coordinationNumber(),
                                       static_cast<double>(eng.contactCount()),
                                       gone};
      writeRow(row);
      csv << std::flush;
      if (c_.snapshots) driver.snapshot(eng, snapshot++);
      timedSnapshots();
    };
    const long long per_output =
        std::max(1LL, static_cast<long long>(std::llround(c_.output_interval / eng.dt())));
    const long long expected =
        static_cast<long long>(((c_.settle_before ? c_.settle.max_time : 0.0) +
                                (end - c_.x0) / c_.speed + c_.settle.max_time) /
                               eng.dt());
    driver.start(
        eng, static_cast<std::uint64_t>(expected),
        [&](dem::LoopState& st) {
          st.set("phase", phase);
          st.set("snapshot", snapshot);
          st.set("snapshot_next", static_cast<double>(snap_next));
          st.set("peak", peak);
          st.set("force_sum", force_sum);
          st.set("force_steps", static_cast<double>(force_steps));
          st.set("settle_t0", settle_t0);
          st.set("settle_wait", settle_wait);
          st.set("travel_k", static_cast<double>(travel_k));
          st.set("travel_steps", static_cast<double>(travel_steps));
          st.set("start", start);
          st.set("pile_reused", reuse ? 1.0 : 0.0);
          st.set("pile_settle_time", pile_time);
          st.set("pile_settled", pile_rested);
          st.set("pile_lost_behind", pile_lost);
          st.rows = dem::seriesRows(*series);
        },
        [&]() {
          record();
          writeBedFile(eng.snapshot(), mats, (dir / "bed_final.h5").string());
        },
        "during spreading");
    // A settle resumed from a checkpoint keeps its start time and wait.
    bool settle_resumed = false;
    auto settle = [&](const char* what, bool from_rest) -> bool {
      const dem::SettleRule& rule = c_.settle;
      if (!settle_resumed) {
        settle_t0 = eng.time();
        // Powder released from rest has little kinetic energy at first: wait at least
        // for the highest body to have fallen to the substrate (1.5 x the free-fall time).
        double high = 0.0;
        for (std::size_t i = 0; i < eng.bodies().size(); ++i)
          if (!(eng.bodies().flags[i] & kBodyFrozen))
            high = std::max(high, eng.bodies().pz[i] - c_.substrate_z);
        settle_wait =
            from_rest
                ? std::min(rule.max_time,
                           std::max(rule.min_time, dem::fallWaitTime(high, c_.engine.gravity)))
                : rule.min_time;
      }
      settle_resumed = false;
      return driver.settle(rule, what, per_output, settle_t0, settle_wait, record);
    };
    int resumed_phase = -1;
    bool layer_rested = false;
    double layer_time = 0.0;
    if (ck) {
      const dem::LoopState& st = ck->loop;
      resumed_phase = phase = static_cast<int>(st.get("phase"));
      snapshot = static_cast<int>(st.get("snapshot"));
      {
        // A checkpoint older than snapshot_times: the times up to its own as gone by.
        std::size_t gone_by = 0;
        while (gone_by < c_.snapshot_times.size() && c_.snapshot_times[gone_by] <= eng.time())
          ++gone_by;
        snap_next = static_cast<std::size_t>(st.get("snapshot_next", static_cast<double>(gone_by)));
      }
      peak = st.get("peak");
      force_sum = st.get("force_sum");
      force_steps = static_cast<long long>(st.get("force_steps"));
      settle_t0 = st.get("settle_t0");
      settle_wait = st.get("settle_wait");
      travel_k = static_cast<long long>(st.get("travel_k"));
      travel_steps = static_cast<long long>(st.get("travel_steps"));
      start = st.get("start");
      reuse = st.get("pile_reused") != 0.0;
      pile_time = st.get("pile_settle_time", -1.0);  // -1: a checkpoint older than them
      pile_rested = st.get("pile_settled", -1.0);
      pile_lost = st.get("pile_lost_behind", -1.0);
      settle_resumed = phase != 1;
      for (const auto& row : st.rows)
        writeRow(row);
      csv << std::flush;
      driver.resume(*ck);
    }
    try {
      if (!reuse && !ck) record();
      if (reuse && !ck) {
        // The rows the settle wrote, as it wrote them; then on from the saved state.
        for (const auto& row : cached.rows)
          writeRow(row);
        csv << std::flush;
        driver.setDone(eng.stepCount());
        pile_time = cached.settle_time;
        pile_rested = cached.settled;
        ctx.info("pile: reusing the settled pile " +
                 (ctx.cacheDir() / ("pile_" + pile_key + ".h5")).string() +
                 " (settled to t = " + formatQuantity(eng.time(), UnitKind::kTime) +
                 " by an earlier case with the same powder and settle)");
      } else if (c_.settle_before && resumed_phase <= 0) {
        pile_rested = settle("pile", true) ? 1.0 : 0.0;
        pile_time = eng.time() - settle_t0;
        if (!pile_key.empty()) {
          storePile(ctx.cacheDir(), pile_key, eng.snapshot(), dem::seriesRows(*series), pile_time,
                    pile_rested > 0.0, mats);
          pile_lock.reset();
        }
      }
      if (resumed_phase <= 0) {
        // Powder that went over the rear edge while the pile formed never reaches the bed
        // (as taken out at the last output; the rest is in bodies_lost_behind at the end).
        pile_lost = static_cast<double>(lostBehind(eng.bodies(), c_.x0));
        const double particles =
            static_cast<double>(eng.bodies().particleCount([](std::size_t) { return true; }));
        if (pile_lost > 0 && c_.back_wall == SpreadConfig::BackWall::kNone) {
          char share[32];
          std::snprintf(share, sizeof share, "%.3g %%", 100.0 * pile_lost / particles);
          ctx.warn(std::to_string(static_cast<long long>(pile_lost)) + " of " +
                   std::to_string(static_cast<long long>(particles)) + " particles (" + share +
                   ") went over the substrate's rear edge (x = " +
                   formatQuantity(c_.x0, UnitKind::kLength) +
                   ") before the pass and will not reach the bed; back_wall: box holds them, "
                   "or start domain_x further behind the powder");
        }
        // Where the recoater starts: just behind everything it would touch.
        if (c_.start_auto) {
          start = 1e300;
          const double zc = lowest + (c_.blade ? 0.0 : R);
          for (std::size_t i = 0; i < eng.bodies().size(); ++i) {
            if (bodyTop(eng.bodies(), i) <= lowest) continue;
            double clear;
            if (c_.blade) {
              clear = eng.bodies().px[i] - eng.bodies().radius[i] - 0.5 * c_.blade_thickness;
            } else {
              const double dz = eng.bodies().pz[i] - zc, reach = R + eng.bodies().radius[i];
              clear = eng.bodies().px[i] - std::sqrt(std::max(0.0, reach * reach - dz * dz));
            }
            start = std::min(start, clear - 2e-6);
          }
          if (start == 1e300) start = c_.x0;  // nothing above the gap: from the start
        }
        if (!(end > start))
          throw std::runtime_error(
              "the recoater would start at x = " + formatQuantity(start, UnitKind::kLength) +
              ", not before its end " + formatQuantity(end, UnitKind::kLength));
        placeRecoater();
        ctx.info("recoater from x = " + formatQuantity(start, UnitKind::kLength) + " to " +
                 formatQuantity(end, UnitKind::kLength) + " at " +
                 formatQuantity(c_.speed, UnitKind::kVelocity));
        phase = 1;
        for (std::size_t w = 0; w < nrec; ++w)
          eng.setWallMotion(rec + w, {c_.speed, 0, 0}, {0, c_.blade ? 0.0 : omega, 0});
        travel_steps = static_cast<long long>(std::ceil((end - start) / c_.speed / eng.dt()));
        travel_k = 0;
        // The estimate made before the start was known assumed a start at x0.
        driver.setExpected(
            static_cast<std::uint64_t>(driver.doneSteps() + travel_steps +
                                       static_cast<long long>(c_.settle.max_time / eng.dt())));
      }
      if (resumed_phase <= 1) {
        while (travel_k < travel_steps) {
          const long long chunk = std::min(per_output, travel_steps - travel_k);
          driver.advance(chunk);
          travel_k += chunk;
          record();
        }
        for (std::size_t w = 0; w < nrec; ++w)
          eng.setWallMotion(rec + w, {0, 0, 0}, {0, 0, 0});
        phase = 2;
      }
      layer_rested = settle("layer", false);
      layer_time = eng.time() - settle_t0;
      for (std::size_t k = snap_next; k < c_.snapshot_times.size(); ++k)
        ctx.warn("snapshot_times " + msText(c_.snapshot_times[k]) +
                 " comes after the spread's end (t = " + msText(eng.time()) +
                 "): no bed file for it");
    } catch (const dem::EngineError& e) {
      csv.flush();
      throw driver.lastGood(e);
    }
    // The layer: bodies still on the substrate; the ones pushed past its end (or fallen)
    // are counted and left out of the bed.
    BedProduct snap = eng.snapshot();
    auto bed =
        std::make_shared<BedProduct>(dem::keptBed(snap, [&](const BodyStore& b, std::size_t i) {
          return !(b.px[i] > c_.x1 || b.px[i] < c_.x0 || b.pz[i] < c_.substrate_z - 100e-6);
        }));
    const std::size_t left = snap.bodies.size() - bed->bodies.size();
    // Removed bodies stay where they left: those behind x0 went over the rear edge.
    std::size_t lost_behind = 0;
    for (std::size_t i = 0; i < snap.bodies.size(); ++i)
      lost_behind += (snap.bodies.flags[i] & kBodyRemoved) && snap.bodies.px[i] < c_.x0;
    bed->layer = static_cast<int>(c_.layer_index);
    bed->domain_min = {c_.x0, 0, c_.substrate_z};
    bed->domain_max = {c_.x1, c_.width, lowest};
    bed->periodic = {false, true, false};
    writeBedFile(*bed, mats, (dir / "bed_final.h5").string());
    ctx.info("spread: " + std::to_string(bed->bodies.size()) + " bodies on the substrate, " +
             std::to_string(left) + " pushed past its end or fallen off (of " +
             std::to_string(generated) + "); peak recoater force " +
             formatQuantity(peak, UnitKind::kForce));
    ctx.metric("bodies_in", static_cast<double>(generated), "1");
    ctx.metric("bodies_in_bed", static_cast<double>(bed->bodies.size()), "1");
    ctx.metric("bodies_left_domain", static_cast<double>(left), "1");
    // Of those, the ones that went over the substrate's rear edge (x < x0).
    ctx.metric("bodies_lost_behind", static_cast<double>(lost_behind), "1");
    ctx.metric("frozen_bodies", static_cast<double>(frozen), "1");
    ctx.metric("recoater_force_peak", peak, "N");
    // Time averages over every step of the pass.
    ctx.metric("recoater_force_mean",
               force_steps ? force_sum / static_cast<double>(force_steps) : 0.0, "N");
    {
      // The pass's load as its 0.1-ms means (the series' `force`) spread: the median and
      // the 90th percentile, which one jammed particle of a few milliseconds does not move
      // as it moves the peak and the mean (the dt study's seed 2: a 0.38 mN bump over
      // 1.1 ms of a 63 ms pass, validation/paper/dt_convergence/README.md).
      auto columnOf = [&](const char* name) -> const std::vector<double>& {
        const auto at = std::find(series->names.begin(), series->names.end(), name);
        return series->columns[static_cast<std::size_t>(at - series->names.begin())];
      };
      std::vector<double> f;
      const auto& ph = columnOf("phase");
      const auto& mag = columnOf("force");
      for (std::size_t k = 0; k < ph.size(); ++k)
        if (ph[k] == 1.0) f.push_back(mag[k]);
      ctx.metric("recoater_force_median", quantile(f, 0.5), "N");
      ctx.metric("recoater_force_p90", quantile(f, 0.9), "N");
    }
    ctx.metric("recoater_start_x", start, "m");
    ctx.metric("pile_reused", reuse ? 1.0 : 0.0, "1");
    if (c_.back_wall != SpreadConfig::BackWall::kNone) ctx.metric("back_wall_x", back_x, "m");
    ctx.metric("recoater_lowest_z", lowest, "m");
    // How long the settles took, and whether each came to rest before settle_max (1) or
    // was cut there (0); the pile's are a reused pile's own, and absent without a settle
    // (or after a resume from a checkpoint older than them).
    if (pile_lost >= 0.0) ctx.metric("pile_lost_behind", pile_lost, "1");
    if (pile_time >= 0.0) {
      ctx.metric("pile_settle_time", pile_time, "s");
      ctx.metric("pile_settled", pile_rested, "1");
    }
    ctx.metric("layer_settle_time", layer_time, "s");
    ctx.metric("layer_settled", layer_rested ? 1.0 : 0.0, "1");
    ctx.metric("coordination_number", eng.coordinationNumber(), "1");
    ctx.metric("simulated_time", eng.time(), "s");
    ctx.metric("steps", static_cast<double>(eng.stepCount()), "1");
    io.setOutput("bed", bed);
    io.setOutput("timeseries", series);
    driver.finish();
  }

 private:
  SpreadConfig c_;
};

}  // namespace

void registerSpreadModule(ModuleRegistry& registry) {
  ModuleInfo m;
  m.name = "spread";
  m.summary =
      "spreading: the pile settles, a counter-rotating roller (or a blade) drives across it "
      "at a gap above the substrate, the layer settles (one layer; repeat for more)";
  m.inputs = {{"powder",
               {product::kParticles, product::kBed},
               true,
               "the powder to spread (a pile or cloud), with the bed of earlier layers"}};
  m.outputs = {{"bed", {product::kBed}, true, "the layer: bodies left on the substrate"},
               {"timeseries",
                {product::kTimeSeries},
                true,
                "recoater force, coordination number, kinetic energy against travel"}};
  using C = SpreadConfig;
  ParamTable<C> t;
  t.add(param::choice("recoater", {"roller", "blade"}, "what spreads").def("roller"), &C::blade,
        {false, true});
  t.add(param::real("roller_radius", UnitKind::kLength, "roller radius R").def("10 mm").positive(),
        &C::roller_radius);
  t.add(param::choice("rotation", {"counter", "forward", "none"},
                      "roller spin: counter-rotating (omega = -v/R, surface at the bottom moves "
                      "forward), rolling forward (+v/R), or none")
            .def("counter"),
        &C::rotation);
  t.add(param::real("blade_thickness", UnitKind::kLength, "blade thickness along x")
            .def("1 mm")
            .positive(),
        &C::blade_thickness);
  t.add(param::real("blade_edge_radius", UnitKind::kLength, "blade: radius of its lower edge")
            .def("0 um")
            .nonNegative(),
        &C::blade_edge_radius);
  t.add(param::real("layer_thickness", UnitKind::kLength, "H: gap per layer")
            .def("150 um")
            .positive(),
        &C::layer_thickness);
  t.add(param::integer("layer_index",
                       "layer k: the recoater's lowest point is (k + 1) H above "
                       "the substrate (use `index` inside a repeat)")
            .def("0")
            .min(0),
        &C::layer_index);
  t.add(param::real("substrate_z", UnitKind::kLength, "top of the substrate").def("0 um"),
        &C::substrate_z);
  t.addWith(param::realList("domain_x", UnitKind::kLength,
                            "[x0, x1]: the substrate; powder pushed past x1 falls off and is "
                            "counted"),
            [](C& c, const Params& p, const std::string& name) {
              const auto& dx = p.realList(name);
              if (dx.size() != 2 || !(dx[1] > dx[0]))
                throw ParamError(name, "domain_x must be [x0, x1] with x0 < x1");
              c.x0 = dx[0], c.x1 = dx[1];
            });
  t.add(param::real("width", UnitKind::kLength, "periodic width along y (spec 0.65 mm)")
            .def("650 um")
            .positive(),
        &C::width);
  t.add(param::real("speed", UnitKind::kVelocity, "recoater speed v along +x")
            .def("0.1 m/s")
            .positive(),
        &C::speed);
  // An auto position: its flag set, the position left at 0.
  auto autoFlag = [](double C::*value, bool C::*is_auto) {
    return [value, is_auto](C& c, const Params& p, const std::string& name) {
      c.*is_auto = p.isAuto(name);
      if (!(c.*is_auto)) c.*value = p.real(name);
    };
  };
  t.addWith(param::real("start_x", UnitKind::kLength,
                        "recoater's start (its lowest point's x); auto: just behind the powder")
                .def("auto")
                .allowAuto(),
            autoFlag(&C::start_x, &C::start_auto));
  t.addWith(param::real("end_x", UnitKind::kLength,
                        "where it stops; auto: x1, where its lowest point leaves the substrate")
                .def("auto")
                .allowAuto(),
            autoFlag(&C::end_x, &C::end_auto));
  t.add(
      param::boolean("settle_pile", "let the powder fall and settle before spreading").def("true"),
      &C::settle_before);
  t.addWith(param::real("freeze_depth", UnitKind::kLength,
                        "bodies whose top lies more than this below the previous layer's top "
                        "are frozen; auto: none")
                .def("auto")
                .allowAuto()
                .nonNegative(),
            autoFlag(&C::freeze_depth, &C::freeze_auto));
  t.add(param::real("output_interval", UnitKind::kTime, "time between series rows")
            .def("0.2 ms")
            .positive(),
        &C::output_interval);
  t.add(param::boolean("snapshots", "write a bed file at every output").def("false"),
        &C::snapshots);
  t.addWith(param::realList("snapshot_times", UnitKind::kTime,
                            "[t1, t2, ...], increasing: a bed file (bed_NNNN.h5, as snapshots "
                            "writes them) at the first output at or after each time since the "
                            "spread began (the pile's settle included), e.g. mid-pass views "
                            "as the spec's Figures 7-9; unset: none")
                .optional(),
            [](C& c, const Params& p, const std::string& name) {
              if (!p.isSet(name)) return;
              c.snapshot_times = p.realList(name);
              for (std::size_t k = 0; k < c.snapshot_times.size(); ++k)
                if (!(c.snapshot_times[k] >= 0.0) ||
                    (k > 0 && !(c.snapshot_times[k] > c.snapshot_times[k - 1])))
                  throw ParamError(name, "snapshot_times must be increasing times, none negative");
            });
  t.add(param::choice("back_wall", {"none", "plane", "box"},
                      "a wall on the feed side that holds the pile's rear while it settles and "
                      "during the pass: none, a plane facing +x (infinitely high), or a box "
                      "standing on the substrate")
            .def("none"),
        &C::back_wall, {C::BackWall::kNone, C::BackWall::kPlane, C::BackWall::kBox});
  t.addWith(param::real("back_wall_x", UnitKind::kLength,
                        "the back wall's face (on the substrate); auto: just behind the powder")
                .def("auto")
                .allowAuto(),
            autoFlag(&C::back_x, &C::back_auto));
  t.add(param::real("back_wall_height", UnitKind::kLength,
                    "box back wall: height above the substrate")
            .def("2 mm")
            .positive(),
        &C::back_height);
  t.add(param::real("back_wall_thickness", UnitKind::kLength, "box back wall: thickness along x")
            .def("100 um")
            .positive(),
        &C::back_thickness);
  t.add(param::string("back_wall_material", "back wall material").def("steel_316L").material(),
        &C::back_material);
  t.add(param::boolean("pile_cache",
                       "keep the settled pile in the run's cache folder (a sweep's is shared) and "
                       "reuse it in every case with the same powder and settle, bit for bit")
            .def("true"),
        &C::pile_cache);
  t.add(dem::checkpointIntervalParam(), &C::checkpoint_interval);
  t.check([](const C& c) {
    if (c.back_wall != C::BackWall::kNone && !c.back_auto && !(c.back_x >= c.x0 && c.back_x < c.x1))
      throw ParamError("back_wall_x", "back_wall_x must lie on the substrate, in domain_x");
  });
  t.add(param::string("recoater_material", "recoater material").def("steel_316L").material(),
        &C::recoater_material);
  t.add(param::string("substrate_material", "substrate material").def("steel_316L").material(),
        &C::substrate_material);
  t.include(dem::contactTable(), &C::engine);
  t.include(dem::settleTable("50 ms"), &C::settle);
  t.include(dem::timeStepTable(), &C::engine);
  m.params = t.specs();
  m.make = [t](const Params& p) -> std::unique_ptr<Module> {
    C c = t.read(p);
    return std::make_unique<SpreadModule>(std::move(c));
  };
  m.facts = [t](const Params& p, const PortFacts& in) {
    const ProductFacts powder = dem::inputFacts(in, "powder");
    // Periodic along y over the width; the engine's skin is automatic here.
    const C c = t.read(p);
    dem::checkPeriodicLength(powder, c.width, 'y', 0.0, "width");
    // Powder that lies wholly beside the substrate falls past it: nothing to spread.
    const double dx[2] = {c.x0, c.x1};
    const auto lo = powder.find(facts::kXLo), hi = powder.find(facts::kXHi);
    if (lo != powder.end() && hi != powder.end() && (hi->second < dx[0] || lo->second > dx[1]))
      throw ParamError("domain_x", "the powder it gets lies at x = " +
                                       formatQuantity(lo->second, UnitKind::kLength) + " to " +
                                       formatQuantity(hi->second, UnitKind::kLength) +
                                       ", wholly beside the substrate (domain_x " +
                                       formatQuantity(dx[0], UnitKind::kLength) + " to " +
                                       formatQuantity(dx[1], UnitKind::kLength) +
                                       "): it would fall past it; place it over the substrate");
    // The layer: the bodies left on the substrate.
    ProductFacts bed = dem::movedBodies(powder);
    bed[facts::kXLo] = dx[0], bed[facts::kXHi] = dx[1];
    return PortFacts{{"bed", bed}};
  };
  m.cost = [t](const Params& p) {
    // The settles at most, and the pass over the substrate.
    CostHint h;
    const C c = t.read(p);
    h.simulated_time = (c.settle_before ? 2.0 : 1.0) * c.settle.max_time + (c.x1 - c.x0) / c.speed;
    h.time_step = c.engine.dt;
    return h;
  };
  registry.add(std::move(m));
}

}  // namespace powderbed
