// The DEM engine: velocity Verlet over a structure-of-arrays body store, contact
// spheres ("elements": spheres, clump members, fibre nodes) found by a multi-level cell
// grid into a Verlet list with a skin, Hertz-Mindlin-DMT contact forces per pair, and
// an ordered per-body gather so that any thread count gives bit-identical results.
// This file: the time step (Eqs. 15-16), construction, the step and the public API; the
// parts are in engine_impl.hpp and one file per job (neighbour_list, pair_contacts,
// walls, fibres, integrator, state_check, snapshot).
#include "dem/engine.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <limits>
#include <sstream>

#include "engine_impl.hpp"

namespace powderbed::dem {

double stableTimeStep(const BodyStore& b, const MaterialTable& mats) {
  double dt = std::numeric_limits<double>::infinity();
  auto consider = [&](double r, std::int32_t m) {
    const Material& mat = mats[m];
    dt = std::min(dt, 0.3 * r * std::sqrt(mat.density / mat.youngs_modulus));  // Eq. (15)
  };
  for (std::size_t i = 0; i < b.size(); ++i) {
    if (b.kind[i] == BodyKind::kClump) {
      for (int k = b.member_first[i]; k < b.member_first[i] + b.member_count[i]; ++k)
        consider(b.member_r[k], b.material[i]);
    } else {
      consider(b.radius[i], b.material[i]);
    }
  }
  for (std::size_t f = 0; f < b.fibreCount(); ++f) {
    const Material& mat = mats[b.fibre_material[f]];
    // 0.25 x Eq. (16), with d the fibre diameter.
    dt = std::min(
        dt, 0.25 * 0.8165 * 2.0 * b.fibre_radius[f] * std::sqrt(mat.density / mat.youngs_modulus));
    for (int k = b.fibre_first_bond[f]; k < b.fibre_first_bond[f] + b.fibre_bond_count[f]; ++k)
      dt = std::min(dt, 0.25 * b.bond_rest_length[k] * std::sqrt(mat.density / mat.youngs_modulus));
  }
  return dt;
}

double rayleighTime(double radius, const Material& mat) {
  return M_PI * radius * std::sqrt(mat.density / mat.shearModulus()) /
         (0.1631 * mat.poisson_ratio + 0.8766);
}

double bondPeriod(const BodyStore& b, const MaterialTable& mats) {
  double omega2 = 0.0;
  for (std::size_t k = 0; k < b.bondCount(); ++k) {
    const auto i = static_cast<std::size_t>(b.bond_a[k]), j = static_cast<std::size_t>(b.bond_b[k]);
    const Material& mat = mats[b.material[i]];
    const double l = b.bond_rest_length[k];
    const BondStiffness st =
        bondStiffness(mat.youngs_modulus, mat.shearModulus(), b.radius[i], l, 0.0, 0.0, 0.0);
    const double m = std::min(b.mass[i], b.mass[j]);
    const double J = std::min({b.ix[i], b.iy[i], b.iz[i], b.ix[j], b.iy[j], b.iz[j]});
    omega2 = std::max({omega2, 4.0 * st.kn / m, 4.0 * st.ks / m,
                       4.0 * (st.kb + 0.25 * st.ks * l * l) / J, 4.0 * st.kt / J});
  }
  return omega2 > 0 ? 2.0 * M_PI / std::sqrt(omega2) : std::numeric_limits<double>::infinity();
}

double ruleTimeStep(const BodyStore& b, const MaterialTable& mats, DtRule rule, double fraction) {
  if (rule == DtRule::kSpec) return stableTimeStep(b, mats);
  double t = bondPeriod(b, mats);
  for (std::size_t i = 0; i < b.size(); ++i) {
    const Material& mat = mats[b.material[i]];
    if (b.kind[i] == BodyKind::kClump) {
      for (int k = b.member_first[i]; k < b.member_first[i] + b.member_count[i]; ++k)
        t = std::min(t, rayleighTime(b.member_r[static_cast<std::size_t>(k)], mat));
    } else {
      t = std::min(t, rayleighTime(b.radius[i], mat));
    }
  }
  return fraction * t;
}

// The forces of a step, in the order that makes every thread count give the same bits:
// body sums start from gravity and external loads, then pairs (each body in pair order),
// fibre segments and bonds, then walls (each body over its elements in order).
namespace {

// Adds the seconds since `t` to `acc` and moves `t` on.
inline void lap(std::chrono::steady_clock::time_point& t, double& acc) {
  const auto now = std::chrono::steady_clock::now();
  acc += std::chrono::duration<double>(now - t).count();
  t = now;
}

}  // namespace

void Engine::Impl::contactForces() {
  auto t = std::chrono::steady_clock::now();
  initForces();
  pairForces();
  gatherShared();
  lap(t, phases.pairs);
  segmentForces();
  lap(t, phases.segments);
  bondForces();
  lap(t, phases.bonds);
  refreshWallFrames();
  if (wallNearStale()) refreshWallNear();
  addWallForces();
  sumWallLoads();
  lap(t, phases.walls);
}

void Engine::Impl::computeForces() {
  auto t = std::chrono::steady_clock::now();
  const bool again = needsRebuild(updateElementPositions());
  lap(t, phases.positions);
  if (again) {
    rebuild();  // which wraps positions and updates the elements again
    lap(t, phases.rebuild);
  }
  contactForces();
}

Engine::Engine(BodyStore bodies, const MaterialTable& materials, EngineSettings settings,
               std::vector<WallSpec> walls, const EngineState* resume)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  bodies.validate();
  m.b = std::move(bodies);
  m.mats = materials;
  m.s = settings;
  m.threads = std::max(1, settings.threads);
  m.parallel = m.threads > 1 && m.b.size() >= settings.parallel_min_bodies;
  m.team = ThreadTeam(settings.adaptive_threads && m.parallel ? m.threads : 1);
  for (std::size_t i = 0; i < m.b.size(); ++i)
    if (m.b.material[i] < 0 || static_cast<std::size_t>(m.b.material[i]) >= m.mats.size())
      throw std::invalid_argument("body id " + std::to_string(m.b.id[i]) +
                                  " has an unknown material");
  if (settings.dt_rule == DtRule::kRayleigh && !(settings.dt_fraction > 0))
    throw std::invalid_argument("dt_fraction must be positive");
  const double stable = ruleTimeStep(m.b, m.mats, settings.dt_rule, settings.dt_fraction);
  if (settings.dt <= 0.0) {
    m.dt = stable;
  } else {
    if (settings.dt > stable && !settings.force_dt) {
      std::ostringstream msg;
      msg << "time step " << settings.dt << " s is above the stable estimate " << stable << " s (";
      if (settings.dt_rule == DtRule::kSpec)
        msg << "Eq. 15" << (m.b.fibreCount() ? ", 0.25 x Eq. 16" : "");
      else
        msg << settings.dt_fraction << " x the Rayleigh time"
            << (m.b.fibreCount() ? " and the bond period" : "");
      msg << "); lower dt, use dt: auto, or set force_dt: true";
      throw TimeStepError(msg.str());
    }
    m.dt = settings.dt;
  }
  for (int k = 0; k < 3; ++k) {
    m.box_len[k] = settings.periodic[k] ? settings.periodic_hi[k] - settings.periodic_lo[k] : 0.0;
    if (settings.periodic[k] && !(m.box_len[k] > 0))
      throw std::invalid_argument("periodic bounds along " + std::string(1, "xyz"[k]) +
                                  " must have hi > lo");
  }
  for (auto& w : walls) {
    Impl::WallState ws;
    ws.spec = w;
    normaliseWall(ws.spec);
    if (w.material < 0 || static_cast<std::size_t>(w.material) >= m.mats.size())
      throw std::invalid_argument("wall '" + w.name + "' has an unknown material");
    m.wl.walls.push_back(ws);
  }
  const std::size_t n = m.b.size();
  for (auto* v : {&m.efx, &m.efy, &m.efz, &m.etx, &m.ety, &m.etz, &m.lx, &m.ly, &m.lz})
    v->assign(n, 0.0);
  m.acc.assign(n, Impl::Acc{});
  // Clumps carry their spin as world angular momentum L = R I R^T w.
  for (std::size_t i = 0; i < n; ++i) {
    if (m.b.kind[i] != BodyKind::kClump) continue;
    const double q[4] = {m.b.qw[i], m.b.qx[i], m.b.qy[i], m.b.qz[i]};
    const double w[3] = {m.b.wx[i], m.b.wy[i], m.b.wz[i]};
    double wb[3], L[3];
    toBody(q, w, wb);
    const double pib[3] = {wb[0] * m.b.ix[i], wb[1] * m.b.iy[i], wb[2] * m.b.iz[i]};
    toWorld(q, pib, L);
    m.lx[i] = L[0], m.ly[i] = L[1], m.lz[i] = L[2];
  }
  m.buildElements();
  double rmin = std::numeric_limits<double>::infinity();
  for (double r : m.el.e_r)
    rmin = std::min(rmin, r);
  m.skin = settings.skin > 0 ? settings.skin : (std::isfinite(rmin) ? 0.2 * rmin : 1e-6);
  m.wl.w_ux.assign(m.el.e_body.size() * m.wl.walls.size(), 0.0);
  m.wl.w_uy = m.wl.w_ux, m.wl.w_uz = m.wl.w_ux;
  m.wl.w_f.assign(3 * m.el.e_body.size() * m.wl.walls.size(), 0.0);
  m.wl.w_t = m.wl.w_f;
  m.wl.w_touch.assign(m.el.e_body.size() * m.wl.walls.size(), 0);
  m.setupLevels();
  m.setupBonds();
  m.el.e_key_old_ = m.el.e_key;
  if (resume && m.matchesExactly(*resume)) {
    m.restoreExact(*resume);
    m.last_good = m.b;
    m.last_good_step = m.steps;
    return;
  }
  if (resume) m.restoreKeyed(*resume);
  m.rebuild();
  // Largest initial overlap relative to the smaller radius, for error messages.
  for (const auto& P : m.pl.pairs) {
    const auto a = P.a, bb = P.b;
    const auto sh = m.shift(P);
    const double dx = m.el.es[bb].x + sh[0] - m.el.es[a].x,
                 dy = m.el.es[bb].y + sh[1] - m.el.es[a].y,
                 dz = m.el.es[bb].z + sh[2] - m.el.es[a].z;
    const double ov = m.el.e_r[a] + m.el.e_r[bb] - std::sqrt(dx * dx + dy * dy + dz * dz);
    if (ov > 0)
      m.max_initial_overlap =
          std::max(m.max_initial_overlap, ov / std::min(m.el.e_r[a], m.el.e_r[bb]));
  }
  m.contactForces();  // the elements are placed by rebuild()
  m.last_good = m.b;
}

