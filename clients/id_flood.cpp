#include "clients/id_flood.hpp"

#include "wire/conversions.hpp"

namespace lanecast::clients {
namespace {

// Above every fleet id the load generator gives ((segment + 1) * 10,000,000 + ...).
constexpr std::int32_t kFloodIdBase = 2'100'000'000;

}  // namespace

IdFlood::IdFlood(const IdFloodOptions& options, dds_entity_t publisher, dds_entity_t topic)
    : options_(options) {
  if (options_.ids_per_s <= 0.0) return;
  wire::Qos q;
  wire::vehicle_state_writer_qos(q, 1);
  writer_ = wire::Entity(dds_create_writer(publisher, topic, q.get(), nullptr), "flood writer");
}

void IdFlood::write_frame(double t_s, std::int64_t frame_time_ns, std::int64_t frame_period_ns,
                          std::uint32_t segment_id, std::span<const core::SimVehicle> vehicles) {
  if (!writer_ || vehicles.empty() || t_s < options_.start_s ||
      t_s >= options_.start_s + options_.duration_s) {
    return;
  }
  owed_ += options_.ids_per_s * static_cast<double>(frame_period_ns) * 1e-9;
  const auto count = static_cast<std::int64_t>(owed_);
  owed_ -= static_cast<double>(count);
  lanecast_VehicleState state{};
  for (std::int64_t i = 0; i < count; ++i) {
    const core::SimVehicle& v = vehicles[static_cast<std::size_t>(sent_ % vehicles.size())];
    const wire::VehicleSample s = wire::sample_from_sim_vehicle(
        v, kFloodIdBase + static_cast<std::int32_t>(sent_ % 40'000'000),
        frame_time_ns + 1 + i * (frame_period_ns - 1) / count, segment_id);
    wire::sample_to_wire(s, state);
    if (dds_write(writer_.get(), &state) >= 0) ++sent_;
  }
  dds_write_flush(writer_.get());
}

}  // namespace lanecast::clients
