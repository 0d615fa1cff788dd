// Cyclic executive on the virtual clock: exact schedules, divisors, timing statistics, both
// overrun policies, watchdog and stop requests, each checked at the exact cycle.

#include "spb/cyclic_executive.hpp"

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cstdint>
#include <random>
#include <utility>
#include <vector>

#include "alloc_counter.hpp"
#include "spb/port/sim/virtual_clock.hpp"

namespace {

using spb::CycleContext;
using spb::CyclicExecutive;
using spb::ExecutiveConfig;
using spb::OverrunPolicy;
using spb::Schedule;
using spb::StopReason;
using spb::Task;
using spb::port::sim::VirtualClock;
using std::chrono::microseconds;
using std::chrono::milliseconds;
using std::chrono::nanoseconds;

struct Log {
  VirtualClock* clock = nullptr;
  std::vector<std::pair<int, std::uint64_t>> runs;  // (task id, cycle)
  std::vector<nanoseconds> releases;                // release of each cycle task 0 saw
  std::vector<std::uint64_t> stopping_cycles;       // cycles the safe-state hook ran
  std::vector<StopReason> stopping_reasons;
  std::vector<std::uint64_t> stopping_decided;
  int hook_calls_until_done = 1;
  // Injections, keyed by cycle.
  std::uint64_t slow_from = UINT64_MAX;
  std::uint64_t slow_until = UINT64_MAX;
  nanoseconds slow_by{0};
  std::uint64_t kick_until = UINT64_MAX;  // kick on cycles < kick_until
  std::uint64_t request_at = UINT64_MAX;
  StopReason request_reason = StopReason::Request;
};

template <int Id>
void record(Log& log, CycleContext& c) {
  log.runs.emplace_back(Id, c.cycle());
}

void control(Log& log, CycleContext& c) {
  log.runs.emplace_back(0, c.cycle());
  log.releases.push_back(c.release());
  if (c.cycle() >= log.slow_from && c.cycle() < log.slow_until) log.clock->advance(log.slow_by);
  if (c.cycle() < log.kick_until) c.kick_watchdog();
  if (c.cycle() == log.request_at) c.request_stop(log.request_reason);
}

bool hook(Log& log, CycleContext& c) {
  log.stopping_cycles.push_back(c.cycle());
  log.stopping_reasons.push_back(c.stop_reason());
  log.stopping_decided.push_back(c.stop_cycle());
  return static_cast<int>(log.stopping_cycles.size()) >= log.hook_calls_until_done;
}

constexpr std::array<Task<Log>, 3> kTable{{
    {"control", 1, 0, control, false},
    {"bus", 4, 0, record<1>, true},
    {"telemetry", 10, 3, record<2>, true},
}};

using Exec = CyclicExecutive<Log, VirtualClock>;

std::vector<std::uint64_t> cycles_of(const Log& log, int id) {
  std::vector<std::uint64_t> out;
  for (const auto& [task, cycle] : log.runs) {
    if (task == id) out.push_back(cycle);
  }
  return out;
}

std::vector<std::uint64_t> range(std::uint64_t first, std::uint64_t end, std::uint64_t step = 1) {
  std::vector<std::uint64_t> out;
  for (std::uint64_t c = first; c < end; c += step) out.push_back(c);
  return out;
}

// The three-task table on a virtual clock starting at 12345 ns.
class Executive : public ::testing::Test {
 protected:
  static constexpr nanoseconds kStart{12345};

  Executive() { log.clock = &clock; }

  spb::ExecutiveReport run(const ExecutiveConfig& config) {
    EXPECT_TRUE(exec.init(config).ok());
    const auto result = exec.run(log);
    EXPECT_TRUE(result.ok());
    return result.value();
  }
  static ExecutiveConfig limited(std::uint64_t cycles) {
    ExecutiveConfig config;
    config.max_cycles = cycles;
    return config;
  }
  nanoseconds release_of(std::uint64_t cycle) const {
    return kStart + milliseconds(1) * static_cast<std::int64_t>(cycle + 1);
  }

