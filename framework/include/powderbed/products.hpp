// Data products: what flows along the edges of a pipeline graph. They are framework
// types, so a reader of a bed never depends on the module that made it.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "powderbed/bodies.hpp"
#include "powderbed/engine_state.hpp"

namespace powderbed {

namespace vdb {
struct BedGrids;
}

/// Names of the product types ports declare.
namespace product {
inline constexpr const char* kParticles = "particles";
inline constexpr const char* kBed = "bed";
inline constexpr const char* kVoxelGrid = "voxel_grid";
inline constexpr const char* kMetrics = "metrics";
inline constexpr const char* kTimeSeries = "timeseries";
inline constexpr const char* kImages = "images";
}  // namespace product

class Product {
 public:
  virtual ~Product() = default;
  virtual const char* typeName() const = 0;
};

/// Bodies made by a generator, not yet simulated, or read from a list (no contacts).
struct ParticlesProduct final : Product {
  BodyStore bodies;
  /// The periodic box the bodies were wrapped into (load_particles' periodic_x/y/z with
  /// box_min/box_max), for the readers that measure them; none for a generator's.
  std::array<double, 3> domain_min{}, domain_max{};
  std::array<bool, 3> periodic{};
  const char* typeName() const override { return product::kParticles; }
};

/// Contacts of a bed snapshot, one entry per touching pair (structure of arrays).
/// Body indices refer to the snapshot's BodyStore; the forces act on body a.
struct ContactList {
  std::vector<std::int32_t> body_a, body_b;
  std::vector<std::array<double, 3>> point, normal_force, tangential_force;
  std::size_t size() const { return body_a.size(); }
};

/// A wall at snapshot time, and the load on it.
struct WallState {
  std::string name;
  std::string shape;  // "plane", "box", "cylinder"
  std::array<double, 3> position{}, force{}, torque{};
  // Geometry, for drawing (see dem::WallSpec): plane normal or cylinder axis; box half
  // sizes; cylinder radius and half length (0: infinite); hollow tube.
  std::array<double, 3> direction{0, 0, 1};
  std::array<double, 3> half_extent{};
  double radius = 0.0, half_length = 0.0;
  bool inside = false;
};

/// A simulated bed: bodies with their state, contacts, walls, and where it stands in time.
struct BedProduct final : Product {
  BodyStore bodies;
  ContactList contacts;
  std::vector<WallState> walls;
  double time = 0.0;
  int layer = 0;
  std::array<double, 3> domain_min{}, domain_max{};  // the simulation box, for analysers
  std::array<bool, 3> periodic{};
  /// The engine's state when the bed was taken (none for beds that were not simulated,
  /// or read from files written before it existed). It belongs to the bodies it was
  /// taken with: a module that drops or adds bodies keeps it for the keyed history only.
  std::shared_ptr<const EngineState> engine_state;
  const char* typeName() const override { return product::kBed; }
};

/// Named scalar results with units.
struct Metric {
  std::string name;
  double value = 0.0;
  std::string unit;  // SI symbol, "1" for dimensionless
};
struct MetricsProduct final : Product {
  std::vector<Metric> metrics;
  const char* typeName() const override { return product::kMetrics; }
};

/// Columns of samples (time, roller travel, forces, ...), all the same length.
struct TimeSeriesProduct final : Product {
  std::vector<std::string> names, units;
  std::vector<std::vector<double>> columns;
  const char* typeName() const override { return product::kTimeSeries; }
};

/// Files written by a renderer.
struct ImagesProduct final : Product {
  std::vector<std::string> files;
  const char* typeName() const override { return product::kImages; }
};

/// A voxel grid written by an analyser. The grids are OpenVDB grids, which framework
/// headers must not include: declared here, defined by the analyser
/// (bed_analyser/bed_grids.hpp), which the modules that read them include.
struct VoxelGridProduct final : Product {
  std::string file;
  double voxel_size = 0.0;  // m
  std::array<double, 3> origin{};
  std::shared_ptr<const vdb::BedGrids> grids;
  const char* typeName() const override { return product::kVoxelGrid; }
};

}  // namespace powderbed
