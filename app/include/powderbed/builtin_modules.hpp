// Registration of every module built into the powderbed application.
#pragma once

#include "powderbed/module.hpp"

namespace powderbed {

/// Registers every built-in module. Idempotent: calling it again changes nothing.
void initialize(ModuleRegistry& registry);

}  // namespace powderbed
