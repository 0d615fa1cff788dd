// POSIX clock: monotonic, sleep_until never returns before its deadline (also when signals
// interrupt the sleep), past deadlines return. Behaviour only: no upper bounds on latency.

#include "spb/port/linux/posix_clock.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/time.h>

#include <atomic>
#include <chrono>
#include <ctime>

namespace {

using spb::hal::Nanoseconds;
using spb::port::linux_::PosixClock;
using std::chrono::microseconds;
using std::chrono::milliseconds;

TEST(PosixClock, IsMonotonicAndMatchesClockMonotonic) {
  PosixClock clock;
  spb::hal::Clock& c = clock;
  timespec ts{};
  ASSERT_EQ(clock_gettime(CLOCK_MONOTONIC, &ts), 0);
  const Nanoseconds before(static_cast<long long>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec);
  Nanoseconds last = c.now();
  EXPECT_GE(last, before);
  for (int i = 0; i < 100000; ++i) {
    const Nanoseconds t = c.now();
    ASSERT_GE(t, last);
    last = t;
  }
}

TEST(PosixClock, SleepUntilNeverWakesBeforeTheDeadline) {
  PosixClock clock;
  spb::hal::Clock& c = clock;
  Nanoseconds deadline = c.now();
  for (int i = 0; i < 200; ++i) {
    deadline += microseconds(250 + 37 * (i % 7));
    c.sleep_until(deadline);
    ASSERT_GE(c.now(), deadline) << "iteration " << i;
  }
}

TEST(PosixClock, PastAndNonPositiveDeadlinesReturn) {
  PosixClock clock;
  spb::hal::Clock& c = clock;
  const Nanoseconds start = c.now();
  c.sleep_until(start - milliseconds(5));
  c.sleep_until(Nanoseconds(0));
  c.sleep_until(Nanoseconds(-1));
  EXPECT_GE(c.now(), start);
}

std::atomic<int> g_alarms{0};

void on_alarm(int) { g_alarms.fetch_add(1); }

TEST(PosixClock, SignalsDoNotCutTheSleepShort) {
  struct sigaction action {};
  action.sa_handler = on_alarm;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;  // no SA_RESTART: clock_nanosleep returns EINTR
  struct sigaction previous {};
  ASSERT_EQ(sigaction(SIGALRM, &action, &previous), 0);
  itimerval timer{};
  timer.it_value.tv_usec = 1000;
  timer.it_interval.tv_usec = 1000;
  ASSERT_EQ(setitimer(ITIMER_REAL, &timer, nullptr), 0);
  PosixClock clock;
  spb::hal::Clock& c = clock;
  const Nanoseconds deadline = c.now() + milliseconds(30);
  c.sleep_until(deadline);
  const Nanoseconds woke = c.now();
  itimerval off{};
  ASSERT_EQ(setitimer(ITIMER_REAL, &off, nullptr), 0);
  ASSERT_EQ(sigaction(SIGALRM, &previous, nullptr), 0);
  EXPECT_GE(woke, deadline);
  EXPECT_GT(g_alarms.load(), 0) << "the test did not interrupt the sleep";
}

}  // namespace
