#pragma once
// Seeded random CAN frames (standard, extended, RTR, FD with and without BRS) for the CAN
// property tests, and frame equality ignoring the timestamp.

#include <array>
#include <cstdint>
#include <random>

#include "spb/hal/can_bus.hpp"

namespace spb::test {

/// Payload lengths a CAN FD frame can carry.
inline constexpr std::array<std::uint8_t, 16> kFdLengths{0, 1, 2, 3, 4, 5, 6, 7, 8,
                                                         12, 16, 20, 24, 32, 48, 64};

/// A valid random frame; FD frames (a third of them) only when `allow_fd`.
inline hal::CanFrame random_frame(std::mt19937& rng, bool allow_fd) {
  hal::CanFrame f;
  const bool extended = rng() % 2 == 0;
  f.id = static_cast<std::uint32_t>(rng()) & (extended ? 0x1FFFFFFFU : 0x7FFU);
  f.flags = extended ? hal::CanFrame::kExtended : std::uint8_t{0};
  if (allow_fd && rng() % 3 == 0) {
    f.flags |= hal::CanFrame::kFd;
    if (rng() % 2 == 0) {
      f.flags |= hal::CanFrame::kBrs;
    }
    f.len = kFdLengths[rng() % kFdLengths.size()];
  } else {
    if (rng() % 5 == 0) {
      f.flags |= hal::CanFrame::kRtr;
    }
    f.len = static_cast<std::uint8_t>(rng() % 9);
  }
  if (!f.rtr()) {
    for (std::size_t i = 0; i < f.len; ++i) {
      f.data[i] = static_cast<std::uint8_t>(rng());
    }
  }
  return f;
}

/// Same identifier, flags, length and payload (timestamps are not compared).
inline bool same_frame(const hal::CanFrame& a, const hal::CanFrame& b) {
  return a.id == b.id && a.flags == b.flags && a.len == b.len && a.data == b.data;
}

}  // namespace spb::test
