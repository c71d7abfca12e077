// The DEM engine's public API: what the `dem` module and process modules (the spreader,
// the angle-of-repose test) drive. It knows bodies, materials and walls with prescribed
// motion; nothing about rollers or recoating.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "powderbed/bodies.hpp"
#include "powderbed/materials.hpp"
#include "powderbed/products.hpp"

namespace powderbed::dem {

/// A wall: an infinite plane, a solid box or a cylinder, with prescribed motion.
struct WallSpec {
  enum class Shape { kPlane, kBox, kCylinder };
  std::string name;
  Shape shape = Shape::kPlane;
  std::int32_t material = 0;
  /// Plane: a point on it. Box: its centre. Cylinder: a point on its axis (its centre).
  std::array<double, 3> position{};
  /// Plane: the normal, pointing to the side the particles are on. Cylinder: the axis.
  std::array<double, 3> direction{0, 0, 1};
  std::array<double, 3> half_extent{};  // box half sizes along x, y, z of the box frame
  double radius = 0.0;                  // cylinder
  double half_length = 0.0;             // cylinder; 0 = infinite
  bool inside = false;                  // cylinder: particles inside a hollow tube
  /// Prescribed motion: translation of `position`, rotation about `position` (world).
  std::array<double, 3> velocity{}, angular_velocity{};
};

/// How the automatic time step is chosen: the spec's Eqs. (15)-(16), or a fraction of
/// the Rayleigh time (and of the fibre bonds' fastest period, bondPeriod()).
enum class DtRule { kSpec, kRayleigh };

struct EngineSettings {
  double dt = 0.0;  // 0: the estimate of dt_rule
  bool force_dt = false;
  DtRule dt_rule = DtRule::kSpec;
  double dt_fraction = 0.2;  // dt_rule kRayleigh: dt = dt_fraction x min(T_R, T_bond)
  std::array<double, 3> gravity{0, 0, -9.81};
  std::array<bool, 3> periodic{};
  std::array<double, 3> periodic_lo{}, periodic_hi{};
  double skin = 0.0;  // Verlet skin; 0: 0.1 x the smallest contact-sphere diameter
  int threads = 1;
  bool cohesion = true;
  double max_speed = 50.0;     // a body faster than this (m/s) is taken as an instability
  int sort_every = 20;         // spatially re-sort bodies every this many neighbour rebuilds
  int max_grid_levels = 8;     // levels of the neighbour grid (1: one grid for all sizes)
  double bond_damping = 0.03;  // beta_b of Eq. (12) for fibre bonds
  /// Threads are used only from this many bodies up: below, a step is too short to pay
  /// for the parallel regions (measured: 300 clumps ran 2x slower on two threads).
  std::size_t parallel_min_bodies = 2048;
  /// Run on fewer threads while another process competes for the cores and one thread
  /// is measured to be faster (thread_team.hpp). Changes the speed, never the result.
  bool adaptive_threads = true;
};

/// How long powder released from rest must fall before a kinetic-energy test means
/// anything (it starts at rest, so it passes any threshold at once): 1.5 x the time to
/// fall `height` under `gravity`; 0 without gravity. The spread and aor modules' settling.
inline double fallWaitTime(double height, const std::array<double, 3>& gravity) {
  const double g =
      std::sqrt(gravity[0] * gravity[0] + gravity[1] * gravity[1] + gravity[2] * gravity[2]);
  return g > 0 ? 1.5 * std::sqrt(2.0 * height / g) : 0.0;
}

/// The engine stopped because the state went bad; `body_id` names the body.
/// A periodic box narrower than the neighbour search takes (2 cells of the coarsest
/// level along each periodic axis, and room for the longest fibre segments to meet one
/// image of a neighbour only): the input's fault, so the modules name their key.
class PeriodicBoxError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// An explicit dt above the stable estimate of dt_rule (without force_dt): the input's
/// fault too, so the modules name their `dt` key.
class TimeStepError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

class EngineError : public std::runtime_error {
 public:
  EngineError(const std::string& what, std::int64_t body_id)
      : std::runtime_error(what), body_id_(body_id) {}
  std::int64_t bodyId() const { return body_id_; }

