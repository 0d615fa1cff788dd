#include "spb/port/linux/posix_clock.hpp"

#include <cerrno>
#include <ctime>

namespace spb::port::linux_ {

namespace {

constexpr long kNanosPerSecond = 1'000'000'000L;

}  // namespace

hal::Nanoseconds PosixClock::do_now() noexcept {
  timespec ts{};
  // CLOCK_MONOTONIC cannot fail with a valid pointer on Linux.
  (void)clock_gettime(CLOCK_MONOTONIC, &ts);
  return hal::Nanoseconds(static_cast<long long>(ts.tv_sec) * kNanosPerSecond + ts.tv_nsec);
}

void PosixClock::do_sleep_until(hal::Nanoseconds deadline) noexcept {
  const long long ns = deadline.count();
  if (ns <= 0) return;
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / kNanosPerSecond);
  ts.tv_nsec = static_cast<long>(ns % kNanosPerSecond);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace spb::port::linux_