Engine::~Engine() = default;

namespace {

double wallSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The calling thread's CPU time: below the wall time while it waits for a core.
double threadCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

}  // namespace

// The team's quick check (ThreadTeam::checkPending): empty parallel regions on the full
// team, a fork and a join each. With every thread on a core one takes microseconds (on
// this project's VM the first, which wakes the sleeping threads, about 0.1 ms; some tens
// of microseconds for dozens of threads); while a thread waits in the run queue behind
// another process, a region waits for it a time slice (5-17 ms measured here). So a
// region over 2 ms fails the check at once, whatever the team's size.
bool Engine::Impl::coresAnswer(int size) const {
  constexpr int kRegions = 16;
  constexpr double kSlow = 2e-3;  // s
  for (int k = 0; k < kRegions; ++k) {
    const double t0 = wallSeconds();
#pragma omp parallel num_threads(size)
    {
#pragma omp barrier
    }
    if (wallSeconds() - t0 > kSlow) return false;
  }
  return true;
}

// The largest team whose threads all get their cores: the full team if it does (one
// check, the common case), else halving the way down (a team that gets its cores says
// so of every smaller one). With 2 threads: the full team or one, as one check answers.
int Engine::Impl::largestAnswering() const {
  const int full = s.threads;
  if (coresAnswer(full)) return full;
  int lo = 1, hi = full - 1;  // lo: one thread needs no check
  while (lo < hi) {
    const int mid = (lo + hi + 1) / 2;
    if (coresAnswer(mid))
      lo = mid;
    else
      hi = mid - 1;
  }
  return lo;
}

