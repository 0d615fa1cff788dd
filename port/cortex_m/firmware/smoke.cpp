// Smallest image: boots, prints, runs SysTick for a few ticks and exercises spb::Result.
#include "spb/port/cortex_m/semihosting.hpp"
#include "spb/port/cortex_m/systick_clock.hpp"
#include "spb/port/cortex_m/text_line.hpp"
#include "spb/result.hpp"

namespace {

using spb::port::cortex_m::SysTickClock;
using spb::port::cortex_m::TextLine;

SysTickClock g_clock(25'000'000U, 1000U);

spb::Result<SPB_SCALAR> checked_sqrt(SPB_SCALAR x) {
  if (!(x >= SPB_SCALAR(0))) {
    return spb::Error::InvalidArgument;
  }
  SPB_SCALAR r = x > SPB_SCALAR(1) ? x : SPB_SCALAR(1);
  for (int i = 0; i < 30; ++i) {
    r = (r + x / r) / SPB_SCALAR(2);
  }
  return r;
}

}  // namespace

int main() {
  spb::port::cortex_m::semihost_write("spb smoke: booted\n");
  if (!g_clock.start().ok()) {
    return 1;
  }
  const auto start = g_clock.now();
  g_clock.sleep_until(start + std::chrono::milliseconds(5));
  const auto elapsed = g_clock.now() - start;
  const auto good = checked_sqrt(SPB_SCALAR(2));
  const auto bad = checked_sqrt(SPB_SCALAR(-1));
  TextLine line;
  line.add("spb smoke: sqrt(2) = ").add_fixed(static_cast<double>(good.value()), 6);
  line.add(", sqrt(-1): ").add(spb::to_string(bad.error()));
  line.add(", slept ").add(static_cast<std::int64_t>(elapsed.count())).add(" ns, ");
  line.add_unsigned(g_clock.interrupts()).add(" ticks\n");
  spb::port::cortex_m::semihost_write(line.c_str());
  const bool ok = good.ok() && !bad.ok() && bad.error() == spb::Error::InvalidArgument &&
                  elapsed >= std::chrono::milliseconds(5) && g_clock.interrupts() >= 5U;
  return ok ? 0 : 1;
}
