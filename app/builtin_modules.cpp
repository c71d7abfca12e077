#include "powderbed/builtin_modules.hpp"

#include "lattice/lattice.hpp"
#include "load_particles/load_particles.hpp"
#include "packing_density/packing_density.hpp"
#include "powder_generator/powder_generator.hpp"
#ifdef POWDERBED_HAVE_DEM
#include "aor/aor.hpp"
#include "bed_io/bed_io.hpp"
#include "dem/dem_module.hpp"
#include "load_bed/load_bed.hpp"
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
