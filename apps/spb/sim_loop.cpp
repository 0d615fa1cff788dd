// The closed loop shared by spb sim and spb check (see sim_loop.hpp).

#include "spb/sim_loop.hpp"

#include <algorithm>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "spb/printable.hpp"
#include <type_traits>

namespace spb::app {

namespace {

// The loop of both run_sim_loop()s: feed(k, t) runs before cycle k's update (it may start
// nothing and must return quickly); after it, watch(t) after every cycle.
template <class Cycle, class Path, class Feed, class Watch>
int sim_loop(const char* command, Path& trajectory, const Lwa4dVector& start, const SimLoopOptions& opt,
             Cycle& cycle, const std::function<void(const SimStep&)>& observe, SimLoopResult& result, Feed&& feed,
             Watch&& watch) {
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
  feed(0.0);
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
    feed(t);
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
    if constexpr (std::is_same_v<Cycle, SimCycle>) step.cycle = &cycle;
    step.out = &out;
    step.phi = &arm.true_position();
    step.dphi = &arm.true_velocity();
    step.compute = std::chrono::duration_cast<std::chrono::nanoseconds>(toc - tic);
    watch(out, t);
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

}  // namespace

int run_sim_loop(const char* command, const TaskTrajectory& trajectory, const Lwa4dVector& start,
                 const SimLoopOptions& opt, SimCycle& cycle, const std::function<void(const SimStep&)>& observe,
                 SimLoopResult& result) {
  return sim_loop(command, trajectory, start, opt, cycle, observe, result, [](double) {},
                  [](const SimCycle::Output&, double) {});
}

int run_sim_loop(const char* command, SimStreamFeed& feed, const Lwa4dVector& start, const SimLoopOptions& opt,
                 StreamCycle& cycle, const std::function<void(const SimStep&)>& observe, SimLoopResult& result) {
  AppStream& stream = *feed.stream;
  stream.reset(feed.profile);
  feed.watch = StreamWatch{};
  const std::vector<Waypoint<double>>& w = *feed.waypoints;
  const std::vector<double>& arrivals = *feed.arrivals;
  std::size_t next = 0;
  const auto push = [&](double t) {
    while (next < w.size() && arrivals[next] <= t + 1e-9 && stream.push(w[next], next + 1 == w.size()).ok()) ++next;
  };
  const auto watch = [&](const StreamCycle::Output& out, double t) {
    feed.watch.observe(stream, out.reference, t, kSimPeriod);
  };
  return sim_loop(command, stream, start, opt, cycle, observe, result, push, watch);
}

int run_streamed(const char* command, const std::string& path, const std::string& spec, BlendProfile profile,
                 const TaskTrajectory& trajectory, const Lwa4dVector& start, const SimLoopOptions& options,
                 const std::function<void(const SimStep&)>& observe, SimLoopResult& result, std::string& summary) {
  std::vector<Waypoint<double>> waypoints;
  for (int i = 0; i < trajectory.size(); ++i) waypoints.push_back(trajectory.waypoint(i));
  std::vector<double> arrivals;
  if (std::string bad; !parse_arrivals(spec, waypoints.size(), arrivals, bad)) {
    std::fprintf(stderr,
                 "spb %s: --arrivals: %s is not \"ahead\" or K@T (K a waypoint of %s from 2 to %zu, each once; T "
                 "in s from 0 to 1e9)\n",
                 command, in_quotes(bad).c_str(), printable(path, kPathEchoBytes).c_str(), waypoints.size());
    return 2;
  }
  auto stream = std::make_unique<AppStream>(profile);
  const auto chain = lwa4d_chain<double>();  // outlives the cycle, which holds a reference
  auto cycle = std::make_unique<StreamCycle>(chain);
  if (const Status s = cycle->configure({}, {}, lwa4d_limits<double>(), lwa4d_nominal<double>()); !s.ok()) {
    std::fprintf(stderr, "spb %s: tracking cycle configuration: %s\n", command, to_string(s.error()));
    return 1;
  }
  SimStreamFeed feed;
  feed.waypoints = &waypoints;
  feed.arrivals = &arrivals;
  feed.stream = stream.get();
  feed.profile = profile;
  if (const int status = run_sim_loop(command, feed, start, options, *cycle, observe, result); status >= 0) {
    return status;
  }
  char counts[160];
  std::snprintf(counts, sizeof counts, "; %zu waypoints through %d knots, %llu refused", waypoints.size(), kStreamKnots,
                static_cast<unsigned long long>(stream->refused()));
  summary = feed.watch.describe() + counts;
  return -1;
}

}  // namespace spb::app
