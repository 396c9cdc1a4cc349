#include "core/roles/roles.hpp"

#include <algorithm>
#include <cassert>
#include <cctype>
#include <cmath>
#include <limits>
#include <tuple>

namespace lanecast::core {

namespace {
constexpr std::array<std::string_view, kNumRoles> kRoleNames = {"LA", "LP", "PV", "RP",
                                                                "RA", "RF", "FV", "LF"};
constexpr std::size_t idx(Role role) { return static_cast<std::size_t>(role); }

// Longitudinal position in the driving direction.
double along(const RoleVehicle& v) {
  return v.driving_direction == 1 ? -v.centre_x_m : v.centre_x_m;
}
}  // namespace

std::string_view role_name(Role role) { return kRoleNames[idx(role)]; }

bool parse_role(std::string_view name, Role& out) {
  for (Role role : kAllRoles) {
    const std::string_view expected = role_name(role);
    if (name.size() == 2 && std::toupper(static_cast<unsigned char>(name[0])) == expected[0] &&
        std::toupper(static_cast<unsigned char>(name[1])) == expected[1]) {
      out = role;
      return true;
    }
  }
  return false;
}

NeighbourIds recorded_neighbours(const TrackRow& row) {
  NeighbourIds ids{};
  ids[idx(Role::kLA)] = row.left_alongside_id;
  ids[idx(Role::kLP)] = row.left_preceding_id;
  ids[idx(Role::kPV)] = row.preceding_id;
  ids[idx(Role::kRP)] = row.right_preceding_id;
  ids[idx(Role::kRA)] = row.right_alongside_id;
  ids[idx(Role::kRF)] = row.right_following_id;
  ids[idx(Role::kFV)] = row.following_id;
  ids[idx(Role::kLF)] = row.left_following_id;
  return ids;
}

void set_recorded_neighbours(TrackRow& row, const NeighbourIds& ids) {
  row.left_alongside_id = ids[idx(Role::kLA)];
  row.left_preceding_id = ids[idx(Role::kLP)];
  row.preceding_id = ids[idx(Role::kPV)];
  row.right_preceding_id = ids[idx(Role::kRP)];
  row.right_alongside_id = ids[idx(Role::kRA)];
  row.right_following_id = ids[idx(Role::kRF)];
  row.following_id = ids[idx(Role::kFV)];
  row.left_following_id = ids[idx(Role::kLF)];
}

void compute_roles(std::span<const RoleVehicle> vehicles, std::span<NeighbourIds> out) {
  assert(vehicles.size() == out.size());
  std::vector<NeighbourSlots> slots(vehicles.size());
  compute_role_slots(vehicles, slots);
  for (std::size_t i = 0; i < vehicles.size(); ++i) {
    for (std::size_t r = 0; r < slots[i].size(); ++r) {
      out[i][r] = slots[i][r] == kNoSlot ? 0 : vehicles[static_cast<std::size_t>(slots[i][r])].id;
    }
  }
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
using Order = std::vector<std::size_t>;
using OrderRange = std::pair<Order::const_iterator, Order::const_iterator>;

// Vehicle indexes grouped by (direction, lane), each group ordered along the driving direction.
Order by_lane_and_position(std::span<const RoleVehicle> vehicles) {
  Order order(vehicles.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto key = [&](std::size_t i) {
    const RoleVehicle& v = vehicles[i];
    return std::make_tuple(v.driving_direction, v.lane_id, along(v), v.id);
  };
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return key(a) < key(b); });
  return order;
}

// [begin, end) of the group of (direction, lane) within `order`.
OrderRange lane_group(std::span<const RoleVehicle> vehicles, const Order& order, int direction,
                      int lane) {
  const auto lo = std::lower_bound(order.begin(), order.end(), std::make_pair(direction, lane),
                                   [&](std::size_t i, const std::pair<int, int>& k) {
                                     return std::make_pair(vehicles[i].driving_direction,
                                                           vehicles[i].lane_id) < k;
                                   });
  auto hi = lo;
  while (hi != order.end() && vehicles[*hi].driving_direction == direction &&
         vehicles[*hi].lane_id == lane) {
    ++hi;
  }
  return {lo, hi};
}

// PV and FV of the ego at `it` in its own ordered group: the nearest ahead and behind (skipping
// any vehicle at exactly the same position, which valid data never has).
void same_lane_slots(std::span<const RoleVehicle> vehicles, OrderRange own,
                     Order::const_iterator it, NeighbourSlots& slots) {
  const double s = along(vehicles[*it]);
  for (auto j = it + 1; j != own.second; ++j) {
    if (along(vehicles[*j]) > s) {
      slots[idx(Role::kPV)] = static_cast<std::int32_t>(*j);
      break;
    }
  }
  for (auto j = it; j != own.first;) {
    --j;
    if (along(vehicles[*j]) < s) {
      slots[idx(Role::kFV)] = static_cast<std::int32_t>(*j);
      break;
    }
  }
}

// The alongside, preceding and following vehicles of `ego` in an adjacent lane's group: the
// nearest of each, equal distances to the smaller id.
void adjacent_lane_slots(std::span<const RoleVehicle> vehicles, OrderRange lane,
                         const RoleVehicle& ego, Role alongside, Role preceding, Role following,
                         NeighbourSlots& slots) {
  using Candidate = std::tuple<double, int, std::int32_t>;  // (distance, id, slot)
  const double s = along(ego);
  Candidate best_alongside{kInf, 0, kNoSlot};
  Candidate best_ahead{kInf, 0, kNoSlot};
  Candidate best_behind{kInf, 0, kNoSlot};
  for (auto j = lane.first; j != lane.second; ++j) {
    const RoleVehicle& other = vehicles[*j];
    const double ds = along(other) - s;
    const double half_lengths = (other.length_m + ego.length_m) / 2.0;
    Candidate* best = nullptr;
    double distance = 0.0;
    if (std::abs(ds) < half_lengths) {
      best = &best_alongside;
      distance = std::abs(ds);
    } else if (ds > 0.0) {
      best = &best_ahead;
      distance = ds - half_lengths;
    } else {
      best = &best_behind;
      distance = -ds - half_lengths;
    }
    *best = std::min(*best, Candidate{distance, other.id, static_cast<std::int32_t>(*j)});
  }
  slots[idx(alongside)] = std::get<2>(best_alongside);
  slots[idx(preceding)] = std::get<2>(best_ahead);
  slots[idx(following)] = std::get<2>(best_behind);
}

}  // namespace

