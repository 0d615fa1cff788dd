#include "spb/port/cortex_m/semihosting.hpp"

#include <cstdint>

namespace spb::port::cortex_m {
namespace {

constexpr std::uint32_t kSysWrite0 = 0x04;
constexpr std::uint32_t kSysExit = 0x18;
constexpr std::uint32_t kSysExitExtended = 0x20;
constexpr std::uint32_t kApplicationExit = 0x20026;

std::uint32_t semihost_call(std::uint32_t op, const void* arg) noexcept {
  register std::uint32_t r0 asm("r0") = op;
  register const void* r1 asm("r1") = arg;
  asm volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

}  // namespace

void semihost_write(const char* text) noexcept { semihost_call(kSysWrite0, text); }

void semihost_exit(int code) noexcept {
  // SYS_EXIT_EXTENDED carries the status; a host without it ignores the call, and plain
  // SYS_EXIT then reports success or failure only.
  const std::uint32_t block[2] = {kApplicationExit, static_cast<std::uint32_t>(code)};
  semihost_call(kSysExitExtended, block);
  semihost_call(kSysExit, code == 0 ? reinterpret_cast<const void*>(kApplicationExit) : nullptr);
  for (;;) {
    asm volatile("wfi");
  }
}

}  // namespace spb::port::cortex_m
