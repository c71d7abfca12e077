#include "dem/time_step_params.hpp"

namespace powderbed::dem {

ParamTable<EngineSettings> timeStepTable() {
  ParamTable<EngineSettings> t;
  t.addAuto(param::real("dt", UnitKind::kTime,
                        "time step; auto: the estimate of dt_rule (an explicit dt is checked "
                        "against it)")
                .def("auto")
                .allowAuto()
                .positive(),
            &EngineSettings::dt, 0.0);
  t.add(param::choice("dt_rule", {"spec", "rayleigh"},
                      "dt auto: spec, Eq. (15) over the contact spheres and 0.25 x Eq. (16) "
                      "with fibres; rayleigh, dt_fraction x the smallest Rayleigh time "
                      "(pi r sqrt(rho / G) / (0.1631 nu + 0.8766)) and the fibre bonds' period")
            .def("spec"),
        &EngineSettings::dt_rule, {DtRule::kSpec, DtRule::kRayleigh});
  t.add(param::real("dt_fraction", UnitKind::kFraction,
                    "dt_rule rayleigh: the fraction of the Rayleigh time (above 0.32 the "
                    "fibre bonds are unstable)")
            .def("20 %")
            .positive()
            .max(0.32),
        &EngineSettings::dt_fraction);
  t.add(param::boolean("force_dt", "accept a dt above the estimate of dt_rule").def("false"),
        &EngineSettings::force_dt);
  return t;
}

}  // namespace powderbed::dem