 private:
  std::int64_t body_id_;
};

/// Eq. (15): 0.3 R_min sqrt(rho / E) over every contact sphere (sphere, clump member,
/// fibre node), and with fibres also 0.25 x Eq. (16): 0.25 x 0.8165 d sqrt(rho / E),
/// and 0.25 x l_min sqrt(rho / E) for bonds shorter than the diameter (their axial
/// mode, 2 c / l, is then faster than Eq. 16 assumes).
double stableTimeStep(const BodyStore& bodies, const MaterialTable& materials);

/// The Rayleigh time of a contact sphere of radius r: pi r sqrt(rho / G) /
/// (0.1631 nu + 0.8766), the time a Rayleigh wave takes across it (the usual DEM bound;
/// steps of 0.1-0.3 of it are the common choice).
double rayleighTime(double radius, const Material& material);

/// The period 2 pi / omega of the fastest mode of a fibre's bonds, over all bonds: a
/// node between two bonds of axial stiffness k_n vibrates at omega^2 = 4 k_n / m; the
/// shear springs and bending moments turn a node at omega^2 = 4 (k_b + k_s l^2 / 4) / J
/// (the Euler-Bernoulli element's 4 E I / l), twisting at 4 k_t / J. Infinity without
/// bonds. Central differences are stable below 2 / omega: 0.32 of this period.
double bondPeriod(const BodyStore& bodies, const MaterialTable& materials);

/// The automatic time step under `rule`: stableTimeStep() for kSpec; for kRayleigh,
/// `fraction` x the smaller of the smallest Rayleigh time over every contact sphere and
/// bondPeriod().
double ruleTimeStep(const BodyStore& bodies, const MaterialTable& materials, DtRule rule,
                    double fraction);

class Engine {
 public:
  /// Takes the bodies (validated) and walls. Throws std::invalid_argument for a time
  /// step above the stable limit without force_dt, and for periodic boxes too small.
  /// With `resume`, a state an engine returned from state(): when it belongs to exactly
  /// these bodies (the same ids in the same order), the same walls (by name, in order)
  /// and the same time step, the run goes on from it bit for bit (time, step count,
  /// neighbour list, contact history, the last forces: resumedExactly()); otherwise only
  /// the contact history is carried over, by body id and member, fibre segment and wall
  /// name, and the engine starts as it would without it.
  Engine(BodyStore bodies, const MaterialTable& materials, EngineSettings settings,
         std::vector<WallSpec> walls = {}, const EngineState* resume = nullptr);
  ~Engine();
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  /// Advances n steps. Throws EngineError on NaN or runaway speed (the state of the
  /// last check that passed is kept; see lastGoodState()).
  void step(long long n = 1);

  double dt() const;
  double time() const;
  long long stepCount() const;

  /// The bodies with the current state (positions wrapped into the periodic box at
  /// neighbour rebuilds; body order changes when bodies are re-sorted, ids do not).
  const BodyStore& bodies() const;
  /// Marks bodies frozen (not integrated, still in contact) or free again.
  void setFrozen(std::int64_t body_id, bool frozen);
  /// Takes a body (a whole fibre, if it is a fibre node) out of the simulation: it stays
  /// in the store where it is, but neither moves nor touches anything (left the domain).
  void removeBody(std::int64_t body_id);
  /// Removes every body for which leaves(bodies, index) holds (whole fibres, as
  /// removeBody); returns how many bodies are out of the simulation in all.
  std::size_t removeBodiesWhere(const std::function<bool(const BodyStore&, std::size_t)>& leaves);
  /// Sets a body's velocity (tests, initial conditions).
  void setVelocity(std::int64_t body_id, std::array<double, 3> v, std::array<double, 3> w);
  /// An external force on one body, added every step until changed (tests, loading).
  void setExternalForce(std::int64_t body_id, std::array<double, 3> f);
  /// An external torque on one body, added every step until changed (tests, loading).
  void setExternalTorque(std::int64_t body_id, std::array<double, 3> t);

  std::size_t wallCount() const;
  const WallSpec& wall(std::size_t i) const;
  /// Changes a wall's prescribed motion from now on.
  void setWallMotion(std::size_t i, std::array<double, 3> velocity,
                     std::array<double, 3> angular_velocity);
  /// Moves a wall to a new position (between steps; its contact history is kept).
  void setWallPosition(std::size_t i, std::array<double, 3> position);
  /// Force and torque (about the wall's position) the particles exert on the wall, at
  /// the last step.
  std::array<double, 3> wallForce(std::size_t i) const;
  std::array<double, 3> wallTorque(std::size_t i) const;

  /// The load on a group of walls (a blade and its edge, or one wall) over every step
  /// since the last resetLoads(): the mean force and torque (about each wall's position,
  /// summed), the mean and the largest magnitude of the group's total force. A contact
  /// shorter than an output interval shows in the peak; the means are time averages
  /// (sum over steps / steps), so a mean times the interval is the impulse.
  struct Loads {
    long long steps = 0;
    std::array<double, 3> force{}, torque{};  // means
    double force_magnitude = 0.0;             // mean of |F|
    double peak = 0.0;                        // largest |F|
  };
  /// Starts watching the group; returns its handle for loads().
  int watchLoads(std::vector<std::size_t> walls);
  Loads loads(int handle) const;
  /// Starts every watched group's sums afresh (at each output row).
  void resetLoads();
  /// The watched groups' running sums (9 per group: steps, force 3, torque 3, sum of |F|,
  /// peak), for a checkpoint; setLoadSums() puts them back into the same groups, watched
  /// in the same order. Throws std::invalid_argument when the count does not fit.
  std::vector<double> loadSums() const;
  void setLoadSums(const std::vector<double>& sums);

