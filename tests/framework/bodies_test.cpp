#include <gtest/gtest.h>

#include <limits>

#include <cmath>

#include "powderbed/bodies.hpp"

using namespace powderbed;

TEST(BodyStore, SphereMassAndInertiaFromDensity) {
  BodyStore b;
  const auto i = b.addSphere({1, 2, 3}, 2.0, 0, 1000.0);
  const double m = 1000.0 * 4.0 / 3.0 * M_PI * 8.0;
  EXPECT_DOUBLE_EQ(b.mass[i], m);
  EXPECT_DOUBLE_EQ(b.ix[i], 0.4 * m * 4.0);
  EXPECT_EQ(b.kind[i], BodyKind::kSphere);
  EXPECT_EQ(b.member_first[i], -1);
  EXPECT_NO_THROW(b.validate());
}

TEST(BodyStore, ClumpsKeepMembersAndBoundingRadius) {
  BodyStore b;
  b.addSphere({0, 0, 0}, 1.0, 0, 1.0);
  const auto c =
      b.addClump({5, 0, 0}, {1, 0, 0, 0},
                 {{{-0.5, 0, 0}, 1.0}, {{0.5, 0, 0}, 1.0}, {{0, 0, 1}, 0.5}}, {3.0, {1, 2, 3}}, 1);
  EXPECT_EQ(b.member_count[c], 3);
  EXPECT_EQ(b.memberCount(), 3u);
  EXPECT_DOUBLE_EQ(b.radius[c], 1.5);
  EXPECT_EQ(b.member_body[2], static_cast<int>(c));
  EXPECT_NO_THROW(b.validate());
}

TEST(BodyStore, FibresAreNodesJoinedByBonds) {
  BodyStore b;
  const auto f = b.addFibre({{0, 0, 0}, {30e-6, 0, 0}, {30e-6, 40e-6, 0}}, 4e-6, 1, {1, 2, 1},
                            {1e-3, 1e-3, 1e-3});
  EXPECT_EQ(b.size(), 3u);
  EXPECT_EQ(b.bondCount(), 2u);
  EXPECT_EQ(b.fibre_bond_count[f], 2);
  EXPECT_DOUBLE_EQ(b.bond_rest_length[0], 30e-6);
  EXPECT_DOUBLE_EQ(b.bond_rest_length[1], 40e-6);
  EXPECT_EQ(b.kind[1], BodyKind::kFibreNode);
  EXPECT_EQ(b.fibre[2], static_cast<int>(f));
  EXPECT_NO_THROW(b.validate());
}

TEST(BodyStore, PermuteKeepsIdsAndRemapsBondsAndMembers) {
  BodyStore b;
  b.addSphere({0, 0, 0}, 1, 0, 1);                                           // id 0
  b.addFibre({{0, 0, 0}, {1, 0, 0}}, 0.1, 0, {1, 1}, {1, 1});                // ids 1, 2
  b.addClump({9, 9, 9}, {1, 0, 0, 0}, {{{0, 0, 0}, 1}}, {1, {1, 1, 1}}, 0);  // id 3
  b.permute({3, 2, 0, 1});
  EXPECT_EQ(b.id[0], 3);
  EXPECT_EQ(b.indexOf(3), 0u);
  EXPECT_EQ(b.indexOf(1), 3u);
  EXPECT_EQ(b.bond_a[0], 3);  // node id 1 now at index 3
  EXPECT_EQ(b.bond_b[0], 1);  // node id 2 now at index 1
  EXPECT_EQ(b.member_body[0], 0);
  EXPECT_DOUBLE_EQ(b.px[0], 9.0);
  EXPECT_NO_THROW(b.validate());
  EXPECT_THROW(b.permute({0, 0, 1, 2}), std::invalid_argument);
}

TEST(BodyStore, AppendShiftsIndicesAndAssignsNewIds) {
  BodyStore a, d;
  a.addSphere({0, 0, 0}, 1, 0, 1);
  d.addFibre({{0, 0, 0}, {1, 0, 0}}, 0.1, 0, {1, 1}, {1, 1});
  d.addClump({0, 0, 5}, {1, 0, 0, 0}, {{{0, 0, 0}, 1}}, {1, {1, 1, 1}}, 0);
  a.append(d);
  ASSERT_EQ(a.size(), 4u);
  EXPECT_EQ(a.id[1], 1);
  EXPECT_EQ(a.bond_a[0], 1);
  EXPECT_EQ(a.bond_b[0], 2);
  EXPECT_EQ(a.member_body[0], 3);
  EXPECT_EQ(a.member_first[3], 0);
  EXPECT_EQ(a.indexOf(3), 3u);
  EXPECT_NO_THROW(a.validate());
}

TEST(BodyStore, ValidateNamesTheBadBody) {
  BodyStore b;
  b.addSphere({0, 0, 0}, 1, 0, 1);
  b.addSphere({0, 0, 0}, 1, 0, 1);
  b.radius[1] = -1;
  try {
    b.validate();
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "sphere id 1 has a non-positive radius");
  }
  b.radius[1] = 1;
  b.vz[0] = std::nan("");
  try {
    b.validate();
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "sphere id 0 has a non-finite position, velocity or spin");
  }
}

// What fuzz/run.sh bed found in damaged files: an id at the top of the range (the next
// id, the largest plus one, overflowed), and member and bond ranges whose ends overflow
// an int. Each is one sentence now, before any arithmetic on them.
TEST(BodyStore, ValidateRefusesIdsAndRangesThatWouldOverflow) {
  auto refusal = [](const BodyStore& b) {
    try {
      b.validate();
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  BodyStore b;
  b.addSphere({0, 0, 0}, 1, 0, 1);
  b.addClump({5, 0, 0}, {1, 0, 0, 0}, {{{0, 0, 0}, 1.0}}, {1.0, {1, 1, 1}}, 0);
  b.addFibre({{0, 0, 0}, {3, 0, 0}, {6, 0, 0}}, 0.5, 0, {1, 1, 1}, {1e-3, 1e-3, 1e-3});
  ASSERT_EQ(refusal(b), "no error");
  BodyStore top = b;
  top.id[0] = std::numeric_limits<std::int64_t>::max();
  EXPECT_EQ(refusal(top), "sphere id 9223372036854775807 lies outside the ids 0 .. 2^62 - 1");
  top.id[0] = -3;
  EXPECT_EQ(refusal(top), "sphere id -3 lies outside the ids 0 .. 2^62 - 1");
  BodyStore members = b;
  members.member_first[1] = std::numeric_limits<std::int32_t>::max();
  EXPECT_EQ(refusal(members), "clump id 1 has an invalid member range");
  BodyStore bonds = b;
  bonds.fibre_first_bond[0] = std::numeric_limits<std::int32_t>::max();
  EXPECT_EQ(refusal(bonds), "fibre id 0 has an invalid bond range");
  bonds.fibre_first_bond[0] = 0;
  bonds.fibre_id[0] = std::numeric_limits<std::int64_t>::max();
  EXPECT_EQ(refusal(bonds), "fibre id 9223372036854775807 lies outside the ids 0 .. 2^62 - 1");
}
