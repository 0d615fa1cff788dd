#pragma once
// CiA 301 heartbeat: a producer that emits its NMT state every period and a consumer that
// watches one remote node. Time is passed in; neither reads a clock.

#include <cstdint>

#include "spb/hal/canopen/nmt.hpp"
#include "spb/hal/canopen/periodic_timer.hpp"
#include "spb/hal/clock.hpp"

namespace spb::hal::canopen {

/// Emits a heartbeat every `period` (0 = off), the first at the first call to due().
/// Real-time safe.
class HeartbeatProducer {
 public:
  constexpr HeartbeatProducer(std::uint8_t node, Nanoseconds period) noexcept : node_(node), timer_(period) {}

  /// True when a heartbeat is due at `now`.
  constexpr bool due(Nanoseconds now) noexcept { return timer_.due(now); }
  /// The heartbeat frame reporting `state`.
  [[nodiscard]] constexpr CanFrame frame(NmtState state) const noexcept { return heartbeat_frame(node_, state); }
  /// Producer period (0 = off).
  [[nodiscard]] constexpr Nanoseconds period() const noexcept { return timer_.period(); }

 private:
  std::uint8_t node_;
  PeriodicTimer timer_;
};

/// Watches the heartbeat of one node. Armed by arm(now) (or by the first heartbeat); expired
/// when no heartbeat arrived for longer than `timeout` (0 = never expires). Real-time safe.
class HeartbeatConsumer {
 public:
  constexpr explicit HeartbeatConsumer(Nanoseconds timeout = Nanoseconds{0}) noexcept : timeout_(timeout) {}

  /// Starts watching at `now` as if a heartbeat had just arrived.
  constexpr void arm(Nanoseconds now) noexcept {
    armed_ = true;
    last_ = now;
  }
  /// Stops watching.
  constexpr void disarm() noexcept { armed_ = false; }
  /// Records a heartbeat received at `now` with `state`; arms the consumer.
  constexpr void received(Nanoseconds now, NmtState state) noexcept {
    arm(now);
    state_ = state;
  }
  /// True when armed and the last heartbeat is older than the timeout at `now`.
  [[nodiscard]] constexpr bool expired(Nanoseconds now) const noexcept {
    return armed_ && timeout_.count() > 0 && now - last_ > timeout_;
  }
  /// Last reported NMT state.
  [[nodiscard]] constexpr NmtState state() const noexcept { return state_; }
  /// True when watching.
  [[nodiscard]] constexpr bool armed() const noexcept { return armed_; }
  /// Sets the timeout (0 = never expires).
  constexpr void set_timeout(Nanoseconds timeout) noexcept { timeout_ = timeout; }

 private:
  Nanoseconds timeout_;
  Nanoseconds last_{0};
  NmtState state_ = NmtState::BootUp;
  bool armed_ = false;
};

}  // namespace spb::hal::canopen