  VirtualClock clock{kStart};
  Log log;
  Exec exec{clock, Schedule<Log>{kTable, hook}};
};

TEST_F(Executive, RunsEachTaskOnItsDivisorAndOffsetInTableOrder) {
  const auto r = run(limited(40));
  EXPECT_EQ(cycles_of(log, 0), range(0, 40));
  // Cycle 40 is the stopping cycle: only run_when_stopping tasks run, after the hook.
  EXPECT_EQ(cycles_of(log, 1), range(0, 41, 4));
  EXPECT_EQ(cycles_of(log, 2), range(3, 40, 10));
  ASSERT_GE(log.runs.size(), 3U);
  EXPECT_EQ(log.runs[0], std::make_pair(0, std::uint64_t{0}));
  EXPECT_EQ(log.runs[1], std::make_pair(1, std::uint64_t{0}));
  EXPECT_EQ(log.runs.back(), std::make_pair(1, std::uint64_t{40}));
  EXPECT_EQ(log.stopping_cycles, std::vector<std::uint64_t>{40});
  EXPECT_EQ(log.stopping_reasons, std::vector<StopReason>{StopReason::Completed});
  EXPECT_EQ(r.reason, StopReason::Completed);
  EXPECT_EQ(r.stop_cycle, 40U);
  EXPECT_EQ(r.last_cycle, 40U);
  EXPECT_EQ(r.cycles_run, 41U);
  EXPECT_EQ(r.overruns, 0U);
  EXPECT_EQ(r.skipped_releases, 0U);
  // Releases are start + (c + 1) * period, exactly.
  for (std::size_t c = 0; c < log.releases.size(); ++c) {
    EXPECT_EQ(log.releases[c], release_of(c));
  }
  EXPECT_EQ(clock.now(), release_of(40));
  EXPECT_EQ(exec.jitter().count(), 41U);
  EXPECT_EQ(exec.jitter().max(), nanoseconds(0));
  EXPECT_EQ(exec.execution().max(), nanoseconds(0));
}

struct RandomTable {
  std::uint32_t divisor[5];
  std::uint32_t offset[5];
  std::uint64_t count[5];
};

RandomTable g_random;

template <int Id>
void count_task(Log&, CycleContext&) {
  ++g_random.count[Id];
}

TEST(CyclicExecutive, RandomTablesRunExactlyTheCyclesTheirDivisorSelects) {
  std::mt19937 rng(20261214);
  for (int trial = 0; trial < 50; ++trial) {
    g_random = RandomTable{};
    std::array<Task<Log>, 5> table{{
        {"a", 1, 0, count_task<0>, false},
        {"b", 1, 0, count_task<1>, false},
        {"c", 1, 0, count_task<2>, false},
        {"d", 1, 0, count_task<3>, false},
        {"e", 1, 0, count_task<4>, false},
    }};
    for (int i = 0; i < 5; ++i) {
      const auto d = std::uniform_int_distribution<std::uint32_t>(1, 37)(rng);
      const auto o = std::uniform_int_distribution<std::uint32_t>(0, d - 1)(rng);
      table[static_cast<std::size_t>(i)].divisor = d;
      table[static_cast<std::size_t>(i)].offset = o;
    }
    const auto n = std::uniform_int_distribution<std::uint64_t>(1, 2000)(rng);
    VirtualClock clock;
    Log log;
    Exec exec(clock, Schedule<Log>{table, hook});
    ExecutiveConfig config;
    config.period = microseconds(std::uniform_int_distribution<int>(50, 5000)(rng));
    config.max_cycles = n;
    ASSERT_TRUE(exec.init(config).ok());
    const auto result = exec.run(log);
    ASSERT_TRUE(result.ok());
    for (std::size_t i = 0; i < 5; ++i) {
      std::uint64_t expected = 0;
      for (std::uint64_t c = 0; c < n; ++c) expected += c % table[i].divisor == table[i].offset ? 1U : 0U;
      EXPECT_EQ(g_random.count[i], expected) << "trial " << trial << " task " << i;
    }
    EXPECT_EQ(result.value().cycles_run, n + 1);
    EXPECT_EQ(clock.now(), config.period * static_cast<std::int64_t>(n + 1));
  }
}

nanoseconds wake_late_7us(void*, std::uint64_t, nanoseconds) { return microseconds(7); }

TEST_F(Executive, MeasuresReleaseJitterAndExecutionTime) {
  clock.set_wake_delay(wake_late_7us, nullptr);
  log.slow_from = 0;
  log.slow_by = microseconds(300);
  const auto r = run(limited(100));
  const auto jitter = exec.jitter().summary();
  EXPECT_EQ(jitter.count, 101U);
  EXPECT_EQ(jitter.min, microseconds(7));
  EXPECT_EQ(jitter.p50, microseconds(7));
  EXPECT_EQ(jitter.max, microseconds(7));
  const auto exec_time = exec.execution().summary();
  // 100 control cycles took 300 us; the stopping cycle (hook only) took 0.
  EXPECT_EQ(exec_time.min, nanoseconds(0));
  EXPECT_EQ(exec_time.p50, microseconds(300));
  EXPECT_EQ(exec_time.p99, microseconds(300));
  EXPECT_EQ(exec_time.max, microseconds(300));
  EXPECT_EQ(r.overruns, 0U);
}

TEST_F(Executive, EndingExactlyAtTheNextReleaseIsNotAnOverrun) {
  log.slow_from = 0;
  log.slow_by = milliseconds(1);
  const auto r = run(limited(20));
  EXPECT_EQ(r.overruns, 0U);
  EXPECT_EQ(cycles_of(log, 0), range(0, 20));
  EXPECT_EQ(exec.jitter().max(), nanoseconds(0));
}

TEST_F(Executive, OverrunSkipsToTheNextReleaseWithoutCatchUpBurst) {
  log.slow_from = 5;
  log.slow_until = 6;
  log.slow_by = microseconds(2500);  // cycle 5 ends 2.5 periods after its release
  const auto r = run(limited(12));
  std::vector<std::uint64_t> expected{0, 1, 2, 3, 4, 5, 8, 9, 10, 11};
  EXPECT_EQ(cycles_of(log, 0), expected);
  // The bus task (every 4th) stays on multiples of 4: the schedule follows the release index.
  EXPECT_EQ(cycles_of(log, 1), (std::vector<std::uint64_t>{0, 4, 8, 12}));
  // Each executed cycle after the overrun started on its own release, not late.
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(log.releases[i], release_of(expected[i]));
  }
  EXPECT_EQ(exec.jitter().max(), nanoseconds(0));
  EXPECT_EQ(exec.execution().max(), microseconds(2500));
  EXPECT_EQ(r.overruns, 1U);
  EXPECT_EQ(r.skipped_releases, 2U);
  EXPECT_EQ(r.max_consecutive_overruns, 1U);
  EXPECT_EQ(r.reason, StopReason::Completed);
  EXPECT_EQ(r.cycles_run, 11U);
}

