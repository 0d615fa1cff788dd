#pragma once
// Time-triggered cyclic executive: a fixed base period (1 ms by default) and a static table of
// tasks, each run on the cycles where cycle % divisor == offset. The cycle number is the
// release index: release(c) = start + c * period, so a skipped release still advances it and
// the rates stay locked to time.
//
// Per executed cycle: release jitter (start - release) and execution time (end - start) go to
// fixed-size histograms. An overrun is a cycle that ends after the next release; the
// executive never runs a burst to catch up, it skips to the first release after the end and
// counts the skipped releases. Policy StopAfterConsecutive enters the safe state after N
// consecutive overruns. A software watchdog trips when no task kicked it for
// watchdog_cycles cycles.
//
// Stopping: a stop (task request, external request, overrun policy, watchdog) is decided
// during cycle c; from cycle c+1 on the table's safe_state hook runs every cycle, followed by
// the tasks marked run_when_stopping (bus exchange, telemetry), until the hook returns true;
// run() then returns. The clock is injected (any type with now() and sleep_until(ns), e.g.
// spb::hal::Clock), so the core itself never reads a time source.

#include <atomic>
#include <chrono>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <span>

#include "spb/latency_stats.hpp"
#include "spb/result.hpp"
#include "spb/stop_reason.hpp"

namespace spb {

/// A clock the executive can run on: monotonic now() and absolute sleep_until().
template <class C>
concept ExecutiveClock = requires(C& c, std::chrono::nanoseconds t) {
  { c.now() } -> std::convertible_to<std::chrono::nanoseconds>;
  c.sleep_until(t);
};

/// What to do when a cycle ends after the next release.
enum class OverrunPolicy : std::uint8_t {
  SkipAndCount,          ///< skip to the next release after the end; count; keep running
  StopAfterConsecutive,  ///< as SkipAndCount, and stop (Overrun) after N in a row
};

/// Executive parameters; validated by CyclicExecutive::init().
struct ExecutiveConfig {
  std::chrono::nanoseconds period = std::chrono::milliseconds(1);  ///< base period, > 0
  OverrunPolicy overrun_policy = OverrunPolicy::SkipAndCount;
  std::uint32_t max_consecutive_overruns = 3;  ///< N for StopAfterConsecutive, >= 1
  std::uint32_t watchdog_cycles = 0;           ///< trip after this many cycles without a kick; 0 = off
  std::uint64_t max_cycles = 0;  ///< cycle max_cycles is the first stopping one (Completed); 0 = no limit
};

template <class Context, class Clock, std::size_t Bins>
class CyclicExecutive;

/// The view of the current cycle a task gets: timing, and the executive's two inputs.
class CycleContext {
 public:
  /// Release index of this cycle (0 for the first release).
  [[nodiscard]] std::uint64_t cycle() const noexcept { return cycle_; }
  /// Planned release time of this cycle on the executive's clock.
  [[nodiscard]] std::chrono::nanoseconds release() const noexcept { return release_; }
  /// Actual start of this cycle (after wake-up).
  [[nodiscard]] std::chrono::nanoseconds start() const noexcept { return start_; }
  /// Base period.
  [[nodiscard]] std::chrono::nanoseconds period() const noexcept { return period_; }
  /// Why the executive is stopping (None while running normally).
  [[nodiscard]] StopReason stop_reason() const noexcept { return stop_reason_; }
  /// Cycle during which the stop was decided (meaningful when stop_reason() != None).
  [[nodiscard]] std::uint64_t stop_cycle() const noexcept { return stop_cycle_; }
  /// Feeds the software watchdog for this cycle. Real-time safe.
  void kick_watchdog() noexcept { kicked_ = true; }
  /// Asks for the safe state from the next cycle on; the first reason wins. Real-time safe.
  void request_stop(StopReason reason) noexcept {
    if (requested_ == StopReason::None) requested_ = reason;
  }

 private:
  template <class, class, std::size_t>
  friend class CyclicExecutive;

