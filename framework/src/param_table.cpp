#include "powderbed/param_table.hpp"

namespace powderbed::param_table_detail {

void badBinding(const ParamSpec& spec, const std::string& why) {
  throw std::logic_error("parameter '" + spec.name + "' " + why);
}

}  // namespace powderbed::param_table_detail
