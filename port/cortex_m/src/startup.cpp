// Reset and fault handling for the Cortex-M images: vector table, FPU enable, .data/.bss
// initialisation, static constructors, main, and the few C/C++ runtime hooks that would
// otherwise pull in newlib's stdio or malloc (assert, pure virtual call, atexit).

#include <cstdint>
#include <cstring>

#include "spb/port/cortex_m/semihosting.hpp"
#include "spb/port/cortex_m/text_line.hpp"

extern "C" {
extern std::uint32_t __stack_top__;
extern std::uint8_t __data_start__[];
extern std::uint8_t __data_end__[];
extern const std::uint8_t __data_load__[];
extern std::uint8_t __bss_start__[];
extern std::uint8_t __bss_end__[];
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();

// The application's main(), under another C++ name: C++ forbids calling main directly.
int spb_application_main() asm("main");
void Reset_Handler();
void SysTick_Handler();
[[noreturn]] void spb_start() noexcept;
[[noreturn]] void spb_fault_handler() noexcept;
[[noreturn]] void spb_report_fault(const std::uint32_t* frame, std::uint32_t exc_return) noexcept;
void* __dso_handle = nullptr;
}

namespace {

using spb::port::cortex_m::semihost_exit;
using spb::port::cortex_m::semihost_write;
using spb::port::cortex_m::TextLine;

constexpr int kFaultExitCode = 70;
constexpr int kAssertExitCode = 71;
constexpr std::uintptr_t kCfsr = 0xE000ED28U;
constexpr std::uintptr_t kHfsr = 0xE000ED2CU;
constexpr std::uintptr_t kIcsr = 0xE000ED04U;

std::uint32_t read_register(std::uintptr_t address) noexcept {
  return *reinterpret_cast<const volatile std::uint32_t*>(address);
}

void add_hex(TextLine& line, std::uint32_t value) noexcept {
  char digits[11] = "0x00000000";
  for (int i = 9; i >= 2; --i) {
    digits[i] = "0123456789abcdef"[value & 0xFU];
    value >>= 4U;
  }
  line.add(digits);
}

using Handler = void (*)();

}  // namespace

// Unused vectors share one handler that reports the fault and ends the program.
extern "C" __attribute__((section(".isr_vector"), used)) const Handler spb_vector_table[] = {
    reinterpret_cast<Handler>(&__stack_top__),
    Reset_Handler,
    spb_fault_handler,  // NMI
    spb_fault_handler,  // HardFault
    spb_fault_handler,  // MemManage
    spb_fault_handler,  // BusFault
    spb_fault_handler,  // UsageFault
    nullptr,
    nullptr,
    nullptr,
    nullptr,
    spb_fault_handler,  // SVCall
    spb_fault_handler,  // DebugMonitor
    nullptr,
    spb_fault_handler,  // PendSV
    SysTick_Handler,
};

// Enables the FPU (CPACR: full access to CP10 and CP11) before any compiled code runs, since
// the compiler may use floating-point registers anywhere, even to copy memory.
extern "C" __attribute__((naked, noreturn)) void Reset_Handler() {
  asm volatile(
      "ldr r0, =0xE000ED88\n"
      "ldr r1, [r0]\n"
      "orr r1, r1, #0xF00000\n"
      "str r1, [r0]\n"
      "dsb\n"
      "isb\n"
      "b spb_start\n");
}

extern "C" void spb_start() noexcept {
  std::memcpy(__data_start__, __data_load__,
              static_cast<std::size_t>(__data_end__ - __data_start__));
  std::memset(__bss_start__, 0, static_cast<std::size_t>(__bss_end__ - __bss_start__));
  for (auto* init = __init_array_start; init != __init_array_end; ++init) {
    (*init)();
  }
  semihost_exit(spb_application_main());
}

// Finds the stacked exception frame (main or process stack, from EXC_RETURN bit 2).
extern "C" __attribute__((naked, noreturn)) void spb_fault_handler() noexcept {
  asm volatile(
      "tst lr, #4\n"
      "ite eq\n"
      "mrseq r0, msp\n"
      "mrsne r0, psp\n"
      "mov r1, lr\n"
      "b spb_report_fault\n");
}

extern "C" void spb_report_fault(const std::uint32_t* frame, std::uint32_t exc_return) noexcept {
  TextLine line;
  line.add("spb: fault, exception ").add(static_cast<std::int64_t>(read_register(kIcsr) & 0x1FFU));
  line.add(" pc ");
  add_hex(line, frame[6]);
  line.add(" lr ");
  add_hex(line, frame[5]);
  line.add(" cfsr ");
  add_hex(line, read_register(kCfsr));
  line.add(" hfsr ");
  add_hex(line, read_register(kHfsr));
  line.add(" exc_return ");
  add_hex(line, exc_return);
  line.add("\n");
  semihost_write(line.c_str());
  semihost_exit(kFaultExitCode);
}

// newlib's assert() prints with fiprintf, which needs malloc; Eigen's assertions end here.
extern "C" [[noreturn]] void __assert_func(const char* file, int line_number, const char* function,
                                           const char* expression) {
  TextLine line;
  line.add("spb: assertion failed: ").add(expression).add(" in ").add(function);
  line.add(" at ").add(file).add(":").add(static_cast<std::int64_t>(line_number)).add("\n");
  semihost_write(line.c_str());
  semihost_exit(kAssertExitCode);
}

// A call through a pure virtual function is a bug; libsupc++'s version drags in terminate.
extern "C" [[noreturn]] void __cxa_pure_virtual() {
  semihost_write("spb: pure virtual call\n");
  semihost_exit(kFaultExitCode);
}

// Firmware never returns from main normally enough to run static destructors: do not keep a
// list of them (newlib's would be a heap or a fixed table).
extern "C" int __cxa_atexit(void (*)(void*), void*, void*) { return 0; }
extern "C" int __aeabi_atexit(void*, void (*)(void*), void*) { return 0; }
