#pragma once
// Monotonic clock interface: the executive's only notion of time.

#include <chrono>

namespace spb::hal {

/// Monotonic time since an arbitrary epoch, in nanoseconds.
using Nanoseconds = std::chrono::nanoseconds;

/// A monotonic clock that can sleep until an absolute time. Implementations: POSIX
/// (port/linux), virtual (port/sim, tests), SysTick (port/cortex_m). Objects are allocated
/// statically by the application and passed by reference; the destructor is protected and
/// non-virtual so no deleting destructor (and no operator delete) is ever emitted.
class Clock {
 public:
  Clock(const Clock&) = delete;
  Clock& operator=(const Clock&) = delete;

  /// Current monotonic time. Real-time safe.
  [[nodiscard]] Nanoseconds now() noexcept { return do_now(); }
  /// Blocks until now() >= deadline; returns at once if the deadline has passed. Real-time safe.
  void sleep_until(Nanoseconds deadline) noexcept { do_sleep_until(deadline); }

 protected:
  Clock() = default;
  ~Clock() = default;

 private:
  virtual Nanoseconds do_now() noexcept = 0;
  virtual void do_sleep_until(Nanoseconds deadline) noexcept = 0;
};

}  // namespace spb::hal
