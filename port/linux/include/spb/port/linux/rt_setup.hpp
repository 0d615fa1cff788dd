#pragma once
// Real-time setup of the calling thread on Linux: memory locking, stack prefault, timer slack,
// CPU affinity and SCHED_FIFO priority. Each step is optional and reports its own outcome;
// nothing is fatal here: the caller prints the failures once and decides (spb run
// --require-rt makes any failure fatal). Call once, at start-up, before the loop: not
// real-time safe.

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>

#include "spb/result.hpp"

namespace spb::port::linux_ {

/// Largest stack prefault prefault_stack() accepts (bytes).
inline constexpr std::size_t kMaxPrefaultStack = 512 * 1024;

/// What to set up; the defaults change nothing.
struct RtOptions {
  bool lock_memory = false;        ///< mlockall(MCL_CURRENT | MCL_FUTURE)
  std::size_t prefault_stack = 0;  ///< bytes of stack to touch now, <= kMaxPrefaultStack; 0 = none
  bool timer_slack_1ns = false;    ///< prctl(PR_SET_TIMERSLACK, 1): wake-ups not coalesced
  int cpu = -1;                    ///< pin the calling thread to this CPU; -1 = leave as is
  int fifo_priority = 0;           ///< SCHED_FIFO at this priority (1..99); 0 = leave the policy
};

/// The steps, in the order apply_rt_setup() performs them.
enum class RtStep : std::uint8_t { LockMemory, PrefaultStack, TimerSlack, CpuAffinity, SchedFifo };

/// Short name of a step, e.g. "mlockall(MCL_CURRENT|MCL_FUTURE)" (never null).
const char* to_string(RtStep step) noexcept;

/// Outcome of one step.
struct RtStepResult {
  RtStep step = RtStep::LockMemory;
  bool requested = false;  ///< false: not asked for (status is ok)
  Status status{};         ///< PermissionDenied, InvalidArgument, NotSupported or IoError
  int os_error = 0;        ///< errno of the failing call, 0 when none
};

/// Outcome of apply_rt_setup(): one entry per RtStep, in order.
struct RtReport {
  std::array<RtStepResult, 5> steps{};
  /// Number of requested steps that failed.
  [[nodiscard]] int failures() const noexcept;
};

/// Performs the requested steps on the calling thread (memory locking is process-wide) and
/// reports each; a failed step does not stop the others.
RtReport apply_rt_setup(const RtOptions& options) noexcept;

/// Touches `bytes` of stack below the caller so later growth does not page-fault. Errors:
/// InvalidArgument when bytes > kMaxPrefaultStack.
Status prefault_stack(std::size_t bytes) noexcept;

/// Writes one line per failed step to out, each starting with prefix, naming the step, the
/// error and the OS reason, and a hint when it is a missing privilege. Returns the count.
int print_rt_failures(const RtReport& report, std::FILE* out, const char* prefix) noexcept;

}  // namespace spb::port::linux_