void Engine::step(long long n) {
  Impl& m = *impl_;
  const bool adapt = m.team.requested() > 1;
  auto check = [&m] {
    m.team.checkedSize(m.largestAnswering());
    if (m.team.size() != m.threads) m.setTeam(m.team.size());
  };
  if (adapt) {
    if (m.team.checkPending()) check();  // the start
    m.team.restart(wallSeconds(), threadCpuSeconds());
  }
  for (long long k = 0; k < n; ++k) {
    // Per-pair forces are kept only for the step a snapshot can see.
    m.pl.record_pair_forces = k + 1 == n;
    auto t = std::chrono::steady_clock::now();
    m.kickDrift();
    lap(t, m.phases.kick_drift);
    m.moveWalls();
    lap(t, m.phases.move_walls);
    m.computeForces();
    t = std::chrono::steady_clock::now();
    m.kick();
    if (!m.wl.load_watches.empty()) m.accumulateLoads();
    lap(t, m.phases.kick);
    m.time += m.dt;
    ++m.steps;
    m.checkState();
    lap(t, m.phases.check);
    if (adapt) {
      const double now = wallSeconds();
      if (m.team.windowDone(now)) {
        const bool changed = m.team.closeWindow(now, threadCpuSeconds());
        if (m.team.checkPending()) {
          check();  // before a probe of the full team, or a trial of a team over 2
        } else if (changed) {
          m.setTeam(m.team.size());
        }
      }
    }
  }
}

