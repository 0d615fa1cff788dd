// Safe stop: configuration, the ramp's shape (bounded deceleration, common stop cycle, kept
// direction), supervision (stale data, drive fault, non-finite output), and the whole stop
// path through the executive on the virtual clock, each transition at its exact cycle.

#include "spb/safe_stop.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "spb/cyclic_executive.hpp"
#include "spb/hal/joint_drives.hpp"
#include "spb/port/sim/virtual_clock.hpp"

namespace {

using spb::SafeStopState;
using spb::StopReason;
using std::chrono::milliseconds;
using std::chrono::nanoseconds;

template <class Scalar>
using Stop7 = spb::SafeStop<7, Scalar>;

template <class Scalar>
typename Stop7<Scalar>::Config config_of(Scalar decel, Scalar period, std::uint32_t stale) {
  typename Stop7<Scalar>::Config c;
  c.max_deceleration = decel;
  c.period = period;
  c.stale_limit = stale;
  return c;
}

TEST(SafeStop, ConfigureRejectsNonPositiveOrNonFiniteParameters) {
  Stop7<double> stop;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const auto& bad : {config_of(0.0, 1e-3, 5U), config_of(-1.0, 1e-3, 5U), config_of(nan, 1e-3, 5U),
                          config_of(inf, 1e-3, 5U), config_of(2.0, 0.0, 5U), config_of(2.0, nan, 5U),
                          config_of(2.0, 1e-3, 0U)}) {
    EXPECT_EQ(stop.configure(bad), spb::Status(spb::Error::InvalidArgument));
  }
  EXPECT_EQ(stop.config().max_deceleration, 2.0);
  EXPECT_TRUE(stop.configure(config_of(3.0, 1e-3, 2U)).ok());
  EXPECT_EQ(stop.config().max_deceleration, 3.0);
}

template <class Scalar>
void check_random_ramps(Scalar tolerance) {
  std::mt19937 rng(777);
  std::uniform_real_distribution<double> speed(-2.0, 2.0);
  std::uniform_real_distribution<double> decel(0.5, 20.0);
  for (int trial = 0; trial < 200; ++trial) {
    Stop7<Scalar> stop;
    const auto a = static_cast<Scalar>(decel(rng));
    const Scalar dt = Scalar(0.001);
    ASSERT_TRUE(stop.configure(config_of(a, dt, 5U)).ok());
    typename Stop7<Scalar>::Vector v0;
    for (int i = 0; i < 7; ++i) v0[i] = static_cast<Scalar>(speed(rng));
    ASSERT_TRUE(stop.check_command(3, v0));
    stop.trigger(StopReason::Request, 4);
    ASSERT_EQ(stop.state(), SafeStopState::Ramping);
    const Scalar peak0 = v0.cwiseAbs().maxCoeff();
    const double steps_exact = static_cast<double>(peak0) / static_cast<double>(a * dt);
    const auto expected_steps = static_cast<int>(std::ceil(steps_exact));
    auto previous = v0;
    int steps = 0;
    for (;;) {
      const auto action = stop.step();
      ASSERT_TRUE(action.command.allFinite());
      ASSERT_FALSE(action.disable) << "disabled before the command reached zero, trial " << trial;
      ++steps;
      for (int i = 0; i < 7; ++i) {
        // Bounded deceleration, no sign change, no speed-up.
        EXPECT_LE(std::abs(action.command[i] - previous[i]), a * dt * (Scalar(1) + tolerance));
        EXPECT_LE(std::abs(action.command[i]), std::abs(previous[i]) * (Scalar(1) + tolerance));
        EXPECT_GE(action.command[i] * v0[i], Scalar(0));
      }
      // Same direction as v0: command = s * v0.
      const Scalar s = action.command.dot(v0) / v0.squaredNorm();
      EXPECT_LE((action.command - s * v0).norm(), tolerance * v0.norm());
      previous = action.command;
      if (action.command.isZero(Scalar(0))) break;
      ASSERT_LT(steps, expected_steps + 2) << "ramp does not end, trial " << trial;
    }
    if (std::abs(steps_exact - std::round(steps_exact)) > 1e-3) {
      EXPECT_EQ(steps, expected_steps) << "trial " << trial;
    }
    const auto last = stop.step();
    EXPECT_TRUE(last.disable);
    EXPECT_TRUE(last.command.isZero(Scalar(0)));
    EXPECT_EQ(stop.state(), SafeStopState::Stopped);
    EXPECT_TRUE(stop.step().disable);
    EXPECT_EQ(stop.reason(), StopReason::Request);
    EXPECT_EQ(stop.stop_cycle(), 4U);
  }
}

