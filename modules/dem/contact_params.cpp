#include "dem/contact_params.hpp"

namespace powderbed::dem {

ParamTable<EngineSettings> contactTable() {
  ParamTable<EngineSettings> t;
  t.add(param::boolean("cohesion", "DMT cohesion (Eq. 6)").def("true"), &EngineSettings::cohesion);
  t.add(param::real("bond_damping", UnitKind::kDimensionless,
                    "fibre bond damping coefficient beta_b of Eq. (12)")
            .def("0.03")
            .nonNegative(),
        &EngineSettings::bond_damping);
  return t;
}

}  // namespace powderbed::dem
