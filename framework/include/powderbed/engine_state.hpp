// What the DEM engine holds beyond the bodies, enough to continue a run bit for bit:
// the contact history (tangential springs of pairs, walls and fibre segments, the fibre
// bonds' incremental loads), the neighbour list in use, the last step's force sums and
// the counters. Bed files carry it (docs/bed-file.md, group `engine_state`), so a
// settled pile stays settled when the next node takes it, and a restart is a restart.
// Per-element arrays follow the engine's contact elements in order: for each body in
// store order, a sphere or fibre node is one element, a clump one per member.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace powderbed {

struct EngineState {
  double time = 0.0, dt = 0.0;
  long long steps = 0, rebuilds = 0;
  bool force_rebuild = false;
  std::vector<std::int64_t> body_id;          // the bodies it was taken with, in store order
  std::vector<double> body_angular_momentum;  // 3 per body (clumps; 0 for others)
  std::vector<double> body_load;              // 6 per body: the last step's force, torque
  std::vector<double> body_external;          // 6 per body: external force, torque
  std::vector<std::uint64_t> element_key;     // per element: body id << 16 | member
  std::vector<double> element_reference;      // 3 per element: position at the last rebuild
  std::vector<std::uint64_t> segment_key;     // per fibre bond (segment)
  std::vector<std::string> wall_name;
  std::vector<double> wall_pose;            // 13 per wall: position, velocity, spin, q
  std::vector<double> wall_history;         // 3 per (element, wall)
  std::vector<std::uint8_t> wall_touch;     // per (element, wall)
  std::vector<std::int32_t> pair_elements;  // 2 per Verlet pair: element indices
  std::vector<std::int8_t> pair_image;      // 3 per pair: periodic image of the second
  std::vector<std::uint8_t> pair_touch;
  std::vector<double> pair_history;    // 3 per pair
  std::vector<std::int32_t> es_pairs;  // 2 per element-segment pair
  std::vector<std::uint8_t> es_touch;
  std::vector<double> es_history;      // 3 per element-segment pair
  std::vector<std::int32_t> ss_pairs;  // 2 per segment-segment pair
  std::vector<std::uint8_t> ss_touch;
  std::vector<double> ss_history;  // 3 per segment-segment pair
  std::vector<double> bond_state;  // 7 per bond: shear force, twist, bending moment
};

}  // namespace powderbed
