// The grids `bed_analyser` puts on its voxel_grid product (VoxelGridProduct::grids), for
// the modules that read them (`export`, `render`): the one header of the analyser they
// include.
#pragma once

#include <vector>

#include "bed_analyser/bed_analysis.hpp"
#include "bed_analyser/voxel_bed.hpp"

namespace powderbed::vdb {

struct BedGrids {
  openvdb::FloatGrid::Ptr sdf, fraction, porosity;
  double voxel_um = 0.0, porosity_voxel_um = 0.0;
  int layer = 0;
  BoxUm box;  // the analysis box, um
  std::vector<Void> voids;
};

}  // namespace powderbed::vdb
