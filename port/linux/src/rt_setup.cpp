#include "spb/port/linux/rt_setup.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace spb::port::linux_ {

namespace {

Status from_errno(int err) noexcept {
  switch (err) {
    case EPERM:
    case EACCES:
      return Error::PermissionDenied;
    case ENOMEM:  // mlockall: over RLIMIT_MEMLOCK without CAP_IPC_LOCK
      return Error::PermissionDenied;
    case EINVAL:
      return Error::InvalidArgument;
    case ENOSYS:
      return Error::NotSupported;
    default:
      return Error::IoError;
  }
}

RtStepResult failed(RtStep step, int err) noexcept { return RtStepResult{step, true, from_errno(err), err}; }

RtStepResult lock_memory() noexcept {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) return failed(RtStep::LockMemory, errno);
  return RtStepResult{RtStep::LockMemory, true, {}, 0};
}

RtStepResult timer_slack() noexcept {
  if (prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL) != 0) return failed(RtStep::TimerSlack, errno);
  return RtStepResult{RtStep::TimerSlack, true, {}, 0};
}

RtStepResult pin_cpu(int cpu) noexcept {
  if (cpu < 0 || cpu >= CPU_SETSIZE) return RtStepResult{RtStep::CpuAffinity, true, Error::InvalidArgument, EINVAL};
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(static_cast<std::size_t>(cpu), &set);
  const int err = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
  if (err != 0) return failed(RtStep::CpuAffinity, err);
  return RtStepResult{RtStep::CpuAffinity, true, {}, 0};
}

RtStepResult sched_fifo(int priority) noexcept {
  if (priority < sched_get_priority_min(SCHED_FIFO) || priority > sched_get_priority_max(SCHED_FIFO)) {
    return RtStepResult{RtStep::SchedFifo, true, Error::InvalidArgument, EINVAL};
  }
  sched_param param{};
  param.sched_priority = priority;
  const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
  if (err != 0) return failed(RtStep::SchedFifo, err);
  return RtStepResult{RtStep::SchedFifo, true, {}, 0};
}

[[gnu::noinline]] void touch_stack(std::size_t bytes) noexcept {
  volatile unsigned char frame[kMaxPrefaultStack];
  const long page = sysconf(_SC_PAGESIZE);
  const std::size_t step = page > 0 ? static_cast<std::size_t>(page) : 4096U;
  for (std::size_t i = 0; i < bytes; i += step) frame[kMaxPrefaultStack - 1 - i] = 0;
  frame[kMaxPrefaultStack - bytes] = 0;
  (void)frame[kMaxPrefaultStack - 1];  // a volatile read: the frame is used, not optimised out
}

}  // namespace

const char* to_string(RtStep step) noexcept {
  switch (step) {
    case RtStep::LockMemory: return "mlockall(MCL_CURRENT|MCL_FUTURE)";
    case RtStep::PrefaultStack: return "stack prefault";
    case RtStep::TimerSlack: return "timer slack 1 ns";
    case RtStep::CpuAffinity: return "CPU affinity";
    case RtStep::SchedFifo: return "SCHED_FIFO priority";
  }
  return "unknown step";
}

int RtReport::failures() const noexcept {
  int n = 0;
  for (const RtStepResult& s : steps) n += s.requested && !s.status.ok() ? 1 : 0;
  return n;
}

Status prefault_stack(std::size_t bytes) noexcept {
  if (bytes > kMaxPrefaultStack) return Error::InvalidArgument;
  if (bytes > 0) touch_stack(bytes);
  return {};
}

RtReport apply_rt_setup(const RtOptions& options) noexcept {
  RtReport report;
  for (std::size_t i = 0; i < report.steps.size(); ++i) report.steps[i].step = static_cast<RtStep>(i);
  if (options.lock_memory) report.steps[0] = lock_memory();
  if (options.prefault_stack > 0) {
    report.steps[1] = RtStepResult{RtStep::PrefaultStack, true, prefault_stack(options.prefault_stack),
                                   options.prefault_stack > kMaxPrefaultStack ? EINVAL : 0};
  }
  if (options.timer_slack_1ns) report.steps[2] = timer_slack();
  if (options.cpu >= 0) report.steps[3] = pin_cpu(options.cpu);
  if (options.fifo_priority != 0) report.steps[4] = sched_fifo(options.fifo_priority);
  return report;
}

int print_rt_failures(const RtReport& report, std::FILE* out, const char* prefix) noexcept {
  int n = 0;
  for (const RtStepResult& s : report.steps) {
    if (!s.requested || s.status.ok()) continue;
    ++n;
    std::fprintf(out, "%s%s failed: %s (%s)%s\n", prefix, to_string(s.step), spb::to_string(s.status.error()),
                 s.os_error != 0 ? std::strerror(s.os_error) : "no OS error",
                 s.status.error() == Error::PermissionDenied
                     ? "; needs root or CAP_SYS_NICE / CAP_IPC_LOCK (or a higher RLIMIT_RTPRIO / RLIMIT_MEMLOCK)"
                     : "");
  }
  return n;
}

}  // namespace spb::port::linux_
