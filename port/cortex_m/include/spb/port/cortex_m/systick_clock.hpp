#pragma once
// spb::hal::Clock on the Cortex-M SysTick timer: a tick interrupt every period, sub-tick
// resolution from the down-counter, sleep with WFI between interrupts.

#include <cstdint>

#include "spb/hal/clock.hpp"
#include "spb/result.hpp"

namespace spb::port::cortex_m {

/// Monotonic clock from SysTick counting the core clock. One instance per image (it owns the
/// SysTick_Handler), allocated statically by the application.
class SysTickClock final : public spb::hal::Clock {
 public:
  /// core_hz: core clock (Hz; the mps2 boards run at 25 MHz); tick_hz: interrupt rate (Hz).
  /// Call start() to run. Ticks per interrupt must be in 1..2^24.
  constexpr SysTickClock(std::uint32_t core_hz, std::uint32_t tick_hz) noexcept
      : core_hz_(core_hz), reload_(core_hz / tick_hz) {}
  ~SysTickClock() = default;

  /// Programs and enables SysTick and its interrupt. Errors: InvalidArgument when the
  /// period does not fit the 24-bit counter.
  spb::Status start() noexcept;
  /// Core-clock cycles since start(), as counted by SysTick (under QEMU -icount: virtual
  /// time, i.e. instructions times 2^shift ns). Monotonic. Call from one context only (not
  /// from an interrupt handler as well). Real-time safe.
  [[nodiscard]] std::uint64_t core_ticks() noexcept;
  /// Number of SysTick interrupts since start(). Real-time safe.
  [[nodiscard]] std::uint32_t interrupts() const noexcept;
  /// Core clock frequency (Hz).
  [[nodiscard]] std::uint32_t core_hz() const noexcept { return core_hz_; }
  /// Core-clock cycles per SysTick interrupt.
  [[nodiscard]] std::uint32_t ticks_per_interrupt() const noexcept { return reload_; }

 private:
  spb::hal::Nanoseconds do_now() noexcept override;
  void do_sleep_until(spb::hal::Nanoseconds deadline) noexcept override;

  std::uint32_t core_hz_;
  std::uint32_t reload_;
  std::uint64_t last_ticks_ = 0;
};

}  // namespace spb::port::cortex_m
