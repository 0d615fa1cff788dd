// The pre-flight run (see preflight.hpp).

#include "spb/preflight.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "spb/lwa4d.hpp"

namespace spb::app {

int run_preflight(const char* command, const TaskTrajectory& trajectory, double min_singular, Preflight& pre,
                  std::FILE* csv) {
  const auto chain = lwa4d_chain<double>();
  const auto limits = lwa4d_limits<double>();
  const Lwa4dVector nominal = lwa4d_nominal<double>();
  // As start_configuration_of(), without its warning: the report says whether it is reached.
  Pose<double> first;
  first.x = trajectory.waypoint(0).x;
  first.q = trajectory.waypoint(0).q;
  if (const Status s = find_start_configuration(chain, first, nominal, pre.start); !s.ok()) {
    std::fprintf(stderr, "spb %s: no start configuration: %s\n", command, to_string(s.error()));
    return 1;
  }
  pre.start.target = first;
  constexpr double kStartTolerance = 1e-4;  // m and rad: the start pose counts as reached
  pre.start_reached = pre.start.position_error <= kStartTolerance && pre.start.orientation_error <= kStartTolerance;

  auto cycle = std::make_unique<SimCycle>(chain);
  if (const Status s = cycle->configure({}, {}, limits, nominal); !s.ok()) {
    std::fprintf(stderr, "spb %s: tracking cycle configuration: %s\n", command, to_string(s.error()));
    return 1;
  }
  pre.s_min = cycle->controller().config().s_min;
  pre.check = std::make_unique<PathCheck<kLwa4dDofs, double>>(chain);
  PathCheckConfig<double> check_config;
  check_config.min_singular_value = min_singular;
  if (const Status s = pre.check->reset(limits, check_config); !s.ok()) {
    std::fprintf(stderr, "spb %s: check configuration: %s\n", command, to_string(s.error()));
    return 1;
  }
  const double t0 = trajectory.start_time();
  const double tn = trajectory.end_time();
  pre.min_sigma = 1.0;
  pre.min_sigma_tau = t0;
  bool ramped_up = false;
  Status observe_error;
  TrajectoryCursor cursor;
  PathObservation<kLwa4dDofs, double> o;
  const auto observe = [&](const SimStep& step) {
    const SimCycle::Output& out = *step.out;
    if (out.state != TrackingState::Running) return;
    pre.max_position_error = std::max(pre.max_position_error, out.position_error);
    pre.max_orientation_error = std::max(pre.max_orientation_error, out.orientation_error);
    // The speed factor the cycle ran at, from the end of its first ramp up (sigma starts at 0).
    if (out.sigma_rate <= 0.0 && out.clock_time > t0) ramped_up = true;
    if (ramped_up && out.sigma < pre.min_sigma && out.clock_time < tn) {
      pre.min_sigma = out.sigma;
      pre.min_sigma_tau = out.clock_time;
      pre.min_sigma_joint = out.limiting_joint;
    }
    o.tau = out.clock_time;
    o.path = trajectory.evaluate<Eval::Acceleration>(out.clock_time, cursor);
    o.phi = *step.phi;
    o.pseudo_inverse = &step.cycle->controller().pseudo_inverse();
    o.min_singular_value = out.min_singular_value;
    o.velocity = out.velocity;
    o.acceleration = out.acceleration;
    o.period = kSimPeriod;
    if (const Status s = pre.check->observe(o); !s.ok() && observe_error.ok()) observe_error = s;
    if (csv != nullptr) {
      std::fprintf(csv, "%.3f,%.6f,%.6f", t0 + step.t, out.clock_time, out.sigma);
      const auto& w = pre.check->last_velocity_need();
      const auto& w_a = pre.check->last_acceleration_need();
      for (int i = 0; i < kLwa4dDofs; ++i) std::fprintf(csv, ",%.6g", std::abs(w(i)) / limits.velocity(i));
      for (int i = 0; i < kLwa4dDofs; ++i) std::fprintf(csv, ",%.6g", std::abs(w_a(i)) / limits.acceleration(i));
      for (int i = 0; i < kLwa4dDofs; ++i) {
        std::fprintf(csv, ",%.6g", std::min(limits.upper(i) - o.phi(i), o.phi(i) - limits.lower(i)));
      }
      std::fprintf(csv, ",%.6g\n", out.min_singular_value);
    }
  };
  if (const int status = run_sim_loop(command, trajectory, pre.start.phi, SimLoopOptions{}, *cycle, observe, pre.run);
      status >= 0) {
    return status;
  }
  if (!observe_error.ok()) {
    std::fprintf(stderr, "spb %s: the check failed: %s\n", command, to_string(observe_error.error()));
    return 1;
  }
  pre.completed = pre.run.stopped && pre.run.reason == StopReason::Completed;
  return -1;
}

}  // namespace spb::app
