#pragma once
// Virtual monotonic clock for deterministic tests and simulation: time moves only when someone
// sleeps or calls advance(). sleep_until() jumps to the deadline (plus an optional injected
// wake-up delay), never waits for real.

#include <cstdint>

#include "spb/hal/clock.hpp"

namespace spb::port::sim {

/// A spb::hal::Clock whose time is a counter. Execution time is injected with advance()
/// (e.g. from inside a task), release jitter with a wake-delay hook. Real-time safe; not
/// thread-safe (one thread drives it).
class VirtualClock final : public hal::Clock {
 public:
  /// Extra time (>= 0; negative counts as 0) added after sleep number `sleep_index` (0-based)
  /// wakes at `deadline`; models a late wake-up.
  using WakeDelay = hal::Nanoseconds (*)(void* user, std::uint64_t sleep_index, hal::Nanoseconds deadline);

  explicit VirtualClock(hal::Nanoseconds start = hal::Nanoseconds(0)) noexcept : now_(start) {}

  /// Moves time forward by d (ignored when d <= 0): models execution time.
  void advance(hal::Nanoseconds d) noexcept {
    if (d.count() > 0) now_ += d;
  }
  /// Installs (or, with nullptr, removes) the wake-delay hook.
  void set_wake_delay(WakeDelay hook, void* user) noexcept {
    wake_delay_ = hook;
    wake_user_ = user;
  }
  /// Number of sleep_until() calls so far.
  [[nodiscard]] std::uint64_t sleeps() const noexcept { return sleeps_; }

 private:
  hal::Nanoseconds do_now() noexcept override { return now_; }

  void do_sleep_until(hal::Nanoseconds deadline) noexcept override {
    if (deadline > now_) now_ = deadline;
    if (wake_delay_ != nullptr) advance(wake_delay_(wake_user_, sleeps_, deadline));
    ++sleeps_;
  }

  hal::Nanoseconds now_;
  WakeDelay wake_delay_ = nullptr;
  void* wake_user_ = nullptr;
  std::uint64_t sleeps_ = 0;
};

}  // namespace spb::port::sim
