// Engine benchmark: the settled 16,000-sphere bed of ../shared/data/bed16k.xyz with the
// PA12 properties of its header, gravity, dt = 1e-7 s, 5,000 steps, periodic in x and y
// (1.2 mm) on a floor plane. One line per run:
//   threads=T particles=N steps=S wall_s=W particle_steps_per_s=P contacts=C peak_rss_mb=M
// Each configuration runs in its own process, so peak RSS is its own, --repeat times
// (default 3); the fastest run is printed, since other load on a shared machine only
// ever slows a run down.
//   dem_bench [--bed FILE] [--steps S] [--repeat N] [--only THREADS TILE]
//   dem_bench --mixed [--steps S]     (the size-ratio case, multi-level grid vs one grid)
//   dem_bench --composite [--steps S] (5,000 glass fibres among 5,000 PA12 clumps, made by
//                                      the powder generator, falling onto a plate)
//   dem_bench --figure7 [--steps S] [--pile FILE] (the spec's Figure 7 powder settled into a
//                                      pile, the roller at it; best of --repeat per thread count)
//   dem_bench --figure7 --checkpoint-cost (size and seconds of a checkpoint of that job, and of
//                                      taking it up again)
//   dem_bench --contended ...         (any of the above with a core-burning process beside
//                                      it, started and stopped here: lines get contended=1)
//   dem_bench --fixed-team ...        (threads as asked throughout, no adaptive team: the
//                                      engine as it was before issue 20, for comparison)
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "bed_io/bed_io.hpp"
#include "core_probe.hpp"
#include "dem/engine.hpp"
#include "particle_io/particle_file.hpp"
#include "powderbed/builtin_modules.hpp"
#include "powderbed/pipeline.hpp"

using namespace powderbed;