TEST(SafeStop, RampIsBoundedMonotoneCoordinatedAndEndsOnTheComputedCycleDouble) {
  check_random_ramps<double>(1e-9);
}

TEST(SafeStop, RampIsBoundedMonotoneCoordinatedAndEndsOnTheComputedCycleFloat) {
  check_random_ramps<float>(1e-4F);
}

TEST(SafeStop, RampFromRestSendsOneZeroCommandThenDisables) {
  Stop7<double> stop;
  ASSERT_TRUE(stop.configure(config_of(2.0, 1e-3, 5U)).ok());
  stop.trigger(StopReason::Completed, 0);
  const auto first = stop.step();
  EXPECT_FALSE(first.disable);
  EXPECT_TRUE(first.command.isZero(0.0));
  EXPECT_TRUE(stop.step().disable);
}

TEST(SafeStop, ArmedStepDoesNothing) {
  Stop7<double> stop;
  const auto action = stop.step();
  EXPECT_FALSE(action.disable);
  EXPECT_TRUE(action.command.isZero(0.0));
  EXPECT_EQ(stop.state(), SafeStopState::Armed);
  stop.trigger(StopReason::None, 5);
  EXPECT_EQ(stop.state(), SafeStopState::Armed);
}

TEST(SafeStop, StaleMeasurementTripsAfterExactlyKCyclesWithoutAFreshStamp) {
  Stop7<double> stop;
  ASSERT_TRUE(stop.configure(config_of(2.0, 1e-3, 5U)).ok());
  std::uint64_t cycle = 0;
  for (; cycle < 10; ++cycle) {
    ASSERT_TRUE(stop.check_measurement(cycle, true, milliseconds(cycle)));
  }
  // Four stale cycles (same stamp, invalid, older stamp), then a fresh one resets the count.
  EXPECT_TRUE(stop.check_measurement(cycle++, true, milliseconds(9)));
  EXPECT_TRUE(stop.check_measurement(cycle++, false, milliseconds(20)));
  EXPECT_TRUE(stop.check_measurement(cycle++, true, milliseconds(3)));
  EXPECT_TRUE(stop.check_measurement(cycle++, true, milliseconds(9)));
  EXPECT_EQ(stop.stale_cycles(), 4U);
  EXPECT_TRUE(stop.check_measurement(cycle++, true, milliseconds(14)));
  EXPECT_EQ(stop.stale_cycles(), 0U);
  // Cycles 15..19 stale: the fifth (19) trips.
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(stop.check_measurement(cycle++, true, milliseconds(14)));
  EXPECT_FALSE(stop.check_measurement(cycle, true, milliseconds(14)));
  EXPECT_EQ(cycle, 19U);
  EXPECT_EQ(stop.reason(), StopReason::StaleMeasurement);
  EXPECT_EQ(stop.stop_cycle(), 19U);
}

TEST(SafeStop, NoMeasurementAtAllIsStaleFromTheStart) {
  Stop7<double> stop;
  ASSERT_TRUE(stop.configure(config_of(2.0, 1e-3, 3U)).ok());
  EXPECT_TRUE(stop.check_measurement(0, false, nanoseconds(0)));
  EXPECT_TRUE(stop.check_measurement(1, false, nanoseconds(0)));
  EXPECT_FALSE(stop.check_measurement(2, false, nanoseconds(0)));
  EXPECT_EQ(stop.stop_cycle(), 2U);
}