  double kineticEnergy() const;  // translational + rotational, J
  /// Translational only, sum of m v^2 / 2, J (LIGGGHTS' `ke`): spheres rolling on a plate
  /// keep rotational energy long after they have stopped moving.
  double translationalKineticEnergy() const;
  /// kineticEnergy() or, with `translational`, translationalKineticEnergy().
  double kineticEnergy(bool translational) const {
    return translational ? translationalKineticEnergy() : kineticEnergy();
  }
  /// Particle speeds over the particles still in motion (not removed, not frozen): a
  /// clump or sphere is one particle, a fibre is one particle moving at its centre of
  /// mass's velocity. A settle criterion that does not grow with the number of bodies.
  /// With `rolling_slip` >= 0, the particles that roll freely on walls are left out: they
  /// roll as one sphere (spheres, fibres, single-sphere clumps; a clump of several rocks
  /// and is always counted), touch no other particle, touch a wall (none with rolling
  /// resistance: then they come to rest by themselves), move at rolling_slip
  /// (m/s) or faster, and at every wall contact move with the wall's surface to within
  /// rolling_slip. With no rolling
  /// resistance such a particle rolls on at constant speed and would hold a settle to its limit.
  /// `above` (m/s, with above_speed >= 0): how many of the particles counted move at
  /// least that fast, for a settle that is not met (where they are: fastest_at).
  struct Speeds {
    double max = 0.0, mean = 0.0;  // m/s
    std::size_t particles = 0;
    std::size_t rolling = 0;   // left out as rolling freely
    double rolling_max = 0.0;  // the fastest of them, m/s
    std::size_t above = 0;
    std::array<double, 3> fastest_at{};  // m: the fastest counted (a fibre's first node)
  };
  Speeds particleSpeeds(double rolling_slip = -1.0, double above_speed = -1.0) const;
  /// Touching pairs of contact primitives: spheres, clump members and fibre segments
  /// (clump members count separately, as Eq. 19 wants). Fibre bonds are not contacts.
  std::size_t contactCount() const;
  /// Eq. (19): 2 C / N over particles; a clump is one particle whose contacts are its
  /// members' contacts, a fibre is one particle whose contacts are its segments'. Wall
  /// contacts are not counted.
  double coordinationNumber() const;
  /// Bodies, contacts and walls now, as a framework product, with state().
  BedProduct snapshot() const;
  /// Everything beyond the bodies that the next step depends on (powderbed/engine_state.hpp).
  EngineState state() const;
  /// Whether the constructor's `resume` state was taken up exactly.
  bool resumedExactly() const;
  /// The state at the last successful instability check.
  const BodyStore& lastGoodState() const;

  struct Stats {
    long long rebuilds = 0;
    std::size_t pairs = 0;  // Verlet pairs in the current list
    std::size_t elements = 0;
    int levels = 0;                 // grid levels of the neighbour search
    double rebuild_seconds = 0.0;   // wall time spent building neighbour lists
    std::size_t segment_pairs = 0;  // sphere-segment and segment-segment Verlet pairs
    std::size_t bonds = 0;
    /// Wall time spent in each part of the steps so far (s), to see what scales: the
    /// kick and drift, walls moved, element positions and the rebuild test, the
    /// rebuilds, sphere/member pairs (with their gather), fibre segments, bonds, walls,
    /// the second kick and the state check.
    struct Phases {
      double kick_drift = 0, move_walls = 0, positions = 0, rebuild = 0, pairs = 0, segments = 0,
             bonds = 0, walls = 0, kick = 0, check = 0;
    } phases;
  };
  Stats stats() const;

  /// Threads the steps run on now: settings.threads, or fewer while the team has found
  /// another process competing for the cores (or below parallel_min_bodies: 1).
  int threadsInUse() const;
  /// Runs on `threads` (1 to settings.threads) from the next step. The result is the same
  /// bits on any team size; with adaptive_threads the team may change it again.
  void setTeamSize(int threads);
  struct TeamReport {
    int requested = 1, in_use = 1;
    bool contended = false;   // the last windows said another process wants the cores
    double core_share = 1.0;  // the stepping thread's share of a core, last full-team window
    long long windows = 0, contended_windows = 0;
    long long refused_probes = 0;  // full-team probes (and the start) the quick check refused
    // On one thread by choice: with nothing competing, one thread measured faster than
    // the full team (the host's cores gave a second thread nothing). Trials: how often
    // the team compared the two.
    bool one_measured_faster = false;
    long long trials = 0;
  };
  TeamReport teamReport() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One sentence for the progress line and the log while the team is short of cores
/// ("another process is competing for the cores: ..."), "" when it is not.
std::string contentionNote(const Engine::TeamReport& team);
/// One sentence for the log while the team runs on one thread by choice (nothing competing
/// and one thread measured faster), "" otherwise.
std::string oneThreadNote(const Engine::TeamReport& team);

}  // namespace powderbed::dem
