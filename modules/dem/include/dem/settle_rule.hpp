// When a settle is over: the largest or the mean particle speed below a threshold (a
// criterion that does not grow with the number of bodies), or the kinetic energy below
// one. The settle_* parameters, declared once for every module that settles powder.
#pragma once

#include <cstddef>
#include <string>

#include "powderbed/param_table.hpp"

namespace powderbed::dem {

class Engine;

struct SettleRule {
  enum class Measure { kMaxSpeed, kMeanSpeed, kKineticEnergy };
  Measure measure = Measure::kMaxSpeed;
  double threshold = 1e-3;     // m/s for speeds, J for the kinetic energy
  bool translational = false;  // kinetic energy: translational only
  /// Speeds: leave out the particles that roll freely on walls (Engine::particleSpeeds),
  /// those whose contact points move with the wall to within kRollingSlip of threshold.
  bool leave_out_rolling = true;
  static constexpr double kRollingSlip = 0.01;
  double min_time = 1e-3, max_time = 50e-3;

  /// The measure now: a speed (m/s) or an energy (J), and the particles left out as
  /// rolling freely on walls (speeds with leave_out_rolling only).
  struct Reading {
    double value = 0.0;
    std::size_t rolling = 0;
    double rolling_max = 0.0;  // m/s
  };
  Reading read(const Engine& engine) const;
  double value(const Engine& engine) const { return read(engine).value; }
  bool met(const Reading& r) const { return r.value < threshold; }
  bool met(const Engine& engine) const { return met(read(engine)); }
  /// "largest particle speed 2.1 mm/s (2 particles rolling freely on walls left out, the
  /// fastest at 8.6 mm/s)" for log lines.
  std::string describe(const Reading& r) const;
  /// For a settle that was not met, where the motion is: "; 1953 of 12589 particles at
  /// 0.005 m/s or faster, the fastest at x = 3002 um, y = 639.4 um, z = 16.88 um" (a speed
  /// measure), or "; the fastest particle, at 0.0656 m/s, at x = ..." (the kinetic energy).
  std::string diagnose(const Engine& engine) const;
};

/// " (2 particles rolling freely on walls left out, the fastest at 8.6 mm/s)", or "" for
/// none: the note every speed criterion's log line ends with.
std::string rollingNote(std::size_t rolling, double rolling_max);

/// settle_on, settle_speed, settle_ke, settle_energy, settle_min and settle_max, with
/// `max_default` as settle_max's default; reading them gives ParamError for settle_min >
/// settle_max and for a threshold that does not belong to settle_on.
ParamTable<SettleRule> settleTable(const std::string& max_default);

}  // namespace powderbed::dem
