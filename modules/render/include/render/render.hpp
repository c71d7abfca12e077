// The `render` module, the run and sweep reports (written after every run), and the
// `powderbed view` and `powderbed report` commands.
#pragma once

#include "powderbed/module.hpp"

namespace powderbed {

void registerRenderModule(ModuleRegistry& registry);

}  // namespace powderbed
