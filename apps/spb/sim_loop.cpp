// The closed loop shared by spb sim and spb check (see sim_loop.hpp).

#include "spb/sim_loop.hpp"

#include <algorithm>
#include <cstdio>

namespace spb::app {

int run_sim_loop(const char* command, const TaskTrajectory& trajectory, const Lwa4dVector& start,
                 const SimLoopOptions& opt, SimCycle& cycle, const std::function<void(const SimStep&)>& observe,
                 SimLoopResult& result) {
  constexpr long long kPeriodNs = 1'000'000;
  result = SimLoopResult{};
  port::sim::KinematicArm arm(start);
  if (const Status s = arm.configure(opt.arm); !s.ok()) {
    std::fprintf(stderr, "spb %s: arm options: %s\n", command, to_string(s.error()));
    return 2;
  }
  if (const Status s = arm.enable(); !s.ok()) {
    std::fprintf(stderr, "spb %s: arm enable: %s\n", command, to_string(s.error()));
    return 1;
  }
  if (const Status s = cycle.start(trajectory, opt.speed); !s.ok()) {
    std::fprintf(stderr, "spb %s: tracking cycle start: %s\n", command, to_string(s.error()));
    return 1;
  }
  const double t0 = trajectory.start_time();
  // Without a duration the run ends when the clock has reached the trajectory's end; either
  // way it is bounded, so that a run held by a pause or a limit still terminates.
  const double stop_after = opt.duration > 0.0 ? opt.duration : kMaxSimulatedTime;
  const auto max_cycles = static_cast<long>(std::min(kMaxSimulatedTime, stop_after + 60.0) / kSimPeriod);
  SimCycle::Output out;
  SimCycle::Input in;
  std::size_t next_event = 0;
  long k = 0;
  for (; k < max_cycles; ++k) {
    const double t = static_cast<double>(k) * kSimPeriod;
    if (const Status s = arm.update(hal::Nanoseconds(k * kPeriodNs)); !s.ok()) {
      std::fprintf(stderr, "spb %s: arm update at t = %.3f s: %s\n", command, t0 + t, to_string(s.error()));
      return 1;
    }
    const auto m = arm.read();
    in.position = m.position;
    in.valid = m.valid;
    in.stamp = m.stamp;
    in.cycle = static_cast<std::uint64_t>(k);
    in.command = OperatorCommand::None;
    if (next_event < opt.events.size() && opt.events[next_event].time <= t + 1e-9) {
      in.command = opt.events[next_event].command;
      in.speed = opt.events[next_event].speed;
      ++next_event;
    }
    if ((opt.duration > 0.0 && t >= opt.duration - 1e-9) || (opt.duration <= 0.0 && result.finished_at >= 0.0)) {
      cycle.request_stop(StopReason::Completed);
    }
    const auto tic = std::chrono::steady_clock::now();
    cycle.update(in, out);
    const auto toc = std::chrono::steady_clock::now();
    if (out.finished && result.finished_at < 0.0) result.finished_at = t;
    if (out.disable) {
      arm.disable();
    } else if (const Status c = arm.command_velocity(out.velocity); !c.ok()) {
      std::fprintf(stderr, "spb %s: command at t = %.3f s: %s\n", command, t0 + t, to_string(c.error()));
      return 1;
    }
    SimStep step;
    step.k = k;
    step.t = t;
    step.cycle = &cycle;
    step.out = &out;
    step.phi = &arm.true_position();
    step.dphi = &arm.true_velocity();
    step.compute = std::chrono::duration_cast<std::chrono::nanoseconds>(toc - tic);
    observe(step);
    if (out.disable) break;
  }
  result.cycles = std::min(k + 1, max_cycles);
  result.stopped = out.disable;
  result.reason = cycle.reason();
  result.reason_index = out.reason_index;
  result.clock_time = out.clock_time;
  return -1;
}

}  // namespace spb::app