  std::uint64_t cycle_ = 0;
  std::chrono::nanoseconds release_{0};
  std::chrono::nanoseconds start_{0};
  std::chrono::nanoseconds period_{0};
  StopReason stop_reason_ = StopReason::None;
  std::uint64_t stop_cycle_ = 0;
  bool kicked_ = false;
  StopReason requested_ = StopReason::None;
};

/// One entry of the static task table.
template <class Context>
struct Task {
  const char* name;                             ///< for reports; not null
  std::uint32_t divisor;                        ///< runs every divisor-th cycle, >= 1
  std::uint32_t offset;                         ///< on cycles with cycle % divisor == offset (< divisor)
  void (*run)(Context&, CycleContext&);         ///< the work; real-time safe; not null
  bool run_when_stopping;                       ///< also run (after safe_state) while stopping
};

/// The static schedule: tasks in execution order and the safe-state hook.
template <class Context>
struct Schedule {
  std::span<const Task<Context>> tasks;
  /// Runs every cycle once stopping; returns true when the drives are disabled. Not null.
  bool (*safe_state)(Context&, CycleContext&);
};

/// How a run ended and what it counted.
struct ExecutiveReport {
  StopReason reason = StopReason::None;  ///< why it stopped
  /// Cycle during which the stop was decided: for a task request, the overrun policy or the
  /// watchdog, the cycle before the first stopping one; for request_stop() and max_cycles,
  /// the first stopping cycle itself (decided at its release).
  std::uint64_t stop_cycle = 0;
  std::uint64_t last_cycle = 0;          ///< release index of the final cycle
  std::uint64_t cycles_run = 0;          ///< cycles executed (releases minus skipped)
  std::uint64_t overruns = 0;            ///< cycles that ended after the next release
  std::uint64_t skipped_releases = 0;    ///< releases never executed because of overruns
  std::uint32_t max_consecutive_overruns = 0;
};

/// The executive for a user Context over a Clock (see ExecutiveClock). Bins: histogram size,
/// 1 us per bin by default (so 2048 bins cover 2 ms; the maximum is always exact).
template <class Context, class Clock, std::size_t Bins = 2048>
class CyclicExecutive {
  static_assert(std::atomic<std::uint8_t>::is_always_lock_free, "request_stop must be signal-safe");

 public:
  using Histogram = LatencyHistogram<Bins>;

  /// Binds the clock and the schedule (both must outlive the executive).
  CyclicExecutive(Clock& clock, Schedule<Context> schedule) noexcept : clock_(clock), schedule_(schedule) {}

  /// Validates config and the schedule. Errors: InvalidArgument (index = offending task, or -1
  /// for the config or a null safe_state): period <= 0, max_consecutive_overruns 0, empty
  /// table, divisor 0, offset >= divisor, null run or name.
  Status init(const ExecutiveConfig& config) noexcept {
    static_assert(ExecutiveClock<Clock>, "Clock needs now() and sleep_until(nanoseconds)");
    if (config.period.count() <= 0 || config.max_consecutive_overruns == 0 || schedule_.safe_state == nullptr ||
        schedule_.tasks.empty()) {
      return Error::InvalidArgument;
    }
    for (std::size_t i = 0; i < schedule_.tasks.size(); ++i) {
      const Task<Context>& t = schedule_.tasks[i];
      if (t.divisor == 0 || t.offset >= t.divisor || t.run == nullptr || t.name == nullptr) {
        return Status(Error::InvalidArgument, static_cast<std::int32_t>(i));
      }
    }
    config_ = config;
    initialised_ = true;
    return {};
  }

  /// Asks for the safe state at the next release (whose cycle becomes stop_cycle). Async-
  /// signal-safe and thread-safe (one lock-free atomic); the first reason wins.
  void request_stop(StopReason reason) noexcept {
    std::uint8_t none = static_cast<std::uint8_t>(StopReason::None);
    external_.compare_exchange_strong(none, static_cast<std::uint8_t>(reason), std::memory_order_relaxed);
  }

