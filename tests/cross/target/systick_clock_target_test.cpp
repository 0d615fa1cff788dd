// The SysTick clock (port/cortex_m) on the emulated core: monotonic, sleeps to the deadline.
#include <chrono>

#include "spb/port/cortex_m/systick_clock.hpp"
#include "target_test.hpp"

namespace {

spb::port::cortex_m::SysTickClock g_clock(25'000'000U, 1000U);

}  // namespace

TEST(SysTickClock, RejectsAPeriodBeyondTheCounter) {
  spb::port::cortex_m::SysTickClock too_slow(25'000'000U, 1U);  // 25e6 ticks > 2^24
  EXPECT_EQ(too_slow.start().error(), spb::Error::InvalidArgument);
}

TEST(SysTickClock, IsMonotonicAndSleepsUntilTheDeadline) {
  ASSERT_TRUE(g_clock.start().ok());
  auto previous = g_clock.now();
  for (int i = 0; i < 100000; ++i) {  // several counter reloads
    const auto t = g_clock.now();
    ASSERT_TRUE(t >= previous) << "step " << i << ": " << t.count() << " < " << previous.count();
    previous = t;
  }
  for (int ms : {1, 2, 5}) {
    const auto start = g_clock.now();
    const auto deadline = start + std::chrono::milliseconds(ms);
    g_clock.sleep_until(deadline);
    const auto woke = g_clock.now();
    EXPECT_GE(woke.count(), deadline.count());
  }
  EXPECT_GE(g_clock.interrupts(), 8U);
}