TEST_F(Executive, SkipPolicyKeepsRunningThroughManyOverruns) {
  log.slow_from = 10;
  log.slow_until = 30;
  log.slow_by = microseconds(1500);
  const auto r = run(limited(50));
  // Cycles 10, 12, ..., 28 each overrun and skip one release; 30 on are on time.
  EXPECT_EQ(r.overruns, 10U);
  EXPECT_EQ(r.skipped_releases, 10U);
  EXPECT_EQ(r.max_consecutive_overruns, 10U);
  EXPECT_EQ(r.reason, StopReason::Completed);
  auto expected = range(0, 10);
  for (std::uint64_t c : range(10, 30, 2)) expected.push_back(c);
  for (std::uint64_t c : range(30, 50)) expected.push_back(c);
  EXPECT_EQ(cycles_of(log, 0), expected);
}

TEST_F(Executive, StopPolicyEntersSafeStateAfterNConsecutiveOverruns) {
  log.slow_from = 10;
  log.slow_by = microseconds(1500);
  log.hook_calls_until_done = 3;
  ExecutiveConfig config;
  config.overrun_policy = OverrunPolicy::StopAfterConsecutive;
  config.max_consecutive_overruns = 3;
  const auto r = run(config);
  // Overruns at 10 (next 12), 12 (next 14), 14: the third; the hook runs from 16.
  EXPECT_EQ(cycles_of(log, 0), (std::vector<std::uint64_t>{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 12, 14}));
  EXPECT_EQ(log.stopping_cycles, (std::vector<std::uint64_t>{16, 17, 18}));
  EXPECT_EQ(log.stopping_reasons, std::vector<StopReason>(3, StopReason::Overrun));
  EXPECT_EQ(log.stopping_decided, std::vector<std::uint64_t>(3, 14));
  EXPECT_EQ(r.reason, StopReason::Overrun);
  EXPECT_EQ(r.stop_cycle, 14U);
  EXPECT_EQ(r.last_cycle, 18U);
  EXPECT_EQ(r.overruns, 3U);
}

