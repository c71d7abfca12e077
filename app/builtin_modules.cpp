#include "powderbed/builtin_modules.hpp"

#include "generator/generator.hpp"
#include "lattice/lattice.hpp"
#include "packing_density/packing_density.hpp"
#include "particle_io/load_particles.hpp"
#ifdef POWDERBED_HAVE_DEM
#include "aor/aor.hpp"
#include "bed_io/bed_io.hpp"
#include "dem/dem_module.hpp"
#include "spread/spread.hpp"
#endif
#ifdef POWDERBED_HAVE_OPENVDB
#include "bed_analyser/bed_analyser.hpp"
#endif
#ifdef POWDERBED_HAVE_EXPORT
#include "bed_viewer.hpp"
#include "export/export.hpp"
#include "render/render.hpp"
#endif

namespace powderbed {

void initialize(ModuleRegistry& registry) {
  registerLatticeModule(registry);
  registerPackingDensityModule(registry);
  registerPowderGeneratorModule(registry);
  registerLoadParticlesModule(registry);
#ifdef POWDERBED_HAVE_DEM
  registerLoadBedModule(registry);
  registerBedCodecs(registry);
  registerDemModule(registry);
  registerSpreadModule(registry);
  registerAorModule(registry);
#endif
#ifdef POWDERBED_HAVE_OPENVDB
  registerBedAnalyserModule(registry);
#endif
#ifdef POWDERBED_HAVE_EXPORT
  registerExportModule(registry);
  registerRenderModule(registry);
  registerViewerCommands(registry);
#endif
}

}  // namespace powderbed
