#pragma once
// A periodic schedule driven by passed-in time, shared by the SYNC and heartbeat producers.

#include "spb/hal/clock.hpp"

namespace spb::hal::canopen {

/// Fires every `period` starting at the first call to due(); a late call fires once and
/// skips the missed periods (no burst). Period <= 0 never fires. Real-time safe.
class PeriodicTimer {
 public:
  constexpr explicit PeriodicTimer(Nanoseconds period) noexcept : period_(period) {}

  /// True when the timer fires at `now`.
  constexpr bool due(Nanoseconds now) noexcept {
    if (period_.count() <= 0) return false;
    if (!started_) {
      started_ = true;
      next_ = now + period_;
      return true;
    }
    if (now < next_) return false;
    next_ += period_;
    if (next_ <= now) {
      skipped_ += static_cast<unsigned long>((now - next_) / period_) + 1U;
      next_ = now + period_;
    }
    return true;
  }
  /// Fires at the next call to due() and restarts the schedule from there.
  constexpr void restart() noexcept { started_ = false; }
  /// The period (<= 0 = off).
  [[nodiscard]] constexpr Nanoseconds period() const noexcept { return period_; }
  /// Periods skipped because due() was called late.
  [[nodiscard]] constexpr unsigned long skipped() const noexcept { return skipped_; }

 private:
  Nanoseconds period_;
  Nanoseconds next_{0};
  unsigned long skipped_ = 0;
  bool started_ = false;
};

}  // namespace spb::hal::canopen
