#include "core/roles/roles.hpp"

#include <algorithm>
#include <random>

#include <gtest/gtest.h>

#include "tests/support/recording_builder.hpp"

namespace lanecast::core {
namespace {

NeighbourIds roles_of(const std::vector<RoleVehicle>& vehicles, int id) {
  std::vector<NeighbourIds> out(vehicles.size());
  compute_roles(vehicles, out);
  for (std::size_t i = 0; i < vehicles.size(); ++i) {
    if (vehicles[i].id == id) return out[i];
  }
  ADD_FAILURE() << "no vehicle " << id;
  return {};
}

int role(const NeighbourIds& ids, Role r) { return ids[static_cast<std::size_t>(r)]; }

TEST(Roles, NamesInThePapersOrder) {
  std::string names;
  for (Role r : kAllRoles) names += std::string(role_name(r)) + " ";
  EXPECT_EQ(names, "LA LP PV RP RA RF FV LF ");
  Role r{};
  EXPECT_TRUE(parse_role("rf", r));
  EXPECT_EQ(r, Role::kRF);
  EXPECT_FALSE(parse_role("XX", r));
}

// Direction 2 (towards +x), ego in lane 5 of a 3-lane carriageway 5,6,7 (left of 6 is 5, right 7).
TEST(Roles, EveryRoleInDirectionTwo) {
  const std::vector<RoleVehicle> v = {
      {1, 100.0, 4.5, 6, 2},   // ego
      {2, 130.0, 4.5, 6, 2},   // PV
      {3, 160.0, 4.5, 6, 2},   // ahead of PV: not a neighbour
      {4, 70.0, 4.5, 6, 2},    // FV
      {5, 102.0, 4.5, 5, 2},   // LA (overlaps)
      {6, 120.0, 4.5, 5, 2},   // LP
      {7, 80.0, 4.5, 5, 2},    // LF
      {8, 98.0, 15.0, 7, 2},   // RA (a truck overlapping)
      {9, 125.0, 4.5, 7, 2},   // RP
      {10, 60.0, 4.5, 7, 2},   // RF
      {11, 101.0, 4.5, 6, 1},  // other direction: never a neighbour
  };
  const NeighbourIds ids = roles_of(v, 1);
  EXPECT_EQ(role(ids, Role::kPV), 2);
  EXPECT_EQ(role(ids, Role::kFV), 4);
  EXPECT_EQ(role(ids, Role::kLA), 5);
  EXPECT_EQ(role(ids, Role::kLP), 6);
  EXPECT_EQ(role(ids, Role::kLF), 7);
  EXPECT_EQ(role(ids, Role::kRA), 8);
  EXPECT_EQ(role(ids, Role::kRP), 9);
  EXPECT_EQ(role(ids, Role::kRF), 10);
}

// Direction 1 moves towards -x: "ahead" is smaller x, the left lane of k is k+1.
TEST(Roles, EveryRoleInDirectionOne) {
  const std::vector<RoleVehicle> v = {
      {1, 300.0, 4.5, 3, 1},  // ego, lanes 2 (right), 3, 4 (left)
      {2, 270.0, 4.5, 3, 1},  // PV (smaller x)
      {3, 330.0, 4.5, 3, 1},  // FV
      {4, 301.0, 4.5, 4, 1},  // LA
      {5, 250.0, 4.5, 4, 1},  // LP
      {6, 340.0, 4.5, 4, 1},  // LF
      {7, 299.0, 4.5, 2, 1},  // RA
      {8, 280.0, 4.5, 2, 1},  // RP
      {9, 320.0, 4.5, 2, 1},  // RF
  };
  const NeighbourIds ids = roles_of(v, 1);
  EXPECT_EQ(role(ids, Role::kPV), 2);
  EXPECT_EQ(role(ids, Role::kFV), 3);
  EXPECT_EQ(role(ids, Role::kLA), 4);
  EXPECT_EQ(role(ids, Role::kLP), 5);
  EXPECT_EQ(role(ids, Role::kLF), 6);
  EXPECT_EQ(role(ids, Role::kRA), 7);
  EXPECT_EQ(role(ids, Role::kRP), 8);
  EXPECT_EQ(role(ids, Role::kRF), 9);
  // Seen from the PV, the ego is its follower.
  EXPECT_EQ(role(roles_of(v, 2), Role::kFV), 1);
}

TEST(Roles, EdgeLanesHaveNoNeighboursBeyondThem) {
  // Direction 2, two lanes 5 (left/inner) and 6 (right/outer).
  const std::vector<RoleVehicle> v = {
      {1, 100.0, 4.5, 6, 2},
      {2, 110.0, 4.5, 5, 2},
      {3, 90.0, 4.5, 4, 1},  // the median band / other carriageway
  };
  const NeighbourIds outer = roles_of(v, 1);
  EXPECT_EQ(role(outer, Role::kLP), 2);
  for (Role r : {Role::kRP, Role::kRA, Role::kRF, Role::kPV, Role::kFV, Role::kLA, Role::kLF}) {
    EXPECT_EQ(role(outer, r), 0) << role_name(r);
  }
  const NeighbourIds inner = roles_of(v, 2);
  EXPECT_EQ(role(inner, Role::kRF), 1);
  for (Role r : {Role::kLP, Role::kLA, Role::kLF}) EXPECT_EQ(role(inner, r), 0);
}

TEST(Roles, AlongsideMeansLongitudinalOverlapOfTheBoxes) {
  // Ego 4.5 m long at x=100: its box spans 97.75..102.25. A 4.5 m car overlaps while |dx| < 4.5.
  auto left_role_at = [](double x) {
    return roles_of({{1, 100.0, 4.5, 6, 2}, {2, x, 4.5, 5, 2}}, 1);
  };
  EXPECT_EQ(role(left_role_at(104.4), Role::kLA), 2);
  EXPECT_EQ(role(left_role_at(104.6), Role::kLP), 2);
  EXPECT_EQ(role(left_role_at(104.6), Role::kLA), 0);
  EXPECT_EQ(role(left_role_at(95.6), Role::kLA), 2);
  EXPECT_EQ(role(left_role_at(95.4), Role::kLF), 2);
  // Several alongside: the nearest by centre; the others are not LP/LF either.
  const NeighbourIds ids = roles_of(
      {{1, 100.0, 4.5, 6, 2}, {2, 103.0, 4.5, 5, 2}, {3, 99.0, 15.0, 5, 2}, {4, 130.0, 4.5, 5, 2}},
      1);
  EXPECT_EQ(role(ids, Role::kLA), 3);
  EXPECT_EQ(role(ids, Role::kLP), 4);
  EXPECT_EQ(role(ids, Role::kLF), 0);
}

TEST(Roles, PrecedingInAnAdjacentLaneIsTheSmallestGapAndTiesGoToTheSmallerId) {
  // A long truck whose rear is nearer than a car's, although its centre is further.
  const NeighbourIds ids =
      roles_of({{1, 100.0, 4.5, 6, 2}, {2, 115.0, 4.5, 5, 2}, {3, 120.0, 18.0, 5, 2}}, 1);
  EXPECT_EQ(role(ids, Role::kLP), 3);  // truck rear at 111 < car rear at 112.75
  const NeighbourIds tie =
      roles_of({{1, 100.0, 4.5, 6, 2}, {7, 103.0, 4.5, 5, 2}, {5, 97.0, 4.5, 5, 2}}, 1);
  EXPECT_EQ(role(tie, Role::kLA), 5);
}

// The seed paper's Table I: vehicle 48 (direction 1) leaves lane 3 for lane 2 at frame 1148, and
// its ids switch to the new lane's vehicles in that same frame.
TEST(Roles, ReproducesTheSeedPapersTableOne) {
  const double ego_x = 153.19 + 2.25;
  const std::vector<RoleVehicle> before = {{48, ego_x, 4.5, 3, 1},
                                           {46, ego_x - 40.0, 4.5, 3, 1},
                                           {49, ego_x + 35.0, 4.5, 3, 1},
                                           {45, ego_x + 20.0, 4.5, 2, 1}};
  const NeighbourIds b = roles_of(before, 48);
  EXPECT_EQ(role(b, Role::kPV), 46);
  EXPECT_EQ(role(b, Role::kFV), 49);
  EXPECT_EQ(role(b, Role::kRF), 45);
  EXPECT_EQ(role(b, Role::kLP) + role(b, Role::kLA) + role(b, Role::kLF) + role(b, Role::kRP) +
                role(b, Role::kRA),
            0);
  std::vector<RoleVehicle> after = before;
  after[0].lane_id = 2;
  const NeighbourIds a = roles_of(after, 48);
  EXPECT_EQ(role(a, Role::kPV), 0);
  EXPECT_EQ(role(a, Role::kFV), 45);
  EXPECT_EQ(role(a, Role::kLP), 46);
  EXPECT_EQ(role(a, Role::kLF), 49);
  EXPECT_EQ(role(a, Role::kLA) + role(a, Role::kRP) + role(a, Role::kRA) + role(a, Role::kRF), 0);
}

// The per-ego pass gives compute_role_slots' slots for every ego, on random traffic with ties:
// positions on a coarse grid (equal distances), shared centres, trucks and cars, both directions.
TEST(Roles, RolesOfSelectedEgosEqualTheWholeFramesRoles) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> grid(0, 60);
  std::uniform_int_distribution<int> lane(2, 7);  // direction 1: lanes 2-4, direction 2: 5-7
  std::uniform_int_distribution<int> id_gap(1, 3);
  int checked = 0;
  for (int scene = 0; scene < 200; ++scene) {
    std::vector<RoleVehicle> vehicles;
    const int n = 1 + scene % 40;
    int id = 0;
    for (int i = 0; i < n; ++i) {
      RoleVehicle v;
      id += id_gap(rng);
      v.id = id;
      v.centre_x_m = 2.5 * grid(rng);
      v.length_m = i % 5 == 0 ? 16.0 : 4.5;
      v.lane_id = lane(rng);
      v.driving_direction = v.lane_id <= 4 ? 1 : 2;
      vehicles.push_back(v);
    }
    std::shuffle(vehicles.begin(), vehicles.end(), rng);
    std::vector<NeighbourSlots> whole(vehicles.size());
    compute_role_slots(vehicles, whole);
    std::vector<std::size_t> egos;
    for (std::size_t i = 0; i < vehicles.size(); i += static_cast<std::size_t>(1 + scene % 3)) {
      egos.push_back(i);
    }
    std::vector<NeighbourSlots> selected(vehicles.size());
    compute_role_slots_of(vehicles, egos, selected);
    for (const std::size_t e : egos) {
      EXPECT_EQ(selected[e], whole[e]) << "scene " << scene << ", vehicle " << vehicles[e].id;
      ++checked;
    }
  }
  EXPECT_GT(checked, 1500);
}

// Twelve vehicles on two lanes each way, entering one by one, one of them changing lane; the
// builder writes compute_roles' ids into the rows.
Recording two_way_recording() {
  std::vector<testing::VehiclePlan> plans;
  for (int i = 0; i < 12; ++i) {
    testing::VehiclePlan p;
    p.direction = i % 2 == 0 ? 2 : 1;
    p.lane = p.direction == 2 ? 5 + (i / 2) % 2 : 2 + (i / 2) % 2;
    p.start_x_m = p.direction == 2 ? 10.0 + 17.0 * i : 400.0 - 17.0 * i;
    p.speed_mps = 22.0 + i;
    p.first_frame = 1 + 3 * i;
    p.last_frame = 200;
    if (i == 4) {
      p.change_frame = 90;
      p.to_lane = 6;
    }
    plans.push_back(p);
  }
  return testing::build_recording(plans);
}

TEST(Roles, ComputedRolesEqualARecordingsIdColumns) {
  const Recording r = two_way_recording();
  // The builder wrote compute_roles' ids into the rows; recomputing them from positions alone, with
  // the vehicles in reverse order, must give the same ids: roles do not depend on input order.
  int checked = 0;
  for (int f = 1; f <= r.num_frames(); ++f) {
    const auto rows = r.frame_row_indexes(f);
    std::vector<RoleVehicle> vehicles;
    for (auto it = rows.rbegin(); it != rows.rend(); ++it) {
      const TrackRow& row = r.rows[*it];
      vehicles.push_back(
          {row.id, row.centre_x_m(), row.width_m, row.lane_id, r.track(row.id).driving_direction});
    }
    std::vector<NeighbourIds> computed(vehicles.size());
    compute_roles(vehicles, computed);
    for (std::size_t i = 0; i < vehicles.size(); ++i) {
      EXPECT_EQ(computed[i], recorded_neighbours(*r.row_at(vehicles[i].id, f)));
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000);
  NeighbourIds ids{};
  TrackRow row;
  ids = {1, 2, 3, 4, 5, 6, 7, 8};
  set_recorded_neighbours(row, ids);
  EXPECT_EQ(recorded_neighbours(row), ids);
  EXPECT_EQ(row.left_alongside_id, 1);
  EXPECT_EQ(row.preceding_id, 3);
  EXPECT_EQ(row.left_following_id, 8);
}

// The slots name, by position, exactly the vehicles whose ids the recording's columns give.
TEST(Roles, SlotsPointAtTheVehiclesOfTheRecordedIds) {
  const Recording r = two_way_recording();
  int present = 0;
  for (int f = 1; f <= r.num_frames(); ++f) {
    std::vector<RoleVehicle> vehicles;
    for (const std::uint32_t index : r.frame_row_indexes(f)) {
      const TrackRow& row = r.rows[index];
      vehicles.push_back(
          {row.id, row.centre_x_m(), row.width_m, row.lane_id, r.track(row.id).driving_direction});
    }
    std::vector<NeighbourSlots> slots(vehicles.size());
    compute_role_slots(vehicles, slots);
    for (std::size_t i = 0; i < vehicles.size(); ++i) {
      const NeighbourIds recorded = recorded_neighbours(*r.row_at(vehicles[i].id, f));
      for (std::size_t k = 0; k < recorded.size(); ++k) {
        if (recorded[k] == 0) {
          EXPECT_EQ(slots[i][k], kNoSlot);
          continue;
        }
        ASSERT_GE(slots[i][k], 0);
        ASSERT_LT(static_cast<std::size_t>(slots[i][k]), vehicles.size());
        EXPECT_EQ(vehicles[static_cast<std::size_t>(slots[i][k])].id, recorded[k]);
        ++present;
      }
    }
  }
  EXPECT_GT(present, 1000);
}

}  // namespace
}  // namespace lanecast::core