TEST(CyclicExecutive, StopPolicyIgnoresOverrunsThatAreNotConsecutive) {
  VirtualClock clock;
  Log log;
  log.clock = &clock;
  ExecutiveConfig config;
  config.overrun_policy = OverrunPolicy::StopAfterConsecutive;
  config.max_consecutive_overruns = 2;
  config.max_cycles = 60;
  // Cycles 0, 3, 6, ... overrun and skip one release each: 0 2 3 5 6 8 ..., never two
  // overruns in a row.
  struct Alternating {
    static void run(Log& l, CycleContext& c) {
      if (c.cycle() % 3 == 0) l.clock->advance(microseconds(1200));
    }
  };
  const std::array<Task<Log>, 1> table{{{"slow", 1, 0, Alternating::run, false}}};
  Exec alternating(clock, Schedule<Log>{table, hook});
  ASSERT_TRUE(alternating.init(config).ok());
  const auto result = alternating.run(log);
  ASSERT_TRUE(result.ok());
  const auto& r = result.value();
  EXPECT_EQ(r.reason, StopReason::Completed);
  EXPECT_EQ(r.max_consecutive_overruns, 1U);
  EXPECT_EQ(r.overruns, 20U);
}

TEST_F(Executive, WatchdogTripsAtTheExactCycle) {
  log.kick_until = 20;  // last kick in cycle 19
  log.hook_calls_until_done = 2;
  ExecutiveConfig config;
  config.watchdog_cycles = 5;
  const auto r = run(config);
  // Cycles 20..24 go unkicked: the fifth (24) trips; the hook runs at 25 and 26.
  EXPECT_EQ(r.reason, StopReason::Watchdog);
  EXPECT_EQ(r.stop_cycle, 24U);
  EXPECT_EQ(cycles_of(log, 0), range(0, 25));
  EXPECT_EQ(log.stopping_cycles, (std::vector<std::uint64_t>{25, 26}));
}

TEST_F(Executive, WatchdogCountsFromTheStartWhenNeverKicked) {
  log.kick_until = 0;
  ExecutiveConfig config;
  config.watchdog_cycles = 3;
  const auto r = run(config);
  EXPECT_EQ(r.stop_cycle, 2U);
  EXPECT_EQ(log.stopping_cycles, std::vector<std::uint64_t>{3});
}

void kick_every_run(Log& log, CycleContext& c) {
  log.runs.emplace_back(0, c.cycle());
  c.kick_watchdog();
}

TEST(CyclicExecutive, WatchdogAllowsATaskAtADivisorWhenTheTimeoutCoversIt) {
  const std::array<Task<Log>, 1> table{{{"control", 2, 1, kick_every_run, false}}};
  for (std::uint32_t timeout : {1U, 2U, 3U}) {
    VirtualClock clock;
    Log log;
    Exec exec(clock, Schedule<Log>{table, hook});
    ExecutiveConfig config;
    config.watchdog_cycles = timeout;
    config.max_cycles = 100;
    ASSERT_TRUE(exec.init(config).ok());
    const auto result = exec.run(log);
    ASSERT_TRUE(result.ok());
    const auto& r = result.value();
    if (timeout == 1) {
      // Cycle 0 has no control run: it trips at once.
      EXPECT_EQ(r.reason, StopReason::Watchdog);
      EXPECT_EQ(r.stop_cycle, 0U);
    } else {
      EXPECT_EQ(r.reason, StopReason::Completed) << timeout;
    }
  }
}

TEST_F(Executive, TaskStopRequestRunsHookFromNextCycleWithKeptTasks) {
  log.request_at = 7;
  log.request_reason = StopReason::NonFiniteCommand;
  log.hook_calls_until_done = 7;
  const auto r = run(ExecutiveConfig{});
  EXPECT_EQ(cycles_of(log, 0), range(0, 8));
  EXPECT_EQ(log.stopping_cycles, range(8, 15));
  EXPECT_EQ(log.stopping_reasons, std::vector<StopReason>(7, StopReason::NonFiniteCommand));
  EXPECT_EQ(cycles_of(log, 1), (std::vector<std::uint64_t>{0, 4, 8, 12}));
  EXPECT_EQ(cycles_of(log, 2), (std::vector<std::uint64_t>{3, 13}));
  EXPECT_EQ(r.reason, StopReason::NonFiniteCommand);
  EXPECT_EQ(r.stop_cycle, 7U);
  EXPECT_EQ(r.last_cycle, 14U);
}

