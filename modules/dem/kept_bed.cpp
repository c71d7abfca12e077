#include "dem/kept_bed.hpp"

#include <algorithm>
#include <cstdint>
#include <vector>

namespace powderbed::dem {

BedProduct keptBed(const BedProduct& snap,
                   const std::function<bool(const BodyStore&, std::size_t)>& stays) {
  const BodyStore& b = snap.bodies;
  std::vector<char> keep(b.size(), 0);
  for (std::size_t i = 0; i < b.size(); ++i)
    keep[i] = !(b.flags[i] & kBodyRemoved) && (!stays || stays(b, i));
  BedProduct bed;
  bed.bodies = b.select(keep);
  std::fill(bed.bodies.flags.begin(), bed.bodies.flags.end(), std::uint8_t{0});
  for (std::size_t c = 0; c < snap.contacts.size(); ++c) {
    const auto i = static_cast<std::size_t>(snap.contacts.body_a[c]),
               j = static_cast<std::size_t>(snap.contacts.body_b[c]);
    if (!keep[i] || !keep[j]) continue;
    bed.contacts.body_a.push_back(static_cast<std::int32_t>(bed.bodies.indexOf(b.id[i])));
    bed.contacts.body_b.push_back(static_cast<std::int32_t>(bed.bodies.indexOf(b.id[j])));
    bed.contacts.point.push_back(snap.contacts.point[c]);
    bed.contacts.normal_force.push_back(snap.contacts.normal_force[c]);
    bed.contacts.tangential_force.push_back(snap.contacts.tangential_force[c]);
  }
  bed.walls = snap.walls;
  bed.time = snap.time;
  bed.engine_state = snap.engine_state;
  return bed;
}

}  // namespace powderbed::dem