TEST(SafeStop, DriveFaultDisablesAtOnceAndFirstReasonWins) {
  Stop7<double> stop;
  ASSERT_TRUE(stop.configure(config_of(2.0, 1e-3, 5U)).ok());
  ASSERT_TRUE(stop.check_command(0, Stop7<double>::Vector::Constant(1.0)));
  EXPECT_TRUE(stop.check_drives(0, false));
  EXPECT_FALSE(stop.check_drives(1, true));
  stop.trigger(StopReason::Watchdog, 2);
  EXPECT_FALSE(stop.check_command(2, Stop7<double>::Vector::Constant(1.0)));
  EXPECT_EQ(stop.reason(), StopReason::DriveFault);
  EXPECT_EQ(stop.stop_cycle(), 1U);
  const auto action = stop.step();
  EXPECT_TRUE(action.disable);
  EXPECT_TRUE(action.command.isZero(0.0));
}

TEST(SafeStop, NonFiniteCommandIsRefusedAndTheRampStartsFromTheLastFiniteOne) {
  Stop7<double> stop;
  ASSERT_TRUE(stop.configure(config_of(1.0, 1e-3, 5U)).ok());
  Stop7<double>::Vector good = Stop7<double>::Vector::Zero();
  good[2] = 0.0105;
  ASSERT_TRUE(stop.check_command(0, good));
  Stop7<double>::Vector bad = good;
  bad[5] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(stop.check_command(1, bad));
  EXPECT_EQ(stop.reason(), StopReason::NonFiniteCommand);
  EXPECT_EQ(stop.stop_cycle(), 1U);
  EXPECT_EQ(stop.last_command(), good);
  EXPECT_NEAR(stop.step().command[2], 0.0095, 1e-15);
  stop.abort_ramp();
  EXPECT_TRUE(stop.step().disable);
}

// The whole path: executive + supervision + ramp + fake drives on the virtual clock.
class FakeDrives final : public spb::hal::JointDrives<7, double> {
 public:
  std::uint64_t freeze_stamp_from = UINT64_MAX;  // updates after this keep the old stamp
  std::uint64_t fault_from = UINT64_MAX;         // status() reports Fault from this update on
  std::uint64_t updates = 0;
  std::vector<Vector> commands;
  std::int64_t disabled_after_commands = -1;

 private:
  spb::Status do_update(spb::hal::Nanoseconds now) noexcept override {
    if (updates < freeze_stamp_from) measurement_.stamp = now;
    measurement_.valid = true;
    ++updates;
    return {};
  }
  spb::Status do_enable() noexcept override { return {}; }
  void do_disable() noexcept override { disabled_after_commands = static_cast<std::int64_t>(commands.size()); }
  Measurement do_read() const noexcept override { return measurement_; }
  spb::Status do_command_velocity(const Vector& v) noexcept override {
    commands.push_back(v);
    return {};
  }
  spb::hal::DriveStatus do_status() const noexcept override {
    spb::hal::DriveStatus s;
    s.state = updates > fault_from ? spb::hal::DriveState::Fault : spb::hal::DriveState::Enabled;
    return s;
  }

  Measurement measurement_;
};

struct Rig {
  FakeDrives drives;
  spb::SafeStop<7, double> stop;
  Stop7<double>::Vector output = Stop7<double>::Vector::Constant(0.0095);
  std::uint64_t nan_at = UINT64_MAX;
  std::vector<std::uint64_t> ramp_cycles;
  std::uint64_t disable_cycle = 0;
};

void control(Rig& rig, spb::CycleContext& c) {
  (void)rig.drives.update(c.start());
  const auto m = rig.drives.read();
  bool ok = rig.stop.check_measurement(c.cycle(), m.valid, m.stamp);
  ok = ok && rig.stop.check_drives(c.cycle(), rig.drives.status().state == spb::hal::DriveState::Fault);
  auto command = rig.output;
  if (c.cycle() == rig.nan_at) command[0] = std::numeric_limits<double>::infinity();
  ok = ok && rig.stop.check_command(c.cycle(), command);
  if (ok) {
    (void)rig.drives.command_velocity(command);
    c.kick_watchdog();
  } else {
    c.request_stop(rig.stop.reason());
  }
}

bool safe_state(Rig& rig, spb::CycleContext& c) {
  rig.stop.trigger(c.stop_reason(), c.stop_cycle());
  const auto action = rig.stop.step();
  if (action.disable) {
    rig.drives.disable();
    rig.disable_cycle = c.cycle();
    return true;
  }
  rig.ramp_cycles.push_back(c.cycle());
  (void)rig.drives.command_velocity(action.command);
  return false;
}