void Engine::setTeamSize(int threads) {
  Impl& m = *impl_;
  m.setTeam(std::clamp(threads, 1, std::max(1, m.s.threads)));
}

int Engine::threadsInUse() const {
  return impl_->parallel ? impl_->threads : 1;
}

std::string contentionNote(const Engine::TeamReport& team) {
  if (!team.contended) return "";
  char buf[200];
  if (team.in_use == 1 && team.requested > 1)
    std::snprintf(buf, sizeof buf,
                  "another process is competing for the cores: running on %d of %d threads, "
                  "which measured faster",
                  team.in_use, team.requested);
  else if (team.in_use < team.requested)
    std::snprintf(buf, sizeof buf,
                  "another process is competing for the cores: running on %d of %d threads, "
                  "as many as got a core each",
                  team.in_use, team.requested);
  else
    std::snprintf(buf, sizeof buf,
                  "another process is competing for the cores: the stepping thread had %.0f %% "
                  "of a core",
                  100.0 * team.core_share);
  return buf;
}

std::string oneThreadNote(const Engine::TeamReport& team) {
  if (!team.one_measured_faster || team.in_use >= team.requested) return "";
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "running on %d of %d threads: with nothing else competing, one thread measured "
                "faster than %d on these cores (tried again now and then)",
                team.in_use, team.requested, team.requested);
  return buf;
}

Engine::TeamReport Engine::teamReport() const {
  const ThreadTeam& t = impl_->team;
  TeamReport r;
  r.requested = std::max(1, impl_->s.threads);
  r.in_use = threadsInUse();
  r.contended = t.requested() > 1 && t.contended();
  r.core_share = t.lastShare();
  r.windows = t.windows();
  r.contended_windows = t.contendedWindows();
  r.refused_probes = t.refusedProbes();
  r.one_measured_faster = t.requested() > 1 && t.oneMeasuredFaster();
  r.trials = t.trials();
  return r;
}

