// Example firmware: the LWA4D follows a spherical parabolic blend trajectory at 1 kHz. The
// cyclic executive runs on the SysTick clock; each cycle is one TrackingCycle::update (trajectory
// clock, reference, workspace controller, speed governor, jerk-bounded joint command,
// supervision) against an in-image kinematic arm (joint angles integrate the command), timed in
// core-clock ticks. The run is done in float and in double; the image's own scalar
// (SPB_SCALAR) goes first. Prints a summary; exit status 0 when the arm tracked the reference,
// every cycle ran and nothing failed.
//
// Figures: "tracking_cycle <scalar> mean_ns=... max_ns=..." in SysTick time. Under QEMU with
// -icount shift=N,align=off,sleep=off one instruction takes 2^N ns of that time, so
// instructions per cycle = mean_ns / 2^N (tests/cross/firmware_check.cmake does this).

#include <chrono>
#include <cmath>
#include <cstdint>
#include <span>

#include "spb/cyclic_executive.hpp"
#include "spb/lwa4d.hpp"
#include "spb/port/cortex_m/semihosting.hpp"
#include "spb/port/cortex_m/systick_clock.hpp"
#include "spb/port/cortex_m/text_line.hpp"
#include "spb/quaternion.hpp"
#include "spb/tracking_cycle.hpp"
#include "spb/trajectory.hpp"

namespace {

using spb::port::cortex_m::semihost_write;
using spb::port::cortex_m::SysTickClock;
using spb::port::cortex_m::TextLine;

constexpr std::uint32_t kCoreHz = 25'000'000U;  // mps2-an386 / mps2-an500 SYSCLK
constexpr std::uint32_t kCycles = 1500;
constexpr double kMaxPositionError = 1e-3;       // m, worst tracking error accepted
constexpr double kMaxOrientationError = 5e-3;    // rad

SysTickClock g_clock(kCoreHz, 1000U);

template <class Scalar>
constexpr const char* scalar_name() noexcept {
  return sizeof(Scalar) == sizeof(float) ? "float" : "double";
}

template <class Scalar>
struct Demo {
  using Traj = spb::Trajectory<spb::kDefaultTrajectoryCapacity, Scalar>;
  using Cycle = spb::TrackingCycle<spb::kLwa4dDofs, Scalar>;
  using JointVector = typename Cycle::JointVector;

  spb::Chain<spb::kLwa4dDofs, Scalar> chain = spb::lwa4d_chain<Scalar>();
  Cycle cycle{chain};
  Traj trajectory;
  typename Cycle::Input input;
  typename Cycle::Output output;
  JointVector phi = spb::lwa4d_nominal<Scalar>();  // the in-image arm
  Scalar period = Scalar(0.001);

