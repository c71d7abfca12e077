#include <gtest/gtest.h>

#include "dem/kept_bed.hpp"

using namespace powderbed;

// The bed a process module hands on: removed bodies never stay, the module's own rule
// drops more, flags are cleared, and the contacts between two kept bodies are renumbered.
TEST(KeptBed, DropsRemovedBodiesAndRenumbersTheContactsLeft) {
  BedProduct snap;
  for (int i = 0; i < 5; ++i)
    snap.bodies.addSphere({1e-4 * i, 0, 0}, 25e-6, 0, 1000.0);
  snap.bodies.flags[1] |= kBodyRemoved;  // gone
  snap.bodies.flags[2] |= kBodyFrozen;   // stays, unfrozen
  auto contact = [&](int a, int b, double f) {
    snap.contacts.body_a.push_back(a);
    snap.contacts.body_b.push_back(b);
    snap.contacts.point.push_back({f, 0, 0});
    snap.contacts.normal_force.push_back({0, 0, f});
    snap.contacts.tangential_force.push_back({f, f, 0});
  };
  contact(0, 1, 1.0);  // with a removed body: dropped
  contact(2, 3, 2.0);
  contact(3, 4, 3.0);  // with a body the rule drops: dropped
  contact(0, 2, 4.0);
  snap.time = 0.25;
  snap.walls.push_back({});
  snap.walls.back().name = "roller";

  // The rule: everything left of x = 0.35 mm.
  const BedProduct bed =
      dem::keptBed(snap, [](const BodyStore& b, std::size_t i) { return b.px[i] < 3.5e-4; });
  ASSERT_EQ(bed.bodies.size(), 3u);  // bodies 0, 2 and 3
  EXPECT_EQ(bed.bodies.id[0], snap.bodies.id[0]);
  EXPECT_EQ(bed.bodies.id[1], snap.bodies.id[2]);
  EXPECT_EQ(bed.bodies.id[2], snap.bodies.id[3]);
  for (std::size_t i = 0; i < bed.bodies.size(); ++i)
    EXPECT_EQ(bed.bodies.flags[i], 0);
  ASSERT_EQ(bed.contacts.size(), 2u);
  EXPECT_EQ(bed.contacts.body_a[0], 1);  // 2-3 became 1-2
  EXPECT_EQ(bed.contacts.body_b[0], 2);
  EXPECT_DOUBLE_EQ(bed.contacts.normal_force[0][2], 2.0);
  EXPECT_EQ(bed.contacts.body_a[1], 0);  // 0-2 became 0-1
  EXPECT_EQ(bed.contacts.body_b[1], 1);
  EXPECT_DOUBLE_EQ(bed.contacts.tangential_force[1][0], 4.0);
  EXPECT_DOUBLE_EQ(bed.time, 0.25);
  ASSERT_EQ(bed.walls.size(), 1u);
  EXPECT_EQ(bed.walls[0].name, "roller");

  // No rule: every body not removed.
  EXPECT_EQ(dem::keptBed(snap).bodies.size(), 4u);
}
