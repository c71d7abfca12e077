#include "dem/settle_rule.hpp"

#include "dem/engine.hpp"
#include "powderbed/units.hpp"

namespace powderbed::dem {

double SettleRule::value(const Engine& engine) const {
  switch (measure) {
    case Measure::kMaxSpeed:
      return engine.particleSpeeds().max;
    case Measure::kMeanSpeed:
      return engine.particleSpeeds().mean;
    case Measure::kKineticEnergy:
      break;
  }
  return engine.kineticEnergy(translational);
}

std::string SettleRule::describe(double v) const {
  switch (measure) {
    case Measure::kMaxSpeed:
      return "largest particle speed " + formatQuantity(v, UnitKind::kVelocity);
    case Measure::kMeanSpeed:
      return "mean particle speed " + formatQuantity(v, UnitKind::kVelocity);
    case Measure::kKineticEnergy:
      break;
  }
  return std::string(translational ? "translational " : "") + "kinetic energy " +
         formatQuantity(v, UnitKind::kEnergy);
}

std::vector<ParamSpec> settleParams(const std::string& max_default) {
  return {
      param::choice("settle_on", {"max_speed", "mean_speed", "kinetic_energy"},
                    "settled when the largest particle speed, the mean particle speed "
                    "(both below settle_speed; a fibre moves at its centre of mass's speed) "
                    "or the kinetic energy (below settle_ke) is small enough")
          .def("max_speed"),
      param::real("settle_speed", UnitKind::kVelocity,
                  "settle_on max_speed or mean_speed: settled below this speed")
          .def("5 mm/s")
          .positive(),
      param::real("settle_ke", UnitKind::kEnergy,
                  "settle_on kinetic_energy: settled below this kinetic energy (it grows with "
                  "the number of bodies)")
          .optional()
          .nonNegative(),
      param::choice("settle_energy", {"total", "translational"},
                    "the kinetic energy settle_ke bounds: translational + rotational, or "
                    "translational only (LIGGGHTS' ke; rolling spheres keep spinning)")
          .def("total"),
      param::real("settle_min", UnitKind::kTime, "settle at least this long")
          .def("1 ms")
          .nonNegative(),
      param::real("settle_max", UnitKind::kTime, "settle at most this long")
          .def(max_default)
          .positive(),
  };
}

SettleRule readSettleRule(const Params& p) {
  SettleRule r;
  const std::string& on = p.string("settle_on");
  r.measure = on == "max_speed"    ? SettleRule::Measure::kMaxSpeed
              : on == "mean_speed" ? SettleRule::Measure::kMeanSpeed
                                   : SettleRule::Measure::kKineticEnergy;
  if (r.measure == SettleRule::Measure::kKineticEnergy) {
    if (!p.isSet("settle_ke"))
      throw ParamError("settle_on", "settle_on: kinetic_energy needs settle_ke");
    r.threshold = p.real("settle_ke");
  } else {
    if (p.isSet("settle_ke"))
      throw ParamError("settle_ke", "settle_ke applies only with settle_on: kinetic_energy (now " +
                                        on + ", which uses settle_speed)");
    r.threshold = p.real("settle_speed");
  }
  r.translational = p.string("settle_energy") == "translational";
  r.min_time = p.real("settle_min");
  r.max_time = p.real("settle_max");
  if (r.min_time > r.max_time)
    throw ParamError("settle_min", "settle_min is longer than settle_max");
  return r;
}

}  // namespace powderbed::dem
