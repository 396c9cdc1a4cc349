// The paper's eight neighbour roles, and a function that computes them for every vehicle of one
// frame from positions, lanes and directions alone (the live service has no ids on the wire).
//
// Definitions (highD's, in each vehicle's driving direction):
//  - PV / FV: the nearest vehicle ahead / behind in the same lane (by box centre).
//  - In the lane to the driver's left (L*) and right (R*): "alongside" (LA, RA) is a vehicle whose
//    box overlaps the ego's longitudinally (the nearest by centre if several); of the others, the
//    nearest ahead is "preceding" (LP, RP, smallest gap) and the nearest behind "following"
//    (LF, RF).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "core/data/recording.hpp"

namespace lanecast::core {

// In the paper's order {LA, LP, PV, RP, RA, RF, FV, LF}.
enum class Role : std::uint8_t { kLA, kLP, kPV, kRP, kRA, kRF, kFV, kLF };
inline constexpr int kNumRoles = 8;
inline constexpr std::array<Role, kNumRoles> kAllRoles = {
    Role::kLA, Role::kLP, Role::kPV, Role::kRP, Role::kRA, Role::kRF, Role::kFV, Role::kLF};
std::string_view role_name(Role role);
// Parses "LA", "lp", ...; returns false for anything else.
bool parse_role(std::string_view name, Role& out);

// Neighbour ids by role (index = static_cast<int>(Role)); 0 = absent.
using NeighbourIds = std::array<int, kNumRoles>;

// The ids a highD row carries, by role.
NeighbourIds recorded_neighbours(const TrackRow& row);
// Writes `ids` into a row's id columns.
void set_recorded_neighbours(TrackRow& row, const NeighbourIds& ids);

// What the role function needs of a vehicle.
struct RoleVehicle {
  int id = 0;
  double centre_x_m = 0.0;
  double length_m = 0.0;  // extent in x
  int lane_id = 0;
  int driving_direction = 2;  // 1: towards -x, 2: towards +x
};

// Computes the roles of every vehicle in `vehicles` (all present at one instant) into `out`
// (same size and order). Left/right lanes follow highD: in direction 1 the left lane of k is k+1,
// in direction 2 it is k-1. Deterministic: ties go to the smaller id.
void compute_roles(std::span<const RoleVehicle> vehicles, std::span<NeighbourIds> out);

// Neighbours by role as positions in the `vehicles` given to compute_role_slots; kNoSlot = absent.
using NeighbourSlots = std::array<std::int32_t, kNumRoles>;
inline constexpr std::int32_t kNoSlot = -1;
// compute_roles, giving each neighbour's position in `vehicles` rather than its id (for callers
// that keep the vehicles' states in the same order).
void compute_role_slots(std::span<const RoleVehicle> vehicles, std::span<NeighbourSlots> out);
// The same roles for the vehicles at positions `egos` only (the other entries of `out` are left
// as they were), by one pass over `vehicles` per ego: cheaper than compute_role_slots when the
// egos are few among many vehicles (a time step only a new vehicle reported at).
void compute_role_slots_of(std::span<const RoleVehicle> vehicles, std::span<const std::size_t> egos,
                           std::span<NeighbourSlots> out);

// The roles of every vehicle present in `frame` of `recording`, in the order of
// recording.frame_row_indexes(frame).
std::vector<NeighbourIds> compute_roles_in_frame(const Recording& recording, int frame);

}  // namespace lanecast::core
