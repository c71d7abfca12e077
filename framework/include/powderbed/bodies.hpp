// The particle store: a structure of arrays of bodies that modules fill and the DEM
// engine integrates.
//
// A body is one rigid object the integrator moves: a sphere, a rigid clump of member
// spheres, or one node of a flexible fibre. Fibres are chains of fibre-node bodies
// joined by bonds; each bond is also the segment (spherocylinder) used for contacts.
// All fields are SI. Indices change when the store is re-sorted; ids never do.
#pragma once

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

namespace powderbed {

enum class BodyKind : std::uint8_t { kSphere = 0, kClump = 1, kFibreNode = 2 };
std::string_view bodyKindName(BodyKind k);

/// Bit flags per body.
enum BodyFlag : std::uint8_t {
  kBodyFrozen = 1,   // not integrated, still takes part in contacts (deep settled layers)
  kBodyRemoved = 2,  // out of the simulation (left the domain): no motion, no contacts
};

/// A member sphere of a clump, in the clump's body frame (principal axes, origin at
/// the centre of mass).
struct ClumpMember {
  std::array<double, 3> offset{};
  double radius = 0.0;
};

/// Rigid-body mass properties in principal axes.
struct MassProperties {
  double mass = 0.0;
  std::array<double, 3> principal_inertia{};
};

/// Body and fibre ids lie in 0 .. kMaxBodyId - 1 (a file's are checked: the next id is
/// the largest plus one).
inline constexpr std::int64_t kMaxBodyId = std::int64_t{1} << 62;

class BodyStore {
 public:
  // ---- per body ----------------------------------------------------------------
  std::vector<std::int64_t> id;
  std::vector<BodyKind> kind;
  std::vector<std::int32_t> material;
  std::vector<std::uint8_t> flags;
  std::vector<double> px, py, pz;      // centre of mass
  std::vector<double> vx, vy, vz;      // velocity
  std::vector<double> wx, wy, wz;      // angular velocity, world frame
  std::vector<double> qw, qx, qy, qz;  // orientation (body -> world), unit quaternion
  std::vector<double> mass;
  std::vector<double> ix, iy, iz;          // principal moments of inertia
  std::vector<double> radius;              // sphere or node radius; clump bounding radius
  std::vector<std::int32_t> member_first;  // clumps: first member; others: -1
  std::vector<std::int32_t> member_count;  // clumps: number of members; others: 0
  std::vector<std::int32_t> fibre;         // fibre nodes: fibre index; others: -1

  // ---- clump members (contiguous per clump) -----------------------------------
  std::vector<double> member_ox, member_oy, member_oz, member_r;
  std::vector<std::int32_t> member_body;

  // ---- fibres and their bonds (contiguous per fibre) ----------------------------
  std::vector<std::int64_t> fibre_id;
  std::vector<std::int32_t> fibre_first_bond, fibre_bond_count;
  std::vector<double> fibre_radius;
  std::vector<std::int32_t> fibre_material;
  std::vector<std::int32_t> bond_a, bond_b;  // body indices of the two nodes
  std::vector<double> bond_rest_length;
  std::vector<std::int32_t> bond_fibre;

  std::size_t size() const { return id.size(); }
  std::size_t memberCount() const { return member_r.size(); }
  std::size_t fibreCount() const { return fibre_id.size(); }
  std::size_t bondCount() const { return bond_a.size(); }
  /// Particles among the bodies i with pick(i): a clump or sphere is one, a fibre is one
  /// (counted once, when any of its nodes is picked).
  template <class Pick>
  std::size_t particleCount(Pick pick) const {
    std::vector<char> fibre_seen(fibreCount(), 0);
    std::size_t n = 0;
    for (std::size_t i = 0; i < size(); ++i) {
      if (!pick(i)) continue;
      if (kind[i] == BodyKind::kFibreNode && fibre[i] >= 0) {
        char& seen = fibre_seen[static_cast<std::size_t>(fibre[i])];
        if (seen) continue;
        seen = 1;
      }
      ++n;
    }
    return n;
  }

  /// Adds a solid sphere; returns its index. Mass and inertia follow from the density.
  std::size_t addSphere(std::array<double, 3> position, double radius, std::int32_t material,
                        double density);
  /// Adds a rigid clump. `position` is the centre of mass, `orientation` (w, x, y, z) maps
  /// the body frame to the world, members are given in the body frame.
  std::size_t addClump(std::array<double, 3> position, std::array<double, 4> orientation,
                       const std::vector<ClumpMember>& members, const MassProperties& props,
                       std::int32_t material);
  /// Adds a fibre of nodes.size()-1 segments: each node a body of the fibre radius
  /// carrying its share of the mass (`node_mass`, `node_inertia` per node).
  std::size_t addFibre(const std::vector<std::array<double, 3>>& nodes, double fibre_radius,
                       std::int32_t material, const std::vector<double>& node_mass,
                       const std::vector<double>& node_inertia);

  /// Index of the body with this id; throws std::out_of_range if none.
  std::size_t indexOf(std::int64_t body_id) const;
  /// Appends all bodies of `other` (new ids are assigned; member, fibre and bond indices
  /// are shifted). Used to add a recoating dose to an existing bed.
  void append(const BodyStore& other);
  /// The bodies with keep[i] set, ids unchanged; a fibre is kept whole if any of its
  /// nodes is (removing bodies that left the domain).
  BodyStore select(std::vector<char> keep) const;
  /// Re-orders bodies so that new index i holds old body order[i] (spatial sorting).
  void permute(const std::vector<std::int32_t>& order);

  /// Checks sizes, finite values, positive radii and masses, unit quaternions and index
  /// ranges. Throws std::runtime_error naming the first bad body by id and field.
  void validate() const;

  std::int64_t nextId() const { return next_id_; }
  /// After the arrays were filled directly (reading a file): next ids follow the largest
  /// ids present, and the id index is rebuilt on next use.
  void restoreIdCounters();

 private:
  std::size_t pushBody(BodyKind k, std::array<double, 3> p, double radius, std::int32_t material,
                       double mass, std::array<double, 3> inertia);
  void rebuildIndex() const;

  std::int64_t next_id_ = 0;
  std::int64_t next_fibre_id_ = 0;
  mutable std::unordered_map<std::int64_t, std::size_t> index_of_;
  mutable bool index_valid_ = false;
};

}  // namespace powderbed
