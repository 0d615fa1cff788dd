#pragma once
// CAN bus load of a cyclic CANopen configuration: how many bit times the frames of one
// exchange cycle (SYNC, RPDOs, TPDOs) plus the heartbeats take, nominal and with worst-case
// bit stuffing, as a fraction of the cycle. spb refuses a configuration whose worst case does
// not fit under the allowed load.

#include <cstdint>

#include "spb/hal/clock.hpp"
#include "spb/result.hpp"

namespace spb::hal::canopen {

/// Bit times of one classic CAN frame with an 11-bit id and `payload` bytes (0..8), including
/// the 3-bit interframe space: nominal (47 + 8n) or with worst-case stuffing
/// (47 + 8n + floor((34 + 8n - 1) / 4)). Real-time safe.
constexpr std::uint32_t can_frame_bits(std::uint32_t payload, bool worst_case_stuffing) noexcept {
  const std::uint32_t n = payload > 8 ? 8 : payload;
  const std::uint32_t base = 47U + 8U * n;
  return worst_case_stuffing ? base + (34U + 8U * n - 1U) / 4U : base;
}

/// Traffic of one bus: the cyclic exchange and the periodic heartbeats.
struct BusTraffic {
  std::uint32_t bitrate = 1'000'000;          ///< bit/s
  Nanoseconds cycle{4'000'000};               ///< SYNC (exchange) period
  std::uint32_t nodes = 7;                    ///< drives on this bus
  std::uint32_t rpdo_bytes[4] = {8, 0, 0, 0}; ///< payload of each RPDO per node per cycle (0 = unused)
  std::uint32_t tpdo_bytes[4] = {3, 8, 0, 0}; ///< payload of each TPDO per node per cycle (0 = unused)
  Nanoseconds heartbeat{100'000'000};         ///< producer period of the nodes and the master (0 = off)
};

/// Load of a configuration as a fraction of the bus capacity (1.0 = 100 %).
struct BusLoad {
  std::uint32_t bits_per_cycle_nominal = 0;
  std::uint32_t bits_per_cycle_worst = 0;
  double nominal = 0.0;     ///< without stuffing
  double worst_case = 0.0;  ///< with worst-case stuffing
};

/// Computes the load of `traffic`. Errors: InvalidArgument (bitrate 0, cycle <= 0, a payload
/// over 8 bytes, more than 127 nodes). Real-time safe.
Result<BusLoad> compute_bus_load(const BusTraffic& traffic) noexcept;

/// Computes the load and refuses it when the worst case exceeds `max_load` (a fraction, e.g.
/// 0.8): Error::CapacityExceeded. Other errors as compute_bus_load. Real-time safe.
Result<BusLoad> check_bus_load(const BusTraffic& traffic, double max_load) noexcept;

}  // namespace spb::hal::canopen
