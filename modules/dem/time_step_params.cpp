#include "dem/time_step_params.hpp"

namespace powderbed::dem {

std::vector<ParamSpec> timeStepParams() {
  return {
      param::real("dt", UnitKind::kTime,
                  "time step; auto: the estimate of dt_rule (an explicit dt is checked against it)")
          .def("auto")
          .allowAuto()
          .positive(),
      param::choice("dt_rule", {"spec", "rayleigh"},
                    "dt auto: spec, Eq. (15) over the contact spheres and 0.25 x Eq. (16) "
                    "with fibres; rayleigh, dt_fraction x the smallest Rayleigh time "
                    "(pi r sqrt(rho / G) / (0.1631 nu + 0.8766)) and the fibre bonds' period")
          .def("spec"),
      param::real("dt_fraction", UnitKind::kFraction,
                  "dt_rule rayleigh: the fraction of the Rayleigh time (above 0.32 the "
                  "fibre bonds are unstable)")
          .def("20 %")
          .positive()
          .max(0.32),
      param::boolean("force_dt", "accept a dt above the estimate of dt_rule").def("false"),
  };
}

void readTimeStep(const Params& p, EngineSettings& s) {
  s.dt = p.isAuto("dt") ? 0.0 : p.real("dt");
  s.dt_rule = p.string("dt_rule") == "rayleigh" ? DtRule::kRayleigh : DtRule::kSpec;
  s.dt_fraction = p.real("dt_fraction");
  s.force_dt = p.boolean("force_dt");
}

}  // namespace powderbed::dem