  /// Runs until the safe_state hook reports the drives disabled; the first release is one
  /// period after the call. Errors: InvalidArgument when init() did not succeed. Real-time
  /// safe (no heap, no I/O besides the clock).
  Result<ExecutiveReport> run(Context& context) noexcept {
    if (!initialised_) return Error::InvalidArgument;
    report_ = ExecutiveReport{};
    jitter_.clear();
    execution_.clear();
    const std::chrono::nanoseconds period = config_.period;
    const std::chrono::nanoseconds origin = clock_.now() + period;
    std::uint64_t cycle = 0;
    std::uint64_t last_kick = 0;
    std::uint32_t consecutive = 0;
    StopReason stopping = StopReason::None;
    std::uint64_t stop_cycle = 0;
    for (;;) {
      const std::chrono::nanoseconds release = origin + period * static_cast<std::int64_t>(cycle);
      clock_.sleep_until(release);
      CycleContext ctx;
      ctx.start_ = clock_.now();
      ctx.cycle_ = cycle;
      ctx.release_ = release;
      ctx.period_ = period;
      if (stopping == StopReason::None) {
        const auto external = static_cast<StopReason>(external_.load(std::memory_order_relaxed));
        if (external != StopReason::None) {
          stopping = external;
          stop_cycle = cycle;
        } else if (config_.max_cycles != 0 && cycle >= config_.max_cycles) {
          stopping = StopReason::Completed;
          stop_cycle = cycle;
        }
      }
      ctx.stop_reason_ = stopping;
      ctx.stop_cycle_ = stop_cycle;
      bool finished = false;
      if (stopping == StopReason::None) {
        for (const Task<Context>& t : schedule_.tasks) {
          if (cycle % t.divisor == t.offset) t.run(context, ctx);
        }
        if (ctx.kicked_) last_kick = cycle + 1;
        if (ctx.requested_ != StopReason::None) {
          stopping = ctx.requested_;
          stop_cycle = cycle;
        } else if (config_.watchdog_cycles != 0 && cycle + 1 - last_kick >= config_.watchdog_cycles) {
          stopping = StopReason::Watchdog;
          stop_cycle = cycle;
        }
      } else {
        finished = schedule_.safe_state(context, ctx);
        for (const Task<Context>& t : schedule_.tasks) {
          if (t.run_when_stopping && cycle % t.divisor == t.offset) t.run(context, ctx);
        }
      }
      const std::chrono::nanoseconds end = clock_.now();
      jitter_.record(ctx.start_ - release);
      execution_.record(end - ctx.start_);
      ++report_.cycles_run;
      report_.last_cycle = cycle;
      std::uint64_t next = cycle + 1;
      if (end > release + period) {
        ++report_.overruns;
        ++consecutive;
        if (consecutive > report_.max_consecutive_overruns) report_.max_consecutive_overruns = consecutive;
        const auto late = static_cast<std::uint64_t>((end - origin).count() / period.count());
        next = late + 1;
        report_.skipped_releases += next - (cycle + 1);
        if (config_.overrun_policy == OverrunPolicy::StopAfterConsecutive &&
            consecutive >= config_.max_consecutive_overruns && stopping == StopReason::None) {
          stopping = StopReason::Overrun;
          stop_cycle = cycle;
        }
      } else {
        consecutive = 0;
      }
      if (finished) break;
      cycle = next;
    }
    report_.reason = stopping;
    report_.stop_cycle = stop_cycle;
    return report_;
  }

  /// Release jitter of executed cycles (start - release).
  [[nodiscard]] const Histogram& jitter() const noexcept { return jitter_; }
  /// Execution time of executed cycles (end - start).
  [[nodiscard]] const Histogram& execution() const noexcept { return execution_; }
  /// Counters of the current or last run (updated every cycle; read from the RT thread only).
  [[nodiscard]] const ExecutiveReport& report() const noexcept { return report_; }
  [[nodiscard]] const ExecutiveConfig& config() const noexcept { return config_; }

 private:
  Clock& clock_;
  Schedule<Context> schedule_;
  ExecutiveConfig config_{};
  bool initialised_ = false;
  std::atomic<std::uint8_t> external_{0};
  ExecutiveReport report_{};
  Histogram jitter_{};
  Histogram execution_{};
};

}  // namespace spb