double Engine::dt() const {
  return impl_->dt;
}
double Engine::time() const {
  return impl_->time;
}
long long Engine::stepCount() const {
  return impl_->steps;
}
const BodyStore& Engine::bodies() const {
  return impl_->b;
}
const BodyStore& Engine::lastGoodState() const {
  return impl_->last_good;
}

void Engine::setFrozen(std::int64_t id, bool frozen) {
  Impl& m = *impl_;
  const std::size_t i = m.b.indexOf(id);
  if (frozen) {
    m.b.flags[i] |= kBodyFrozen;
    m.b.vx[i] = m.b.vy[i] = m.b.vz[i] = m.b.wx[i] = m.b.wy[i] = m.b.wz[i] = 0.0;
    m.lx[i] = m.ly[i] = m.lz[i] = 0.0;
  } else {
    m.b.flags[i] &= static_cast<std::uint8_t>(~kBodyFrozen);
  }
}

void Engine::removeBody(std::int64_t id) {
  Impl& m = *impl_;
  const std::size_t i = m.b.indexOf(id);
  std::vector<std::size_t> which{i};
  if (m.b.fibre[i] >= 0)
    for (std::size_t j = 0; j < m.b.size(); ++j)
      if (m.b.fibre[j] == m.b.fibre[i] && j != i) which.push_back(j);
  for (std::size_t j : which) {
    setFrozen(m.b.id[j], true);
    m.b.flags[j] |= kBodyRemoved;
  }
  m.force_rebuild = true;
}

std::size_t Engine::removeBodiesWhere(
    const std::function<bool(const BodyStore&, std::size_t)>& leaves) {
  const BodyStore& b = impl_->b;
  std::vector<std::int64_t> out;
  for (std::size_t i = 0; i < b.size(); ++i)
    if (!(b.flags[i] & kBodyRemoved) && leaves(b, i)) out.push_back(b.id[i]);
  for (auto id : out)
    if (!(b.flags[b.indexOf(id)] & kBodyRemoved)) removeBody(id);  // else: went with its fibre
  std::size_t gone = 0;
  for (std::size_t i = 0; i < b.size(); ++i)
    gone += (b.flags[i] & kBodyRemoved) != 0;
  return gone;
}

void Engine::setVelocity(std::int64_t id, std::array<double, 3> v, std::array<double, 3> w) {
  Impl& m = *impl_;
  const std::size_t i = m.b.indexOf(id);
  m.b.vx[i] = v[0], m.b.vy[i] = v[1], m.b.vz[i] = v[2];
  m.b.wx[i] = w[0], m.b.wy[i] = w[1], m.b.wz[i] = w[2];
  if (m.b.kind[i] == BodyKind::kClump) {
    const double q[4] = {m.b.qw[i], m.b.qx[i], m.b.qy[i], m.b.qz[i]};
    double wb[3], L[3];
    toBody(q, w.data(), wb);
    const double pib[3] = {wb[0] * m.b.ix[i], wb[1] * m.b.iy[i], wb[2] * m.b.iz[i]};
    toWorld(q, pib, L);
    m.lx[i] = L[0], m.ly[i] = L[1], m.lz[i] = L[2];
  }
}

void Engine::setExternalForce(std::int64_t id, std::array<double, 3> f) {
  Impl& m = *impl_;
  const std::size_t i = m.b.indexOf(id);
  m.efx[i] = f[0], m.efy[i] = f[1], m.efz[i] = f[2];
}

void Engine::setExternalTorque(std::int64_t id, std::array<double, 3> t) {
  Impl& m = *impl_;
  const std::size_t i = m.b.indexOf(id);
  m.etx[i] = t[0], m.ety[i] = t[1], m.etz[i] = t[2];
}

