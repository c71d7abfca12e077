#include "dem/settle_rule.hpp"

#include "dem/engine.hpp"
#include "powderbed/units.hpp"

namespace powderbed::dem {

SettleRule::Reading SettleRule::read(const Engine& engine) const {
  Reading r;
  if (measure == Measure::kKineticEnergy) {
    r.value = engine.kineticEnergy(translational);
    return r;
  }
  const Engine::Speeds v =
      engine.particleSpeeds(leave_out_rolling ? kRollingSlip * threshold : -1.0);
  r.value = measure == Measure::kMaxSpeed ? v.max : v.mean;
  r.rolling = v.rolling;
  r.rolling_max = v.rolling_max;
  return r;
}

std::string rollingNote(std::size_t rolling, double rolling_max) {
  if (rolling == 0) return "";
  return " (" + std::to_string(rolling) + (rolling == 1 ? " particle" : " particles") +
         " rolling freely on walls left out, the fastest at " +
         formatQuantity(rolling_max, UnitKind::kVelocity) + ")";
}

std::string SettleRule::diagnose(const Engine& engine) const {
  const bool speed = measure != Measure::kKineticEnergy;
  const Engine::Speeds v = engine.particleSpeeds(
      leave_out_rolling ? kRollingSlip * threshold : -1.0, speed ? threshold : -1.0);
  if (v.particles == 0) return "";
  auto um = [](double x) { return formatQuantity(x, UnitKind::kLength, 4); };
  const std::string where = "x = " + um(v.fastest_at[0]) + ", y = " + um(v.fastest_at[1]) +
                            ", z = " + um(v.fastest_at[2]);
  if (!speed)
    return "; the fastest particle, at " + formatQuantity(v.max, UnitKind::kVelocity, 3) + ", at " +
           where;
  return "; " + std::to_string(v.above) + " of " + std::to_string(v.particles) + " particles at " +
         formatQuantity(threshold, UnitKind::kVelocity, 3) + " or faster, the fastest at " + where;
}

std::string SettleRule::describe(const Reading& r) const {
  const std::string rolling = rollingNote(r.rolling, r.rolling_max);
  switch (measure) {
    case Measure::kMaxSpeed:
      return "largest particle speed " + formatQuantity(r.value, UnitKind::kVelocity) + rolling;
    case Measure::kMeanSpeed:
      return "mean particle speed " + formatQuantity(r.value, UnitKind::kVelocity) + rolling;
    case Measure::kKineticEnergy:
      break;
  }
  return std::string(translational ? "translational " : "") + "kinetic energy " +
         formatQuantity(r.value, UnitKind::kEnergy);
}

namespace {
const char* measureName(SettleRule::Measure m) {
  switch (m) {
    case SettleRule::Measure::kMaxSpeed:
      return "max_speed";
    case SettleRule::Measure::kMeanSpeed:
      return "mean_speed";
    case SettleRule::Measure::kKineticEnergy:
      break;
  }
  return "kinetic_energy";
}
}  // namespace

ParamTable<SettleRule> settleTable(const std::string& max_default) {
  using M = SettleRule::Measure;
  ParamTable<SettleRule> t;
  t.add(param::choice("settle_on", {"max_speed", "mean_speed", "kinetic_energy"},
                      "settled when the largest particle speed, the mean particle speed "
                      "(both below settle_speed; a fibre moves at its centre of mass's speed) "
                      "or the kinetic energy (below settle_ke) is small enough")
            .def("max_speed"),
        &SettleRule::measure, {M::kMaxSpeed, M::kMeanSpeed, M::kKineticEnergy});
  t.addWith(param::real("settle_speed", UnitKind::kVelocity,
                        "settle_on max_speed or mean_speed: settled below this speed")
                .def("5 mm/s")
                .positive(),
            [](SettleRule& r, const Params& p, const std::string& name) {
              if (r.measure != M::kKineticEnergy) r.threshold = p.real(name);
            });
  t.addWith(param::real("settle_ke", UnitKind::kEnergy,
                        "settle_on kinetic_energy: settled below this kinetic energy (it grows "
                        "with the number of bodies)")
                .optional()
                .nonNegative(),
            [](SettleRule& r, const Params& p, const std::string& name) {
              if (r.measure == M::kKineticEnergy) {
                if (!p.isSet(name))
                  throw ParamError("settle_on", "settle_on: kinetic_energy needs settle_ke");
                r.threshold = p.real(name);
              } else if (p.isSet(name)) {
                throw ParamError(
                    name, "settle_ke applies only with settle_on: kinetic_energy (now " +
                              std::string(measureName(r.measure)) + ", which uses settle_speed)");
              }
            });
  t.add(param::choice("settle_energy", {"total", "translational"},
                      "the kinetic energy settle_ke bounds: translational + rotational, or "
                      "translational only (LIGGGHTS' ke; rolling spheres keep spinning)")
            .def("total"),
        &SettleRule::translational, {false, true});
  t.addWith(param::choice("settle_rolling", {"leave_out", "count"},
                          "settle_on max_speed or mean_speed (the kinetic energy counts every "
                          "body): leave out the spheres and fibres that roll freely on walls "
                          "(touching no other particle, moving at 1 % of settle_speed or more, "
                          "their contact points moving with the wall to within that; with no "
                          "rolling resistance they roll on at constant speed), or count them")
                .def("leave_out"),
            [](SettleRule& r, const Params& p, const std::string& name) {
              r.leave_out_rolling = p.string(name) == "leave_out";
            });
  t.add(param::real("settle_min", UnitKind::kTime, "settle at least this long")
            .def("1 ms")
            .nonNegative(),
        &SettleRule::min_time);
  t.add(param::real("settle_max", UnitKind::kTime, "settle at most this long")
            .def(max_default)
            .positive(),
        &SettleRule::max_time);
  t.check([](const SettleRule& r) {
    if (r.min_time > r.max_time)
      throw ParamError("settle_min", "settle_min is longer than settle_max");
  });
  return t;
}

}  // namespace powderbed::dem