void compute_role_slots(std::span<const RoleVehicle> vehicles, std::span<NeighbourSlots> out) {
  assert(vehicles.size() == out.size());
  const Order order = by_lane_and_position(vehicles);
  for (std::size_t g = 0; g < order.size();) {
    // One group at a time: its own lane and its two neighbours are the same for all its members.
    const RoleVehicle& first = vehicles[order[g]];
    const int direction = first.driving_direction;
    const int lane = first.lane_id;
    const OrderRange own = lane_group(vehicles, order, direction, lane);
    const int left = direction == 1 ? lane + 1 : lane - 1;
    const int right = direction == 1 ? lane - 1 : lane + 1;
    const OrderRange left_group = lane_group(vehicles, order, direction, left);
    const OrderRange right_group = lane_group(vehicles, order, direction, right);
    for (auto it = own.first; it != own.second; ++it) {
      const RoleVehicle& ego = vehicles[*it];
      NeighbourSlots& slots = out[*it];
      slots.fill(kNoSlot);
      same_lane_slots(vehicles, own, it, slots);
      adjacent_lane_slots(vehicles, left_group, ego, Role::kLA, Role::kLP, Role::kLF, slots);
      adjacent_lane_slots(vehicles, right_group, ego, Role::kRA, Role::kRP, Role::kRF, slots);
    }
    g = static_cast<std::size_t>(own.second - order.begin());
  }
}

void compute_role_slots_of(std::span<const RoleVehicle> vehicles, std::span<const std::size_t> egos,
                           std::span<NeighbourSlots> out) {
  assert(vehicles.size() == out.size());
  // (along, id, slot) for the same lane, (distance, id, slot) beside: the orders
  // compute_role_slots breaks ties by.
  using Candidate = std::tuple<double, int, std::int32_t>;
  for (const std::size_t e : egos) {
    const RoleVehicle& ego = vehicles[e];
    const double s = along(ego);
    const int left = ego.driving_direction == 1 ? ego.lane_id + 1 : ego.lane_id - 1;
    const int right = ego.driving_direction == 1 ? ego.lane_id - 1 : ego.lane_id + 1;
    Candidate ahead{kInf, 0, kNoSlot};
    Candidate behind{-kInf, 0, kNoSlot};  // the largest (along, id) behind
    std::array<Candidate, kNumRoles> beside;
    beside.fill({kInf, 0, kNoSlot});
    for (std::size_t j = 0; j < vehicles.size(); ++j) {
      const RoleVehicle& other = vehicles[j];
      if (other.driving_direction != ego.driving_direction) continue;
      const double a = along(other);
      const Candidate candidate{a, other.id, static_cast<std::int32_t>(j)};
      if (other.lane_id == ego.lane_id) {
        if (a > s) ahead = std::min(ahead, candidate);
        if (a < s) behind = std::max(behind, candidate);
        continue;
      }
      if (other.lane_id != left && other.lane_id != right) continue;
      const bool is_left = other.lane_id == left;
      const double ds = a - s;
      const double half_lengths = (other.length_m + ego.length_m) / 2.0;
      Role role = Role::kLA;
      double distance = 0.0;
      if (std::abs(ds) < half_lengths) {
        role = is_left ? Role::kLA : Role::kRA;
        distance = std::abs(ds);
      } else if (ds > 0.0) {
        role = is_left ? Role::kLP : Role::kRP;
        distance = ds - half_lengths;
      } else {
        role = is_left ? Role::kLF : Role::kRF;
        distance = -ds - half_lengths;
      }
      Candidate& best = beside[idx(role)];
      best = std::min(best, Candidate{distance, other.id, static_cast<std::int32_t>(j)});
    }
    NeighbourSlots& slots = out[e];
    for (const Role role : {Role::kLA, Role::kLP, Role::kLF, Role::kRA, Role::kRP, Role::kRF}) {
      slots[idx(role)] = std::get<2>(beside[idx(role)]);
    }
    slots[idx(Role::kPV)] = std::get<2>(ahead);
    slots[idx(Role::kFV)] = std::get<2>(behind);
  }
}

std::vector<NeighbourIds> compute_roles_in_frame(const Recording& recording, int frame) {
  const std::span<const std::uint32_t> rows = recording.frame_row_indexes(frame);
  std::vector<RoleVehicle> vehicles;
  vehicles.reserve(rows.size());
  for (const std::uint32_t r : rows) {
    const TrackRow& row = recording.rows[r];
    vehicles.push_back({row.id, row.centre_x_m(), row.width_m, row.lane_id,
                        recording.track(row.id).driving_direction});
  }
  std::vector<NeighbourIds> out(vehicles.size());
  compute_roles(vehicles, out);
  return out;
}

}  // namespace lanecast::core
