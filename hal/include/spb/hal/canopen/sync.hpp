#pragma once
// CiA 301 SYNC producer: the master's cyclic trigger (COB-ID 0x080, no counter, length 0).

#include "spb/hal/canopen/periodic_timer.hpp"
#include "spb/hal/canopen/protocol.hpp"

namespace spb::hal::canopen {

/// Schedules SYNC frames every `period` (> 0, checked by the owner's configuration), skipping
/// missed periods so that a late call never produces a burst. Real-time safe.
class SyncProducer {
 public:
  constexpr explicit SyncProducer(Nanoseconds period) noexcept : timer_(period) {}

  /// True when a SYNC is due at `now`.
  constexpr bool due(Nanoseconds now) noexcept { return timer_.due(now); }
  /// Sends the next SYNC at the next call to due() and restarts the schedule there.
  constexpr void restart() noexcept { timer_.restart(); }
  /// The SYNC frame.
  [[nodiscard]] static constexpr CanFrame frame() noexcept { return make_frame(kSyncCobId, 0); }
  /// SYNC period.
  [[nodiscard]] constexpr Nanoseconds period() const noexcept { return timer_.period(); }
  /// Number of periods skipped because due() was called late.
  [[nodiscard]] constexpr unsigned long skipped() const noexcept { return timer_.skipped(); }

 private:
  PeriodicTimer timer_;
};

}  // namespace spb::hal::canopen