constexpr std::array<spb::Task<Rig>, 1> kRigTable{{{"control", 1, 0, control, false}}};

struct Outcome {
  spb::ExecutiveReport report;
  StopReason stop_reason;
  std::uint64_t stop_cycle;
};

Outcome run_rig(Rig& rig, std::uint32_t watchdog_cycles = 10) {
  spb::port::sim::VirtualClock clock;
  spb::CyclicExecutive<Rig, spb::port::sim::VirtualClock> exec(clock, spb::Schedule<Rig>{kRigTable, safe_state});
  spb::ExecutiveConfig config;
  config.watchdog_cycles = watchdog_cycles;
  config.max_cycles = 1000;
  EXPECT_TRUE(rig.stop.configure(config_of(1.0, 1e-3, 5U)).ok());
  EXPECT_TRUE(exec.init(config).ok());
  const auto result = exec.run(rig);
  EXPECT_TRUE(result.ok());
  return {result.value(), rig.stop.reason(), rig.stop.stop_cycle()};
}

std::vector<std::uint64_t> span_of(std::uint64_t first, std::uint64_t end) {
  std::vector<std::uint64_t> out;
  for (std::uint64_t c = first; c < end; ++c) out.push_back(c);
  return out;
}

TEST(SafeStopPath, StaleMeasurementRampsTenCyclesThenDisables) {
  Rig rig;
  rig.drives.freeze_stamp_from = 50;  // update of cycle 50 is the first with an old stamp
  const auto out = run_rig(rig);
  // Cycles 50..54 stale: the fifth trips at 54. Ramp from 0.0095 rad/s at 1 rad/s^2:
  // 0.0085 ... 0.0005, 0: ten commands in cycles 55..64, disable in 65.
  EXPECT_EQ(out.stop_reason, StopReason::StaleMeasurement);
  EXPECT_EQ(out.stop_cycle, 54U);
  EXPECT_EQ(out.report.reason, StopReason::StaleMeasurement);
  EXPECT_EQ(rig.ramp_cycles, span_of(55, 65));
  EXPECT_EQ(rig.disable_cycle, 65U);
  EXPECT_EQ(out.report.last_cycle, 65U);
  ASSERT_EQ(rig.drives.commands.size(), 54U + 10U);
  EXPECT_EQ(rig.drives.disabled_after_commands, 64);
  EXPECT_NEAR(rig.drives.commands[54][3], 0.0085, 1e-12);
  EXPECT_TRUE(rig.drives.commands.back().isZero(0.0));
}

TEST(SafeStopPath, DriveFaultDisablesOnTheNextCycle) {
  Rig rig;
  rig.drives.fault_from = 30;  // status after update 31 (cycle 30) is Fault
  const auto out = run_rig(rig);
  EXPECT_EQ(out.stop_reason, StopReason::DriveFault);
  EXPECT_EQ(out.stop_cycle, 30U);
  EXPECT_TRUE(rig.ramp_cycles.empty());
  EXPECT_EQ(rig.disable_cycle, 31U);
  EXPECT_EQ(rig.drives.commands.size(), 30U);
}

TEST(SafeStopPath, NonFiniteOutputIsNeverSentAndRampsFromTheLastGoodCommand) {
  Rig rig;
  rig.nan_at = 20;
  const auto out = run_rig(rig);
  EXPECT_EQ(out.stop_reason, StopReason::NonFiniteCommand);
  EXPECT_EQ(out.stop_cycle, 20U);
  for (const auto& c : rig.drives.commands) EXPECT_TRUE(c.allFinite());
  EXPECT_EQ(rig.ramp_cycles, span_of(21, 31));
  EXPECT_EQ(rig.disable_cycle, 31U);
}

TEST(SafeStopPath, CompletedRunRampsAfterTheLastCycle) {
  Rig rig;
  const auto out = run_rig(rig);
  EXPECT_EQ(out.stop_reason, StopReason::Completed);
  EXPECT_EQ(out.stop_cycle, 1000U);
  EXPECT_EQ(rig.ramp_cycles, span_of(1000, 1010));
  EXPECT_EQ(rig.disable_cycle, 1010U);
}

}  // namespace
