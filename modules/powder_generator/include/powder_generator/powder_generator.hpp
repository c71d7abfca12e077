// The powder generator module `powder_generator`: polymer particles from a size
// distribution and a multi-sphere shape library, glass fibres by weight fraction, placed
// without overlaps as a cloud or a recoating dose (spec Sections 2.2, 2.3, 3.1, 3.2).
#pragma once

#include <filesystem>

#include "powderbed/module.hpp"

namespace powderbed {

/// Folder of the shipped data files (shape library, default size distribution).
std::filesystem::path dataDir();

void registerPowderGeneratorModule(ModuleRegistry& registry);

}  // namespace powderbed