namespace {

bool g_contended = false;
bool g_fixed_team = false;  // --fixed-team: no adaptive thread team (the engine before issue 20)

// One other process keeping one core busy, as a build, a browser or another job on a
// shared node does, for as long as this object lives (only with --contended).
class CoreBurner {
 public:
  CoreBurner() {
    if (!g_contended) return;
    pid_ = fork();
    if (pid_ == 0) {
      volatile unsigned long long x = 0;
      for (;;)
        x = x + 1;
    }
    usleep(100000);  // let the scheduler see it
  }
  ~CoreBurner() {
    if (pid_ <= 0) return;
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
  CoreBurner(const CoreBurner&) = delete;
  CoreBurner& operator=(const CoreBurner&) = delete;

 private:
  pid_t pid_ = -1;
};

const char* contendedField() {
  return g_contended ? " contended=1" : "";
}

// On a two-thread line (not contended): core_probe.hpp's L1 streaming speed-up of the two
// cores and the cache-line handoff between them, measured when the line is printed, right
// after the runs: which machine the figure had (bench/README.md).
std::string coresField(int threads) {
  if (threads < 2 || g_contended) return "";
  char buf[64];
  const double l1 = bench::l1PairSpeedup();
  std::snprintf(buf, sizeof buf, " l1_pair_speedup=%.2f handoff_ns=%.0f", l1,
                bench::handoffNsNow());
  return buf;
}

// The bed as x y z r rows (particle_io reads the file; bad rows by file:line).
std::vector<std::array<double, 4>> readBed(const std::string& path) {
  std::vector<std::array<double, 4>> out;
  try {
    for (const auto& r : readParticleFile(path, ParticleFormat::kAuto).rows)
      out.push_back({r.p[0], r.p[1], r.p[2], r.r});
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dem_bench: %s\n", e.what());
    std::exit(2);
  }
  return out;
}

struct Result {
  double wall_s = 0.0;
  char line[256] = {0};
};

Result runOne(const std::vector<std::array<double, 4>>& rows, int threads, int tile,
              long long steps) {
  MaterialTable t;
  const auto pa12 = t.add({"PA12", 1020.0, 3.9e6, 0.39, 0.5, 0.5, 0.0, {}});
  BodyStore b;
  const double L = 1.2e-3;
  for (int ty = 0; ty < tile; ++ty)
    for (int tx = 0; tx < tile; ++tx)
      for (const auto& r : rows)
        b.addSphere({r[0] + tx * L, r[1] + ty * L, r[2]}, r[3], pa12, 1020.0);
  dem::EngineSettings s;
  s.dt = 1e-7;
  s.gravity = {0, 0, -9.81};
  s.periodic = {true, true, false};
  s.periodic_hi = {tile * L, tile * L, 0};
  s.threads = threads;
  s.skin = 5e-6;  // 0.1 d, as the LIGGGHTS run (neighbor 5e-6 bin)
  s.adaptive_threads = !g_fixed_team;
  dem::WallSpec floor;
  floor.name = "floor";
  floor.material = pa12;
  dem::Engine eng(std::move(b), t, s, {floor});
  const auto t0 = std::chrono::steady_clock::now();
  eng.step(steps);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  const std::size_t n = eng.bodies().size();
  Result r;
  r.wall_s = wall;
  std::snprintf(r.line, sizeof r.line,
                "threads=%d particles=%zu steps=%lld wall_s=%.3f particle_steps_per_s=%.4g "
                "contacts=%zu peak_rss_mb=%.1f%s%s",
                threads, n, steps, wall, static_cast<double>(n) * steps / wall, eng.contactCount(),
                ru.ru_maxrss / 1024.0, contendedField(), g_fixed_team ? " fixed_team=1" : "");
  const auto st = eng.stats();
  const auto team = eng.teamReport();
  std::fprintf(stderr,
               "  %s (rebuilds=%lld verlet_pairs=%zu grid_levels=%d threads_at_end=%d "
               "contended_windows=%lld/%lld last_core_share=%.2f)\n",
               r.line, st.rebuilds, st.pairs, st.levels, team.in_use, team.contended_windows,
               team.windows, team.core_share);
  return r;
}

// A wide size ratio: 64 spheres of r = 40 um among ~20,000 of r = 5 um (ratio 8), all
// moving at 0.5 m/s in random directions, so the neighbour lists are rebuilt often. Run
// with the multi-level grid and with one grid for all sizes.
void runMixed(int levels, long long steps) {
  MaterialTable t;
  const auto pa12 = t.add({"PA12", 1020.0, 3.9e6, 0.39, 0.5, 0.5, 0.0, {}});
  BodyStore b;
  const double L = 480e-6, big = 40e-6, small = 5e-6;
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 4; ++i)
        b.addSphere({(i + 0.5) * 120e-6, (j + 0.5) * 120e-6, (k + 0.5) * 120e-6}, big, pa12,
                    1020.0);
  for (int k = 0; k < 30; ++k)
    for (int j = 0; j < 30; ++j)
      for (int i = 0; i < 30; ++i) {
        const double p[3] = {(i + 0.5) * 16e-6, (j + 0.5) * 16e-6, (k + 0.5) * 16e-6};
        bool free = true;
        for (std::size_t q = 0; q < 64 && free; ++q) {
          const double dx = p[0] - b.px[q], dy = p[1] - b.py[q], dz = p[2] - b.pz[q];
          free = dx * dx + dy * dy + dz * dz > (big + small + 1e-6) * (big + small + 1e-6);
        }
        if (free) b.addSphere({p[0], p[1], p[2]}, small, pa12, 1020.0);
      }
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  for (std::size_t i = 0; i < b.size(); ++i) {
    double v[3] = {g(rng), g(rng), g(rng)};
    const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    b.vx[i] = 0.5 * v[0] / n, b.vy[i] = 0.5 * v[1] / n, b.vz[i] = 0.5 * v[2] / n;
  }
  dem::EngineSettings s;
  s.gravity = {0, 0, 0};
  s.periodic = {true, true, true};
  s.periodic_hi = {L, L, L};
  s.max_grid_levels = levels;
  const auto t0 = std::chrono::steady_clock::now();
  dem::Engine eng(std::move(b), t, s);
  eng.step(steps);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto st = eng.stats();
  std::printf(
      "mixed grid_levels=%d particles=%zu steps=%lld wall_s=%.3f rebuilds=%lld "
      "rebuild_ms_each=%.2f verlet_pairs=%zu contacts=%zu\n",
      st.levels, eng.bodies().size(), steps, wall, st.rebuilds,
      1e3 * st.rebuild_seconds / static_cast<double>(st.rebuilds), st.pairs, eng.contactCount());
  std::fflush(stdout);
}

// A fingerprint of an end state (positions and velocities, bit for bit), to show that a
// change kept the bits.
std::uint64_t fingerprint(const BodyStore& b) {
  std::uint64_t h = 1469598103934665603ULL;
  for (const auto* arr : {&b.px, &b.py, &b.pz, &b.vx, &b.vy, &b.vz})
    for (double x : *arr) {
      std::uint64_t u;
      std::memcpy(&u, &x, sizeof u);
      h = (h ^ u) * 1099511628211ULL;
    }
  return h;
}

// Where a run's time went, per step (what scales and what does not): the phases' time
// since `from` (the engine's totals at the start of the timed steps).
void printPhases(const char* name, int threads, const dem::Engine::Stats::Phases& to,
                 const dem::Engine::Stats::Phases& from, long long steps) {
  const double per = 1e3 / static_cast<double>(steps);
  auto ms = [&](double dem::Engine::Stats::Phases::*m) { return (to.*m - from.*m) * per; };
  using P = dem::Engine::Stats::Phases;
  std::printf(
      "%s phases threads=%d ms_per_step: kick_drift=%.3f move_walls=%.3f positions=%.3f "
      "rebuild=%.3f pairs=%.3f segments=%.3f bonds=%.3f walls=%.3f kick=%.3f check=%.3f\n",
      name, threads, ms(&P::kick_drift), ms(&P::move_walls), ms(&P::positions), ms(&P::rebuild),
      ms(&P::pairs), ms(&P::segments), ms(&P::bonds), ms(&P::walls), ms(&P::kick), ms(&P::check));
}

// 5,000 PA12 clumps (default size table and shapes) and 5,000 fibres (8 um x 80-120 um)
// from the powder generator as a loose cloud over a plate, periodic in x and y; timed
// while they fall and collide, on 1 and 2 threads.
void runComposite(long long steps) {
  ModuleRegistry reg;
  initialize(reg);
  const std::string dir = "/tmp/powderbed-bench-composite";
  std::filesystem::create_directories(dir);
  const std::string text =
      "nodes:\n  gen:\n    module: powder_generator\n    params:\n"
      "      polymer_count: 5000\n      fibre_count: 5000\n      solid_fraction: 35 %\n"
      "      region_x: [0 um, 1500 um]\n      region_y: [0 um, 650 um]\n"
      "      region_z_min: 5 um\n";
  // The cloud is kept beside the config, keyed by its text (the generator's run is 47 s
  // here, five times the timed steps); delete the folder after changing the generator.
  std::uint64_t key = 1469598103934665603ULL;
  for (unsigned char ch : text)
    key = (key ^ ch) * 1099511628211ULL;
  char name[64];
  std::snprintf(name, sizeof name, "/cloud_%016llx.h5", static_cast<unsigned long long>(key));
  const std::string cache = dir + name;
  MaterialTable mats;
  BodyStore bodies;
  double gen_s = 0.0;
  if (std::filesystem::is_regular_file(cache)) {
    bodies = readBedFile(cache, mats).bodies;
  } else {
    const std::string file = dir + "/gen.yaml";
    std::ofstream(file) << text;
    const PipelineSpec spec = parsePipeline(loadConfigFile(file), file);
    const ModuleInfo* info = reg.find("powder_generator");
    std::vector<Diagnostic> errors;
    const Params p =
        resolveParams(info->params, &spec.nodes[0].params, {}, "gen", spec.nodes[0].mark, errors);
    if (!errors.empty()) {
      std::fprintf(stderr, "%s\n", errors[0].str().c_str());
      std::exit(2);
    }
    Logger log;
    log.setStderrLevel(LogLevel::kWarn);
    MetricsSink sink;
    RunContext::Shared shared;
    shared.run_dir = dir;
    shared.logger = &log;
    shared.metrics = &sink;
    shared.materials = &mats;
    RunContext ctx(shared, "gen", dir + "/gen", {}, -1);
    PortData io;
    const auto g0 = std::chrono::steady_clock::now();
    info->make(p)->run(ctx, io);
    gen_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - g0).count();
    bodies = std::dynamic_pointer_cast<const ParticlesProduct>(io.outputs()["particles"])->bodies;
    BedProduct cloud;
    cloud.bodies = bodies;
    writeBedFile(cloud, mats, cache);
  }
  // Random velocities of 0.2 m/s: the cloud is dense (0.35), so collisions start at once.
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  for (std::size_t i = 0; i < bodies.size(); ++i) {
    double v[3] = {g(rng), g(rng), g(rng)};
    const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    bodies.vx[i] = 0.2 * v[0] / n, bodies.vy[i] = 0.2 * v[1] / n, bodies.vz[i] = 0.2 * v[2] / n;
  }
  // A fibre moves as one: its nodes share the first node's velocity.
  for (std::size_t k = 0; k < bodies.bondCount(); ++k) {
    const int a = bodies.bond_a[k], c = bodies.bond_b[k];
    bodies.vx[c] = bodies.vx[a], bodies.vy[c] = bodies.vy[a], bodies.vz[c] = bodies.vz[a];
  }
  std::size_t elements = bodies.memberCount() + bodies.bondCount();
  for (std::size_t i = 0; i < bodies.size(); ++i)
    elements += bodies.kind[i] == BodyKind::kSphere;
  std::printf(
      "composite bodies=%zu clumps+spheres=%zu fibres=%zu contact_elements=%zu "
      "generation_s=%.1f%s\n",
      bodies.size(), bodies.size() - 2 * bodies.fibreCount(), bodies.fibreCount(), elements, gen_s,
      gen_s == 0.0 ? " (the cloud from the cache)" : "");
  std::uint64_t first = 0;
  for (int threads : {1, 2}) {
    dem::EngineSettings s;
    s.threads = threads;
    s.adaptive_threads = !g_fixed_team;
    s.periodic = {true, true, false};
    s.periodic_hi = {1500e-6, 650e-6, 0};
    dem::WallSpec plate;
    plate.material = mats.find("steel_316L");
    dem::Engine eng(bodies, mats, s, {plate});
    eng.step(200);  // warm up, first rebuilds
    const auto warm = eng.stats().phases;
    double wall = 0.0;
    {
      CoreBurner burner;
      const auto t0 = std::chrono::steady_clock::now();
      eng.step(steps);
      wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    const auto st = eng.stats();
    const auto team = eng.teamReport();
    printPhases("composite", threads, st.phases, warm, steps);
    const std::uint64_t state = fingerprint(eng.bodies());
    if (threads == 1) first = state;
    std::printf(
        "composite threads=%d steps=%lld dt=%.3g wall_s=%.3f element_steps_per_s=%.3g "
        "body_steps_per_s=%.3g contacts=%zu segment_pairs=%zu verlet_pairs=%zu "
        "rebuilds=%lld rebuild_ms_each=%.1f state=%016llx threads_at_end=%d "
        "contended_windows=%lld/%lld%s%s%s%s\n",
        threads, steps, eng.dt(), wall, static_cast<double>(elements) * steps / wall,
        static_cast<double>(bodies.size()) * steps / wall, eng.contactCount(), st.segment_pairs,
        st.pairs, st.rebuilds, 1e3 * st.rebuild_seconds / std::max<long long>(1, st.rebuilds),
        static_cast<unsigned long long>(state), team.in_use, team.contended_windows, team.windows,
        threads == 2 ? (state == first ? " identical_to_1_thread=1" : " identical_to_1_thread=0")
                     : "",
        contendedField(), g_fixed_team ? " fixed_team=1" : "", coresField(threads).c_str());
    std::fflush(stdout);
  }
}

// The spec's Figure 7 job: its powder settled into a pile on the substrate
// (bench/data/figure7_pile.h5, made by bench/figure7_pile.yaml), the spread module's
// walls (substrate, catch plane) and its roller (R = 10 mm, 0.1 m/s, counter-rotating,
// its lowest point at H = 150 um) placed where the spread module starts it, where its
// surface first touches the pile (or where a `roller` wall of the file stands, for a
// snapshot taken mid-pass), at the spec's step (Eqs. 15-16). `steps` steps per run,
// best of `repeat` runs per thread count, each from the file's state in a fresh engine;
// the 1- and 2-thread end states are compared bit for bit.
void runFigure7(const std::string& file, long long steps, int repeat, bool checkpoint_cost) {
  if (!std::filesystem::is_regular_file(file)) {
    std::fprintf(stderr,
                 "dem_bench: no pile at %s; make it with\n"
                 "  build/bin/powderbed run bench/figure7_pile.yaml --threads 1 --out "
                 "/tmp/figure7_pile\n  cp /tmp/figure7_pile/settle/bed_final.h5 %s\n",
                 file.c_str(), file.c_str());
    std::exit(2);
  }
  MaterialTable mats;
  const BedProduct bed = readBedFile(file, mats);
  // What fell off the substrate does not belong to the job.
  std::vector<char> keep(bed.bodies.size(), 1);
  for (std::size_t i = 0; i < keep.size(); ++i)
    keep[i] = bed.bodies.pz[i] > -100e-6 && bed.bodies.px[i] > 0 && bed.bodies.px[i] < 5e-3;
  const BodyStore bodies = bed.bodies.select(keep);
  // The periodic width is the file's where it has one (a spread's checkpoint or bed of a
  // narrower case, as the dt study's 270 um), else the spec's 650 um.
  const double W = bed.periodic[1] && bed.domain_max[1] > bed.domain_min[1]
                       ? bed.domain_max[1] - bed.domain_min[1]
                       : 650e-6;
  const double H = 150e-6, R = 10e-3, v = 0.1, x0 = 0, x1 = 5e-3;
  double start = 1e300;
  bool from_file = false;
  // The file's roller where it is at work; a roller parked above the pile (the spread's
  // pile settle keeps it 1 m up, so a bed file of that phase has it there) is not placed
  // yet: the first touch, as for a file without one.
  for (const auto& w : bed.walls)
    if (w.name == "roller" && w.position[2] - w.radius < 0.1)
      start = w.position[0], from_file = true;
  if (!from_file) {
    for (std::size_t i = 0; i < bodies.size(); ++i) {
      if (bodies.pz[i] + bodies.radius[i] <= H) continue;
      const double dz = bodies.pz[i] - (H + R), reach = R + bodies.radius[i];
      start =
          std::min(start, bodies.px[i] - std::sqrt(std::max(0.0, reach * reach - dz * dz)) - 2e-6);
    }
  }
  // A spread layer (nothing above the gap): the roller past the substrate's end, as in
  // the layer's settle.
  const bool layer = start == 1e300;
  if (layer) start = x1 + R;
  std::size_t elements = bodies.memberCount() + bodies.bondCount();
  for (std::size_t i = 0; i < bodies.size(); ++i)
    elements += bodies.kind[i] == BodyKind::kSphere;
  std::printf(
      "figure7 pile=%s bodies=%zu fibres=%zu contact_elements=%zu pile_time_s=%.4g "
      "width_um=%.1f roller_x_um=%.1f (%s)\n",
      file.c_str(), bodies.size(), bodies.fibreCount(), elements, bed.time, W * 1e6, start * 1e6,
      from_file ? "from the file" : layer ? "a layer: past the substrate, at rest" : "first touch");
  std::fflush(stdout);
  std::vector<dem::WallSpec> walls(3);
  walls[0].name = "substrate";
  walls[0].shape = dem::WallSpec::Shape::kBox;
  walls[0].material = mats.find("steel_316L");
  walls[0].position = {0.5 * (x0 + x1), 0.5 * W, -50e-6};
  walls[0].half_extent = {0.5 * (x1 - x0), 10 * W + 1e-3, 50e-6};
  walls[1].name = "catch";
  walls[1].material = walls[0].material;
  walls[1].position = {0, 0, -2e-3};
  walls[2].name = "roller";
  walls[2].shape = dem::WallSpec::Shape::kCylinder;
  walls[2].material = walls[0].material;
  walls[2].position = {start, 0.5 * W, H + R};
  walls[2].direction = {0, 1, 0};
  walls[2].radius = R;
  walls[2].velocity = {layer ? 0.0 : v, 0, 0};
  walls[2].angular_velocity = {0, layer ? 0.0 : -v / R, 0};
  if (checkpoint_cost) {
    // What a checkpoint of the dem/spread/aor modules costs on this job: the engine's
    // whole state and a loop state the size of a Figure 7 spread's (300 series rows of
    // 16 columns), written as the step driver writes it (bed file, flushed to the disk,
    // renamed), read back and taken up by a fresh engine, which must go on exactly.
    dem::EngineSettings s;
    s.periodic = {false, true, false};
    s.periodic_hi = {0, W, 0};
    dem::Engine eng(bodies, mats, s, walls);
    eng.step(200);
    BedExtra extra;
    extra.texts.emplace_back("module", "spread");
    extra.numbers.emplace_back("rows", std::vector<double>(300 * 16, 1.0));
    const std::string path =
        (std::filesystem::temp_directory_path() / "dem_bench_checkpoint.h5").string();
    double write_best = 1e300, read_best = 1e300;
    bool exact = true;
    for (int k = 0; k < std::max(3, repeat); ++k) {
      const auto t0 = std::chrono::steady_clock::now();
      writeBedFile(eng.snapshot(), mats, path, &extra);
      const auto t1 = std::chrono::steady_clock::now();
      MaterialTable m2 = mats;
      BedExtra back;
      const BedProduct b = readBedFile(path, m2, &back);
      dem::Engine again(b.bodies, m2, s, walls, b.engine_state.get());
      const auto t2 = std::chrono::steady_clock::now();
      exact = exact && again.resumedExactly();
      write_best = std::min(write_best, std::chrono::duration<double>(t1 - t0).count());
      read_best = std::min(read_best, std::chrono::duration<double>(t2 - t1).count());
    }
    std::printf(
        "case=figure7_checkpoint bytes=%llu write_s=%.3f resume_s=%.3f resumed_exactly=%d "
        "contacts=%zu (best of %d)\n",
        static_cast<unsigned long long>(std::filesystem::file_size(path)), write_best, read_best,
        exact ? 1 : 0, eng.contactCount(), std::max(3, repeat));
    std::filesystem::remove(path);
    return;
  }
  // The repeats alternate between the thread counts (1, 2, 1, 2, ...), so that the
  // machine's drift from minute to minute falls on both alike; best of each.
  struct Best {
    double wall = 1e300;
    std::size_t contacts = 0;
    double force = 0;
    std::vector<double> px;
    std::uint64_t fingerprint = 0;
    dem::Engine::Stats::Phases phases;
    dem::Engine::TeamReport team;
  };
  Best runs[2];
  for (int k = 0; k < repeat; ++k) {
    for (int threads : {1, 2}) {
      Best& r = runs[threads - 1];
      dem::EngineSettings s;
      s.threads = threads;
      s.adaptive_threads = !g_fixed_team;
      s.periodic = {false, true, false};
      s.periodic_hi = {0, W, 0};
      dem::Engine eng(bodies, mats, s, walls);
      double wall = 0.0;
      {
        CoreBurner burner;
        const auto t0 = std::chrono::steady_clock::now();
        eng.step(steps);
        wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      }
      std::fprintf(stderr, "  figure7 run %d threads=%d wall_s=%.3f threads_at_end=%d\n", k + 1,
                   threads, wall, eng.teamReport().in_use);
      if (wall < r.wall) {
        r.wall = wall;
        r.phases = eng.stats().phases;
        r.team = eng.teamReport();
        r.contacts = eng.contactCount();
        const auto f = eng.wallForce(2);
        r.force = std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
      }
      r.px = eng.bodies().px;
      r.fingerprint = fingerprint(eng.bodies());
      if (k == 0 && threads == 1)
        std::printf("figure7 dt=%.4g s rebuilds=%lld in %lld steps pairs=%zu segment_pairs=%zu\n",
                    eng.dt(), eng.stats().rebuilds, steps, eng.stats().pairs,
                    eng.stats().segment_pairs);
    }
  }
  for (int threads : {1, 2}) {
    const Best& r = runs[threads - 1];
    const double best = r.wall;
    const auto& phases = r.phases;
    const auto& team = r.team;
    printPhases("figure7", threads, phases, {}, steps);
    std::printf(
        "case=figure7 threads=%d elements=%zu steps=%lld wall_s=%.3f element_steps_per_s=%.3g "
        "contacts=%zu roller_force_n=%.3g state=%016llx threads_at_end=%d "
        "contended_windows=%lld/%lld refused_probes=%lld trials=%lld%s%s%s%s\n",
        threads, elements, steps, best, static_cast<double>(elements) * steps / best, r.contacts,
        r.force, static_cast<unsigned long long>(r.fingerprint), team.in_use,
        team.contended_windows, team.windows, team.refused_probes, team.trials,
        threads == 2
            ? (r.px == runs[0].px ? " identical_to_1_thread=1" : " identical_to_1_thread=0")
            : "",
        contendedField(), g_fixed_team ? " fixed_team=1" : "", coresField(threads).c_str());
    std::fflush(stdout);
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string bed = std::string(POWDERBED_SOURCE_DIR) + "/../shared/data/bed16k.xyz";
  long long steps = 5000;
  int only_threads = 0, only_tile = 0, repeat = 3;
  bool mixed = false, composite = false, figure7 = false, checkpoint_cost = false;
  std::string pile = std::string(POWDERBED_SOURCE_DIR) + "/bench/data/figure7_pile.h5";
  bool steps_given = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--bed") && i + 1 < argc) {
      bed = argv[++i];
    } else if (!std::strcmp(argv[i], "--steps") && i + 1 < argc) {
      steps = std::atoll(argv[++i]);
      steps_given = true;
    } else if (!std::strcmp(argv[i], "--figure7")) {
      figure7 = true;
    } else if (!std::strcmp(argv[i], "--checkpoint-cost")) {
      checkpoint_cost = true;
    } else if (!std::strcmp(argv[i], "--pile") && i + 1 < argc) {
      pile = argv[++i];
    } else if (!std::strcmp(argv[i], "--mixed")) {
      mixed = true;
    } else if (!std::strcmp(argv[i], "--composite")) {
      composite = true;
    } else if (!std::strcmp(argv[i], "--contended")) {
      g_contended = true;
    } else if (!std::strcmp(argv[i], "--fixed-team")) {
      g_fixed_team = true;
    } else if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc) {
      repeat = std::max(1, std::atoi(argv[++i]));
    } else if (!std::strcmp(argv[i], "--only") && i + 2 < argc) {
      only_threads = std::atoi(argv[++i]);
      only_tile = std::atoi(argv[++i]);
    } else {
      std::fprintf(
          stderr,
          "usage: dem_bench [--bed FILE] [--steps S] [--repeat N] [--only THREADS TILE] "
          "[--mixed | --composite | --figure7 [--pile FILE] [--checkpoint-cost]] [--contended] "
          "[--fixed-team]\n");
      return 2;
    }
  }
  if (figure7) {
    runFigure7(pile, steps_given ? steps : 2000, repeat, checkpoint_cost);
    return 0;
  }
  if (composite) {
    runComposite(steps);
    return 0;
  }
  if (mixed) {
    runMixed(8, steps);
    runMixed(1, steps);
    return 0;
  }
  const auto rows = readBed(bed);
  std::vector<std::array<int, 2>> configs = {{1, 1}, {2, 1}, {1, 2}, {2, 2}};  // (threads, tile)
  if (only_threads > 0) configs = {{only_threads, only_tile}};
  for (const auto& c : configs) {
    Result best;
    for (int k = 0; k < repeat; ++k) {
      int fd[2];
      if (pipe(fd) != 0) return 1;
      CoreBurner burner;  // started before the run's process, stopped after it
      const pid_t pid = fork();
      if (pid == 0) {
        close(fd[0]);
        const Result r = runOne(rows, c[0], c[1], steps);
        if (write(fd[1], &r, sizeof r) != static_cast<ssize_t>(sizeof r)) _exit(1);
        _exit(0);
      }
      close(fd[1]);
      Result r;
      const bool got = read(fd[0], &r, sizeof r) == static_cast<ssize_t>(sizeof r);
      close(fd[0]);
      int status = 0;
      waitpid(pid, &status, 0);
      if (!got || !WIFEXITED(status) || WEXITSTATUS(status) != 0) return 1;
      if (k == 0 || r.wall_s < best.wall_s) best = r;
    }
    std::printf("%s%s\n", best.line, coresField(c[0]).c_str());
    std::fflush(stdout);
  }
  return 0;
}
