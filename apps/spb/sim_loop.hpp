#pragma once
// The closed loop of `spb sim` and `spb check`: the tracking cycle (spb/tracking_cycle.hpp) at
// 1 kHz of simulated time against the kinematic LWA4D (port/sim), with scripted operator
// commands. One loop for both commands: each cycle is handed to an observer, which keeps its
// own summary, records or checks.

#include <chrono>
#include <functional>
#include <string>
#include <vector>

#include "spb/lwa4d.hpp"
#include "spb/stream_feed.hpp"
#include "spb/port/sim/kinematic_arm.hpp"
#include "spb/tasks.hpp"
#include "spb/tracking_cycle.hpp"

namespace spb::app {

/// The tracking cycle of the simulated LWA4D.
using SimCycle = TrackingCycle<kLwa4dDofs, double>;

/// Period of the simulated loop (s).
inline constexpr double kSimPeriod = 0.001;
/// The longest run the simulated loop accepts (s of simulated time).
inline constexpr double kMaxSimulatedTime = 24.0 * 3600.0;

/// An operator command at a simulated time (s from the start).
struct SimEvent {
  double time = 0.0;
  OperatorCommand command = OperatorCommand::None;
  double speed = 1.0;
};

/// What the loop runs.
struct SimLoopOptions {
  double speed = 1.0;              ///< operator speed factor, [0, 1]
  double duration = -1.0;          ///< stop on the path after this simulated time (s); <= 0: at the end
  std::vector<SimEvent> events;    ///< in time order
  port::sim::KinematicArmConfig arm;
};

/// One executed cycle as the observer sees it.
struct SimStep {
  long k = 0;                                     ///< cycle index from 0
  double t = 0.0;                                 ///< simulated time from the first waypoint's (s)
  const SimCycle* cycle = nullptr;                ///< the cycle after its update() (null: a stream run)
  const SimCycle::Output* out = nullptr;          ///< its output
  const Lwa4dVector* phi = nullptr;               ///< true joint angles (rad) after the command
  const Lwa4dVector* dphi = nullptr;              ///< true joint velocities (rad/s) after the command
  std::chrono::nanoseconds compute{0};            ///< wall-clock time of the update() call
};

/// How the loop ended.
struct SimLoopResult {
  long cycles = 0;              ///< cycles executed
  double finished_at = -1.0;    ///< simulated time at which the clock reached the end (s), or -1
  bool stopped = false;         ///< the cycle came to Stopped (else the cycle limit ended the run)
  StopReason reason = StopReason::None;
  std::int32_t reason_index = -1;
  double clock_time = 0.0;      ///< trajectory time reached (s)
};

/// Runs `cycle` (configured) on `trajectory` from the joint angles `start`, calling `observe`
/// after every cycle. Returns -1, or an exit status after one line on stderr ("spb COMMAND:
/// ..."): 2 for invalid arm options, 1 for a runtime failure.
int run_sim_loop(const char* command, const TaskTrajectory& trajectory, const Lwa4dVector& start,
                 const SimLoopOptions& options, SimCycle& cycle, const std::function<void(const SimStep&)>& observe,
                 SimLoopResult& result);

/// A streamed run: the waypoints fed into `stream` (reset here) as their arrival times (s from
/// the start, one per waypoint, non-decreasing) come, the last one with `last`.
struct SimStreamFeed {
  const std::vector<Waypoint<double>>* waypoints = nullptr;
  const std::vector<double>* arrivals = nullptr;
  AppStream* stream = nullptr;
  BlendProfile profile = BlendProfile::Parabolic;
  StreamWatch watch;  ///< filled by the loop
};

/// run_sim_loop() on a stream: before every cycle the waypoints that have arrived are pushed
/// (those the queue cannot take yet, a cycle later), and the stream's starvation is watched.
/// The run ends when the cycle is finished (the last waypoint reached) or at the duration.
int run_sim_loop(const char* command, SimStreamFeed& feed, const Lwa4dVector& start, const SimLoopOptions& options,
                 StreamCycle& cycle, const std::function<void(const SimStep&)>& observe, SimLoopResult& result);

/// The streamed run of `spb COMMAND --stream PATH --arrivals SPEC`: the waypoints of
/// `trajectory` (read from PATH) through a fresh AppStream with `profile`, arriving by SPEC
/// (stream_feed.hpp), on a StreamCycle configured as spb sim's. `summary`: the starvation
/// record and the counts, for one line. Returns -1, or an exit status after one line on stderr
/// (2 for a bad SPEC).
int run_streamed(const char* command, const std::string& path, const std::string& spec, BlendProfile profile,
                 const TaskTrajectory& trajectory, const Lwa4dVector& start, const SimLoopOptions& options,
                 const std::function<void(const SimStep&)>& observe, SimLoopResult& result, std::string& summary);

}  // namespace spb::app