std::size_t Engine::wallCount() const {
  return impl_->wl.walls.size();
}
const WallSpec& Engine::wall(std::size_t i) const {
  return impl_->wl.walls.at(i).spec;
}
void Engine::setWallMotion(std::size_t i, std::array<double, 3> v, std::array<double, 3> w) {
  impl_->wl.walls.at(i).spec.velocity = v;
  impl_->wl.walls.at(i).spec.angular_velocity = w;
  impl_->wl.wall_near_valid = false;  // a wall that starts to turn is near everything
}
void Engine::setWallPosition(std::size_t i, std::array<double, 3> position) {
  impl_->wl.walls.at(i).spec.position = position;
}
void Engine::Impl::accumulateLoads() {
  for (auto& L : wl.load_watches) {
    double F[3] = {0, 0, 0};
    for (std::size_t w : L.walls)
      for (int k = 0; k < 3; ++k) {
        F[k] += wl.walls[w].force[k];
        L.t[k] += wl.walls[w].torque[k];
      }
    for (int k = 0; k < 3; ++k)
      L.f[k] += F[k];
    const double mag = std::sqrt(F[0] * F[0] + F[1] * F[1] + F[2] * F[2]);
    L.magnitude += mag;
    L.peak = std::max(L.peak, mag);
    ++L.steps;
  }
}

int Engine::watchLoads(std::vector<std::size_t> walls) {
  for (std::size_t w : walls)
    if (w >= impl_->wl.walls.size())
      throw std::out_of_range("watchLoads: no wall " + std::to_string(w));
  Impl::LoadWatch L;
  L.walls = std::move(walls);
  impl_->wl.load_watches.push_back(std::move(L));
  return static_cast<int>(impl_->wl.load_watches.size()) - 1;
}

Engine::Loads Engine::loads(int handle) const {
  const auto& L = impl_->wl.load_watches.at(static_cast<std::size_t>(handle));
  Loads out;
  out.steps = L.steps;
  if (L.steps == 0) return out;
  const double inv = 1.0 / static_cast<double>(L.steps);
  for (int k = 0; k < 3; ++k)
    out.force[k] = L.f[k] * inv, out.torque[k] = L.t[k] * inv;
  out.force_magnitude = L.magnitude * inv;
  out.peak = L.peak;
  return out;
}

std::vector<double> Engine::loadSums() const {
  std::vector<double> out;
  for (const auto& L : impl_->wl.load_watches)
    out.insert(out.end(), {static_cast<double>(L.steps), L.f[0], L.f[1], L.f[2], L.t[0], L.t[1],
                           L.t[2], L.magnitude, L.peak});
  return out;
}

void Engine::setLoadSums(const std::vector<double>& v) {
  if (v.size() != 9 * impl_->wl.load_watches.size())
    throw std::invalid_argument("setLoadSums: " + std::to_string(v.size()) + " values for " +
                                std::to_string(impl_->wl.load_watches.size()) + " watched groups");
  std::size_t k = 0;
  for (auto& L : impl_->wl.load_watches) {
    L.steps = static_cast<long long>(v[k++]);
    for (double& x : L.f)
      x = v[k++];
    for (double& x : L.t)
      x = v[k++];
    L.magnitude = v[k++];
    L.peak = v[k++];
  }
}

void Engine::resetLoads() {
  for (auto& L : impl_->wl.load_watches) {
    const auto walls = std::move(L.walls);
    L = Impl::LoadWatch{};
    L.walls = walls;
  }
}

std::array<double, 3> Engine::wallForce(std::size_t i) const {
  return impl_->wl.walls.at(i).force;
}
std::array<double, 3> Engine::wallTorque(std::size_t i) const {
  return impl_->wl.walls.at(i).torque;
}

Engine::Stats Engine::stats() const {
  Stats st;
  st.rebuilds = impl_->rebuilds;
  st.pairs = impl_->pl.pairs.size();
  st.elements = impl_->el.e_body.size();
  st.levels = static_cast<int>(impl_->grid.levels.size());
  st.rebuild_seconds = impl_->rebuild_seconds;
  st.segment_pairs = impl_->fib.es_pairs.size() + impl_->fib.ss_pairs.size();
  st.bonds = impl_->b.bondCount();
  st.phases = impl_->phases;
  return st;
}

}  // namespace powderbed::dem
