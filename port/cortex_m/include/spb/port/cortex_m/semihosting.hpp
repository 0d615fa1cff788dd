#pragma once
// Arm semihosting: console output and program exit through the debugger or emulator
// (QEMU: -semihosting; output arrives on QEMU's stderr, the exit code becomes QEMU's).

namespace spb::port::cortex_m {

/// Writes a NUL-terminated string to the host console. Blocking: not real-time safe.
void semihost_write(const char* text) noexcept;

/// Ends the program; `code` becomes the emulator's exit status (0 = success).
[[noreturn]] void semihost_exit(int code) noexcept;

}  // namespace spb::port::cortex_m
