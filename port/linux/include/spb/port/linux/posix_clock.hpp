#pragma once
// spb::hal::Clock on Linux: CLOCK_MONOTONIC, sleeping with clock_nanosleep(TIMER_ABSTIME) so
// a periodic loop does not drift and a late wake-up is not added to the next period.

#include "spb/hal/clock.hpp"

namespace spb::port::linux_ {

/// Monotonic clock (CLOCK_MONOTONIC, nanoseconds since boot). sleep_until() resumes after
/// signals (EINTR) until the deadline has passed. Real-time safe; thread-safe.
class PosixClock final : public hal::Clock {
 public:
  PosixClock() noexcept = default;

 private:
  hal::Nanoseconds do_now() noexcept override;
  void do_sleep_until(hal::Nanoseconds deadline) noexcept override;
};

}  // namespace spb::port::linux_
