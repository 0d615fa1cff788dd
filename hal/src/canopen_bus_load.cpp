#include "spb/hal/canopen/bus_load.hpp"

namespace spb::hal::canopen {

Result<BusLoad> compute_bus_load(const BusTraffic& t) noexcept {
  if (t.bitrate == 0 || t.cycle.count() <= 0 || t.nodes > 127 || t.heartbeat.count() < 0) {
    return Error::InvalidArgument;
  }
  BusLoad load;
  auto add = [&load](std::uint32_t payload, std::uint32_t count) {
    load.bits_per_cycle_nominal += count * can_frame_bits(payload, false);
    load.bits_per_cycle_worst += count * can_frame_bits(payload, true);
  };
  add(0, 1);  // SYNC
  for (int i = 0; i < 4; ++i) {
    if (t.rpdo_bytes[i] > 8 || t.tpdo_bytes[i] > 8) return Error::InvalidArgument;
    if (t.rpdo_bytes[i] > 0) add(t.rpdo_bytes[i], t.nodes);
    if (t.tpdo_bytes[i] > 0) add(t.tpdo_bytes[i], t.nodes);
  }
  const double cycle_s = static_cast<double>(t.cycle.count()) * 1e-9;
  const double capacity_bits = static_cast<double>(t.bitrate) * cycle_s;
  double heartbeat_nominal = 0.0;
  double heartbeat_worst = 0.0;
  if (t.heartbeat.count() > 0) {
    const double per_cycle = static_cast<double>(t.nodes + 1U) * cycle_s / (static_cast<double>(t.heartbeat.count()) * 1e-9);
    heartbeat_nominal = per_cycle * can_frame_bits(1, false);
    heartbeat_worst = per_cycle * can_frame_bits(1, true);
  }
  load.nominal = (load.bits_per_cycle_nominal + heartbeat_nominal) / capacity_bits;
  load.worst_case = (load.bits_per_cycle_worst + heartbeat_worst) / capacity_bits;
  return load;
}

Result<BusLoad> check_bus_load(const BusTraffic& traffic, double max_load) noexcept {
  if (!(max_load > 0.0) || max_load > 1.0) return Error::InvalidArgument;
  Result<BusLoad> load = compute_bus_load(traffic);
  if (!load.ok()) return load;
  if (load.value().worst_case > max_load) return Error::CapacityExceeded;
  return load;
}

}  // namespace spb::hal::canopen
