// Modules that exist only for tests of the graph, runner and CLI.
#pragma once

#include <string>
#include <vector>

#include "powderbed/module.hpp"

namespace powderbed::testing {

/// Node paths in the order their modules ran (cleared by registerTestModules()).
std::vector<std::string>& executionLog();

/// t_source  -> particles           (count spheres of `radius`)
/// t_grow    particles -> particles (adds `add` spheres at height `z`)
/// t_sink    particles -> metrics   (metrics: count, z_max)
/// t_images  -> images
/// t_bed     bed -> metrics
/// t_fail    [particles] -> particles (always throws)
/// t_stop    -> particles           (asks the run to stop, like a SIGINT would)
/// t_response                       (metrics u = 10 + 40 x + 10 y, v = 5 + 30 x - 20 y, each
///                                   plus noise x N(0, 1) from the run's seed; speed; and
///                                   friction, rolling_friction of `material`;
///                                   writes topDir() to top_dir.txt)
void registerTestModules(ModuleRegistry& registry);

/// Spheres (position and radius) as text, a particles codec for the resume tests (the
/// bed file module is not in the framework's tests).
ProductCodec sphereTextCodec();

}  // namespace powderbed::testing