  std::uint64_t step_ticks_total = 0;
  std::uint64_t step_ticks_max = 0;
  std::uint32_t steps = 0;
  std::uint32_t step_errors = 0;
  std::uint32_t limited_steps = 0;
  spb::StopReason first_reason = spb::StopReason::None;
  double max_position_error = 0.0;
  double max_orientation_error = 0.0;
};

template <class Scalar>
void control_task(Demo<Scalar>& demo, spb::CycleContext& cycle) {
  typename Demo<Scalar>::Cycle::Input& in = demo.input;
  typename Demo<Scalar>::Cycle::Output& out = demo.output;
  in.position = demo.phi;
  in.valid = true;
  in.stamp = cycle.start();
  in.cycle = cycle.cycle();
  in.lateness = static_cast<Scalar>(static_cast<double>((cycle.start() - cycle.release()).count()) * 1e-9);
  const std::uint64_t begin = g_clock.core_ticks();
  demo.cycle.update(in, out);
  const std::uint64_t ticks = g_clock.core_ticks() - begin;
  demo.step_ticks_total += ticks;
  demo.step_ticks_max = ticks > demo.step_ticks_max ? ticks : demo.step_ticks_max;
  ++demo.steps;
  if (out.state == spb::TrackingState::Stopping || out.state == spb::TrackingState::Stopped) {
    if (demo.step_errors++ == 0U) {
      demo.first_reason = out.reason;
    }
    cycle.request_stop(out.reason);
    return;
  }
  demo.limited_steps += (out.limit != spb::SpeedLimit::None || out.filtered_joints != 0U) ? 1U : 0U;
  const auto pe = static_cast<double>(out.position_error);
  const auto oe = static_cast<double>(out.orientation_error);
  demo.max_position_error = pe > demo.max_position_error ? pe : demo.max_position_error;
  demo.max_orientation_error = oe > demo.max_orientation_error ? oe : demo.max_orientation_error;
  demo.phi += out.velocity * demo.period;
  cycle.kick_watchdog();
}

template <class Scalar>
bool arm_at_rest(Demo<Scalar>&, spb::CycleContext&) {
  return true;
}

// Four waypoints around the nominal flange pose: 1 cm moves and 0.05 rad turns 0.4 s apart
// with 0.2 s blends, within the LWA4D's joint limits (blends much shorter than the 0.05 s in
// which the jerk limit builds up an acceleration cannot be followed on the path).
template <class Scalar>
spb::Status plan(Demo<Scalar>& demo) {
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  const spb::Pose<Scalar> home = demo.chain.forward_kinematics(demo.phi);
  const Vector3 moves[4] = {Vector3::Zero(), Vector3(Scalar(0.01), Scalar(0), Scalar(-0.01)),
                            Vector3(Scalar(0), Scalar(0.01), Scalar(0)),
                            Vector3(Scalar(-0.005), Scalar(0.005), Scalar(0.01))};
  const Vector3 turns[4] = {Vector3::Zero(), Vector3(Scalar(0.05), Scalar(0), Scalar(0)),
                            Vector3(Scalar(0), Scalar(0.03), Scalar(0.03)),
                            Vector3(Scalar(0), Scalar(0), Scalar(-0.05))};
  spb::Waypoint<Scalar> waypoints[4];
  for (int i = 0; i < 4; ++i) {
    auto& w = waypoints[i];
    w.t = Scalar(0.4) * static_cast<Scalar>(i);
    w.tb = Scalar(0.2);
    w.x = home.x + moves[i];
    w.q = (spb::from_rotation_vector<Scalar>(turns[i]) * home.q).normalized();
  }
  if (const spb::Status s = demo.trajectory.generate(std::span<const spb::Waypoint<Scalar>>(waypoints));
      !s.ok()) {
    return s;
  }
  if (const spb::Status s = demo.cycle.configure({}, {}, spb::lwa4d_limits<Scalar>(), spb::lwa4d_nominal<Scalar>());
      !s.ok()) {
    return s;
  }
  return demo.cycle.start(demo.trajectory);
}

template <class Scalar>
Demo<Scalar> g_demo;

template <class Scalar>
const spb::Task<Demo<Scalar>> kTasks[] = {
    {"control", 1, 0, &control_task<Scalar>, false},
};

template <class Scalar>
bool run_demo() {
  Demo<Scalar>& demo = g_demo<Scalar>;
  TextLine line;
  if (const spb::Status s = plan(demo); !s.ok()) {
    line.add("lwa4_demo ").add(scalar_name<Scalar>()).add(": plan failed: ").add(spb::to_string(s.error()));
    semihost_write(line.add("\n").c_str());
    return false;
  }
  using Executive = spb::CyclicExecutive<Demo<Scalar>, SysTickClock>;
  static Executive executive(g_clock, spb::Schedule<Demo<Scalar>>{kTasks<Scalar>, &arm_at_rest<Scalar>});
  spb::ExecutiveConfig config;
  config.max_cycles = kCycles;
  config.watchdog_cycles = 3;
  if (const spb::Status s = executive.init(config); !s.ok()) {
    semihost_write("lwa4_demo: executive init failed\n");
    return false;
  }
  const spb::Result<spb::ExecutiveReport> result = executive.run(demo);
  if (!result.ok()) {
    semihost_write("lwa4_demo: executive run failed\n");
    return false;
  }
  const spb::ExecutiveReport& report = result.value();
  const double ns_per_tick = 1e9 / kCoreHz;
  const double mean_ns = demo.steps == 0U ? 0.0
                                          : static_cast<double>(demo.step_ticks_total) * ns_per_tick /
                                                static_cast<double>(demo.steps);
  line.add("lwa4_demo ").add(scalar_name<Scalar>()).add(": cycles=").add_unsigned(report.cycles_run);
  line.add(" stop=").add(spb::to_string(report.reason)).add(" overruns=").add_unsigned(report.overruns);
  line.add(" stops=").add_unsigned(demo.step_errors).add(" limited=").add_unsigned(demo.limited_steps);
  line.add(" max_position_error_m=").add_scientific(demo.max_position_error, 3);
  line.add(" max_orientation_error_rad=").add_scientific(demo.max_orientation_error, 3);
  semihost_write(line.add("\n").c_str());
  line.clear();
  line.add("tracking_cycle ").add(scalar_name<Scalar>()).add(" mean_ns=").add_fixed(mean_ns, 1);
  line.add(" max_ns=").add_fixed(static_cast<double>(demo.step_ticks_max) * ns_per_tick, 1);
  line.add(" steps=").add_unsigned(demo.steps);
  semihost_write(line.add("\n").c_str());
  if (demo.step_errors != 0U) {
    line.clear();
    line.add("lwa4_demo: the tracking cycle stopped: ").add(spb::to_string(demo.first_reason));
    semihost_write(line.add("\n").c_str());
  }
  return report.reason == spb::StopReason::Completed && report.cycles_run >= kCycles &&
         demo.steps == kCycles && demo.step_errors == 0U && std::isfinite(demo.max_position_error) &&
         demo.max_position_error < kMaxPositionError && demo.max_orientation_error < kMaxOrientationError;
}

}  // namespace

int main() {
  semihost_write("lwa4_demo: LWA4D, spherical parabolic blends, 1 kHz on SysTick\n");
  if (!g_clock.start().ok()) {
    return 2;
  }
  bool ok = run_demo<SPB_SCALAR>();
  if constexpr (sizeof(SPB_SCALAR) == sizeof(float)) {
    // A float target (Cortex-M4F) has no double-precision FPU: soft-float doubles take about
    // 0.5 M instructions a step and cannot hold 1 kHz, so the double run only reports figures.
    (void)run_demo<double>();
  } else {
    ok = run_demo<float>() && ok;
  }
  semihost_write(ok ? "lwa4_demo: PASS\n" : "lwa4_demo: FAIL\n");
  return ok ? 0 : 1;
}
