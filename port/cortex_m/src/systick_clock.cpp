#include "spb/port/cortex_m/systick_clock.hpp"

namespace spb::port::cortex_m {
namespace {

struct SysTickRegisters {
  volatile std::uint32_t csr;
  volatile std::uint32_t rvr;
  volatile std::uint32_t cvr;
  volatile std::uint32_t calib;
};

constexpr std::uintptr_t kSysTickBase = 0xE000E010U;
constexpr std::uintptr_t kIcsr = 0xE000ED04U;
constexpr std::uint32_t kCsrEnable = 1U << 0;
constexpr std::uint32_t kCsrTickInt = 1U << 1;
constexpr std::uint32_t kCsrCoreClock = 1U << 2;
constexpr std::uint32_t kIcsrPendSt = 1U << 26;

SysTickRegisters& systick() noexcept {
  return *reinterpret_cast<SysTickRegisters*>(kSysTickBase);
}

volatile std::uint32_t g_interrupts = 0;

}  // namespace

spb::Status SysTickClock::start() noexcept {
  if (reload_ == 0U || reload_ > (1U << 24)) {
    return spb::Error::InvalidArgument;
  }
  auto& st = systick();
  st.csr = 0;
  st.rvr = reload_ - 1U;
  st.cvr = 0;
  g_interrupts = 0;
  last_ticks_ = 0;
  st.csr = kCsrEnable | kCsrTickInt | kCsrCoreClock;
  // The cleared counter reads 0 until it loads the reload value on the next clock; counting
  // from then keeps now() monotonic (that first load raises no interrupt).
  while (st.cvr == 0U) {
  }
  return {};
}

std::uint32_t SysTickClock::interrupts() const noexcept { return g_interrupts; }

std::uint64_t SysTickClock::core_ticks() noexcept {
  auto& st = systick();
  std::uint32_t count = 0;
  std::uint32_t value = 0;
  for (;;) {
    count = g_interrupts;
    value = st.cvr;
    if (count == g_interrupts) {
      break;
    }
  }
  // The counter reloaded but its interrupt has not run yet (interrupts masked): count it.
  const volatile std::uint32_t& icsr = *reinterpret_cast<const volatile std::uint32_t*>(kIcsr);
  if ((icsr & kIcsrPendSt) != 0U && value > reload_ / 2U) {
    ++count;
  }
  std::uint64_t ticks = static_cast<std::uint64_t>(count) * reload_ + (reload_ - 1U - value);
  // The interrupt can also become pending a few cycles after the reload is visible in the
  // counter (QEMU raises it at the end of a translation block): then the time seems to step
  // back by one period, which is the one not yet counted.
  if (ticks < last_ticks_) {
    ticks += reload_;
  }
  last_ticks_ = ticks;
  return ticks;
}

spb::hal::Nanoseconds SysTickClock::do_now() noexcept {
  const std::uint64_t ticks = core_ticks();
  const std::uint64_t seconds = ticks / core_hz_;
  const std::uint64_t rest = ticks % core_hz_;
  return spb::hal::Nanoseconds(static_cast<std::int64_t>(seconds * 1000000000ULL +
                                                         rest * 1000000000ULL / core_hz_));
}

void SysTickClock::do_sleep_until(spb::hal::Nanoseconds deadline) noexcept {
  // Interrupts masked between the check and WFI so a tick in between cannot be slept through;
  // a pending interrupt still wakes WFI, and runs once they are unmasked.
  for (;;) {
    asm volatile("cpsid i" ::: "memory");
    if (do_now() >= deadline) {
      asm volatile("cpsie i" ::: "memory");
      return;
    }
    asm volatile("wfi" ::: "memory");
    asm volatile("cpsie i" ::: "memory");
  }
}

}  // namespace spb::port::cortex_m

extern "C" void SysTick_Handler() noexcept {
  spb::port::cortex_m::g_interrupts = spb::port::cortex_m::g_interrupts + 1U;
}