TEST_F(Executive, ExternalRequestIsTakenAtTheNextReleaseAndFirstReasonWins) {
  static Exec* target = nullptr;
  target = &exec;
  struct Signal {
    static nanoseconds fire(void*, std::uint64_t sleep_index, nanoseconds) {
      // The "signal" arrives while sleeping towards release 12.
      if (sleep_index == 12) {
        target->request_stop(StopReason::Request);
        target->request_stop(StopReason::Watchdog);
      }
      return nanoseconds(0);
    }
  };
  clock.set_wake_delay(Signal::fire, nullptr);
  const auto r = run(ExecutiveConfig{});
  EXPECT_EQ(cycles_of(log, 0), range(0, 12));
  EXPECT_EQ(log.stopping_cycles, std::vector<std::uint64_t>{12});
  EXPECT_EQ(r.reason, StopReason::Request);
  EXPECT_EQ(r.stop_cycle, 12U);
}

void noop(Log&, CycleContext&) {}

TEST(CyclicExecutive, InitRejectsBadConfigurationAndRunWithoutInitFails) {
  VirtualClock clock;
  Log log;
  {
    Exec exec(clock, Schedule<Log>{kTable, hook});
    const auto result = exec.run(log);
    ASSERT_FALSE(result.ok());
    EXPECT_EQ(result.error(), spb::Error::InvalidArgument);
  }
  const std::array<Task<Log>, 2> zero_divisor{{{"ok", 1, 0, noop, false}, {"bad", 0, 0, noop, false}}};
  EXPECT_EQ(Exec(clock, Schedule<Log>{zero_divisor, hook}).init(ExecutiveConfig{}),
            spb::Status(spb::Error::InvalidArgument, 1));
  const std::array<Task<Log>, 1> big_offset{{{"bad", 4, 4, noop, false}}};
  EXPECT_EQ(Exec(clock, Schedule<Log>{big_offset, hook}).init(ExecutiveConfig{}),
            spb::Status(spb::Error::InvalidArgument, 0));
  const std::array<Task<Log>, 1> null_run{{{"bad", 1, 0, nullptr, false}}};
  EXPECT_EQ(Exec(clock, Schedule<Log>{null_run, hook}).init(ExecutiveConfig{}),
            spb::Status(spb::Error::InvalidArgument, 0));
  EXPECT_EQ(Exec(clock, Schedule<Log>{kTable, nullptr}).init(ExecutiveConfig{}),
            spb::Status(spb::Error::InvalidArgument));
  EXPECT_EQ(Exec(clock, Schedule<Log>{{}, hook}).init(ExecutiveConfig{}), spb::Status(spb::Error::InvalidArgument));
  ExecutiveConfig bad;
  bad.period = nanoseconds(0);
  EXPECT_FALSE(Exec(clock, Schedule<Log>{kTable, hook}).init(bad).ok());
  bad = ExecutiveConfig{};
  bad.max_consecutive_overruns = 0;
  EXPECT_FALSE(Exec(clock, Schedule<Log>{kTable, hook}).init(bad).ok());
}

struct Quiet {
  VirtualClock* clock = nullptr;
  std::uint64_t runs = 0;
};

void quiet_control(Quiet& q, CycleContext& c) {
  ++q.runs;
  c.kick_watchdog();
  if (c.cycle() % 97 == 0) q.clock->advance(microseconds(1700));
}

bool quiet_hook(Quiet&, CycleContext&) { return true; }

TEST(CyclicExecutive, RunDoesNotTouchTheHeap) {
  VirtualClock clock;
  Quiet quiet;
  quiet.clock = &clock;
  const std::array<Task<Quiet>, 1> table{{{"control", 1, 0, quiet_control, false}}};
  CyclicExecutive<Quiet, VirtualClock> exec(clock, Schedule<Quiet>{table, quiet_hook});
  ExecutiveConfig config;
  config.max_cycles = 20000;
  config.watchdog_cycles = 3;
  ASSERT_TRUE(exec.init(config).ok());
  spb::test::AllocationCounter allocations;
  const auto result = exec.run(quiet);
  EXPECT_EQ(allocations.count(), 0U);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result.value().reason, StopReason::Completed);
  EXPECT_GT(result.value().overruns, 0U);
  EXPECT_EQ(quiet.runs + 1 + result.value().skipped_releases, 20001U);
}

}  // namespace
