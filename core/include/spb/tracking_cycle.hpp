#pragma once
// The tracking cycle: everything one control cycle of a workspace trajectory needs, in one
// call, update(input, output), in this order:
//
//  1. supervision: late release (cycle index gap or lateness past late_cycles periods), stale
//     measurement, drive fault or error; operator commands (pause, resume, speed, stop);
//  2. the reference: the trajectory sampled at the clock time tau, its derivatives scaled by
//     the speed factor sigma (trajectory_clock.hpp: v = sigma x', a = sigma^2 x'' + sigma' x');
//  3. the damped least-squares controller (workspace_controller.hpp, eq. 34, unlimited);
//  4. the speed governor: with the controller's J+, the joint velocity and acceleration the
//     path needs per unit of sigma, w = J+ [x'; omega'] and w_a = J+ [x''; alpha'], cap sigma
//     so that sigma |w_i| <= velocity_share * v_max_i and sigma^2 |w_a,i| <= path share of the
//     acceleration budget, here and at lookahead s of clock time ahead (speed_envelope.hpp
//     turns the caps ahead into a braking curve for sigma); d(sigma)/dt and d2(sigma)/dt2 are
//     bounded so that slowing down itself stays inside the joints' acceleration and jerk budget;
//  5. the joint motion filter (joint_motion_filter.hpp): the command sent is bounded in
//     velocity, acceleration and jerk every cycle, from the first one (the arm starts at rest),
//     and brakes ahead of position limits;
//  6. the stop machine.
//
// A limit is kept by slowing along the path, not by leaving it. Stops:
//  - on the path (Request, Completed, OutOfReach, PositionLimit): sigma goes to 0 under the
//    limits, the arm stays on the path and holds for hold_time, then the command comes to rest
//    and the state is Stopped (disable the drives). A pause is the same without the end; resume
//    brings sigma back. OutOfReach / PositionLimit: the tracking error passed its bound (the
//    path left the reachable space, or a joint braked at its limit), with the waypoint or joint;
//  - in joint space (stale measurement, drive fault or error, non-finite or refused controller
//    output, late cycle, or abort() by the executive): the defined stop of safe_stop.hpp, the
//    last command ramped to zero keeping its direction (through the filter: jerk-bounded), then
//    disable; a drive fault disables at once.
// The clock time advances per executed update() by the releases since the last one (skipped
// releases within the late window pass, as the drives' time does); a later release stops, so
// the reference never jumps ahead.
//
// No heap, no exceptions, O(1) per cycle (amortised, the envelope), real-time safe; float and
// double.

#include <Eigen/Core>
#include <chrono>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>

#include "spb/chain.hpp"
#include "spb/joint_limits.hpp"
#include "spb/joint_motion_filter.hpp"
#include "spb/result.hpp"
#include "spb/safe_stop.hpp"
#include "spb/speed_envelope.hpp"
#include "spb/stop_reason.hpp"
#include "spb/trajectory.hpp"
#include "spb/trajectory_clock.hpp"
#include "spb/waypoint_stream.hpp"
#include "spb/workspace_controller.hpp"

namespace spb {

/// State of a tracking cycle.
enum class TrackingState : std::uint8_t {
  Running,   ///< following the trajectory (sigma toward the operator's speed)
  Paused,    ///< sigma toward 0 and held there on the path; resume() continues
  Stopping,  ///< a stop in progress (on the path or in joint space; see reason())
  Stopped,   ///< at rest: disable the drives; terminal
};

/// Short, stable name of a tracking state (never null).
constexpr const char* to_string(TrackingState s) noexcept {
  switch (s) {
    case TrackingState::Running: return "running";
    case TrackingState::Paused: return "paused";
    case TrackingState::Stopping: return "stopping";
    case TrackingState::Stopped: return "stopped";
  }
  return "unknown";
}

/// An operator's command to the cycle, applied at the start of the next update().
enum class OperatorCommand : std::uint8_t {
  None,    ///< nothing new
  Pause,   ///< sigma to 0, hold on the path
  Resume,  ///< after a pause: sigma back to the speed
  Speed,   ///< set the speed (TrackingInput::speed, in [0, 1])
  Stop,    ///< stop on the path, hold, then Stopped
};

/// What holds sigma below the operator's speed this cycle.
enum class SpeedLimit : std::uint8_t {
  None,          ///< nothing: sigma is at (or ramping to) the operator's speed
  Velocity,      ///< a joint's velocity limit here (TrackingOutput::limiting_joint)
  Acceleration,  ///< a joint's acceleration limit here
  Ahead,         ///< a joint's velocity or acceleration limit ahead on the path
};

/// Short, stable name of a speed limit (never null).
constexpr const char* to_string(SpeedLimit s) noexcept {
  switch (s) {
    case SpeedLimit::None: return "none";
    case SpeedLimit::Velocity: return "joint velocity";
    case SpeedLimit::Acceleration: return "joint acceleration";
    case SpeedLimit::Ahead: return "joint limit ahead";
  }
  return "unknown";
}

/// Parameters of a tracking cycle; the defaults suit the LWA4D at 1 kHz (validated by
/// TrackingCycle::configure()).
template <class Scalar>
struct TrackingCycleConfig {
  Scalar period = Scalar(0.001);          ///< cycle time (s), > 0
  Scalar velocity_share = Scalar(0.8);    ///< of each joint's velocity limit the path may use, (0, 1]
  Scalar acceleration_share = Scalar(0.8);  ///< of each acceleration limit the reference may use, (0, 1]
  Scalar path_share = Scalar(0.6);        ///< of that budget for the path's own acceleration, (0, 1);
                                          ///< the rest is for changing sigma
  Scalar jerk_share = Scalar(0.3);        ///< of each jerk limit for changing sigma, (0, 1]
  Scalar max_sigma_rate_change = Scalar(50);  ///< |d2 sigma / dt2| at most (1/s^2), > 0
  Scalar lookahead = Scalar(0);           ///< clock time ahead checked (s); 0: 1.5 / slow-down rate
  Scalar hold_time = Scalar(0.2);         ///< at rest on the path before Stopped (s), >= 0
  Scalar max_position_error = Scalar(0.005);    ///< tracking bound (m) past which the path stops
  Scalar max_orientation_error = Scalar(0.05);  ///< tracking bound (rad), ditto
  Scalar rest_speed = Scalar(1e-4);       ///< joint speed (rad/s) counted as at rest, > 0
  Scalar stop_deceleration = Scalar(0);   ///< joint-space stop ramp (rad/s^2); 0: the smallest
                                          ///< acceleration limit
  std::uint32_t stale_limit = 5;          ///< cycles without a fresh measurement, >= 1
  std::uint32_t late_cycles = 20;         ///< a release later than this many periods stops, >= 1
};

/// One cycle's inputs.
template <int Dofs, class Scalar>
struct TrackingInput {
  Eigen::Matrix<Scalar, Dofs, 1> position = Eigen::Matrix<Scalar, Dofs, 1>::Zero();  ///< measured (rad)
  std::chrono::nanoseconds stamp{0};  ///< when `position` was measured; newer = fresh
  bool valid = false;                 ///< false: no usable measurement this cycle
  bool drive_fault = false;           ///< the drives report a fault
  bool drive_error = false;           ///< a drive call failed since the last cycle
  std::uint64_t cycle = 0;            ///< release index of this cycle (the executive's)
  Scalar lateness = Scalar(0);        ///< start - release of this cycle (s)
  OperatorCommand command = OperatorCommand::None;  ///< operator command, if any
  Scalar speed = Scalar(1);           ///< with OperatorCommand::Speed: the new speed, [0, 1]
};

/// One cycle's outputs.
template <int Dofs, class Scalar>
struct TrackingOutput {
  using JointVector = Eigen::Matrix<Scalar, Dofs, 1>;
  JointVector velocity = JointVector::Zero();      ///< joint velocity command (rad/s)
  JointVector acceleration = JointVector::Zero();  ///< its change over this cycle / period (rad/s^2)
  JointVector position = JointVector::Zero();      ///< the command integrated (rad), for ip drives
  Sample<Scalar> reference = detail::rest_sample<Scalar>(Eigen::Matrix<Scalar, 3, 1>::Zero(),
                                                         Eigen::Quaternion<Scalar>::Identity(), Region::Hold, -1);
  ///< the reference used (real time: sigma-scaled derivatives)
  Scalar clock_time{};         ///< tau: trajectory time of the reference (s)
  Scalar sigma{};              ///< speed factor d(tau)/dt
  Scalar sigma_rate{};         ///< d(sigma)/dt (1/s)
  Scalar position_error{};     ///< |x - x_r| (m), measured FK against the reference
  Scalar orientation_error{};  ///< rotation angle between q and q_r (rad)
  Scalar min_singular_value{}; ///< smallest singular value of J
  bool damped = false;         ///< J had a singular value below s_min
  SpeedLimit limit = SpeedLimit::None;  ///< what holds sigma below the operator's speed
  std::int32_t limiting_joint = -1;     ///< the joint behind `limit` (-1: none)
  std::uint32_t filtered_joints = 0;    ///< bit i: joint i's command differs from the controller's
  TrackingState state = TrackingState::Running;
  StopReason reason = StopReason::None;  ///< why Stopping / Stopped
  std::int32_t reason_index = -1;        ///< OutOfReach: waypoint; PositionLimit: joint
  bool disable = false;   ///< true: disable the drives now (command zero); state Stopped
  bool finished = false;  ///< the clock reached the trajectory's end (a stream's: a waypoint pushed with last)
};

namespace detail {
template <class Path>
struct IsWaypointStream : std::false_type {};
template <int Capacity, class Scalar, std::size_t QueueCapacity>
struct IsWaypointStream<WaypointStream<Capacity, Scalar, QueueCapacity>> : std::true_type {};
}  // namespace detail

/// The per-cycle call of a workspace trajectory on a Dofs-joint arm (see the file comment).
/// Holds a reference to the chain and, after start(), to the path: both must outlive it.
/// Path: a Trajectory (sampled with cursors, read-only), or a WaypointStream (the cycle is its
/// sampling thread: it samples it at the clock time, which takes in pushed waypoints and retires
/// passed pieces, and looks ahead with peek(), which sees the known pieces and the provisional
/// end at rest beyond them). While a stream starves or rests the reference comes to rest on its
/// last waypoint and the cycle holds there, running, until more arrive; `finished` when the
/// clock reaches the end of a waypoint pushed with `last`.
template <int Dofs, class Scalar = double, class Path = Trajectory<kDefaultTrajectoryCapacity, Scalar>>
class TrackingCycle {
 public:
  using JointVector = Eigen::Matrix<Scalar, Dofs, 1>;
  using Config = TrackingCycleConfig<Scalar>;
  using Limits = JointLimits<Dofs, Scalar>;
  using Controller = WorkspaceController<Dofs, Scalar>;
  using Input = TrackingInput<Dofs, Scalar>;
  using Output = TrackingOutput<Dofs, Scalar>;
  /// A stream is sampled (changed) by the cycle; a trajectory is only read.
  static constexpr bool kStream = detail::IsWaypointStream<Path>::value;
  using PathRef = std::conditional_t<kStream, Path, const Path>;

  /// A cycle on `chain` with the default configuration and limits; call configure().
  explicit TrackingCycle(const Chain<Dofs, Scalar>& chain) noexcept;

  /// Sets the cycle's parameters, the controller's gains (its own limiting is switched off:
  /// the cycle keeps the limits), the joint limits and the null-space target (rad). Errors:
  /// NonFinite, InvalidArgument (a parameter outside its range; index: none), InfeasibleLimits
  /// (index = joint), the controller's. On error the previous configuration is kept.
  Status configure(const Config& config, const WorkspaceControllerConfig<Scalar>& control, const Limits& limits,
                   const JointVector& nominal) noexcept;

  /// Binds `path` and starts at its first waypoint, at rest (sigma 0, command zero), toward
  /// speed `speed`; a stream at its last sampled time (after taking in what was pushed).
  /// Errors: TooFewWaypoints (path.size() < 2; a stream with no waypoint yet), InvalidArgument
  /// (speed outside [0, 1] or not finite). Real-time safe.
  Status start(PathRef& path, Scalar speed = Scalar(1)) noexcept;

  /// One cycle (see the file comment). Before start() or after Stopped: a zero command with
  /// disable. Real-time safe, O(1) amortised, no heap.
  void update(const Input& in, Output& out) noexcept;

  /// Stops on the path for `reason` (ignored when None or already stopping). Real-time safe.
  void request_stop(StopReason reason) noexcept;
  /// Stops in joint space for `reason` (the executive's overrun or watchdog; ignored when None
  /// or already stopping in joint space). Real-time safe.
  void abort(StopReason reason) noexcept;

  [[nodiscard]] TrackingState state() const noexcept { return state_; }
  /// Why Stopping / Stopped (None otherwise).
  [[nodiscard]] StopReason reason() const noexcept { return reason_; }
  [[nodiscard]] const Config& config() const noexcept { return config_; }
  [[nodiscard]] const Limits& limits() const noexcept { return limits_; }
  [[nodiscard]] const Controller& controller() const noexcept { return controller_; }
  /// Slow-down rate k (1/s): d(sigma)/d(tau) >= -k is always within the acceleration budget.
  [[nodiscard]] Scalar slowdown_rate() const noexcept { return slowdown_rate_; }

 private:
  enum class Phase : std::uint8_t { Track, Hold, Settle, JointStop, Done };

  void stop_on_path(StopReason reason, std::int32_t index) noexcept;
  void stop_in_joint_space(StopReason reason, std::uint64_t cycle) noexcept;
  void track(const Input& in, Output& out) noexcept;
  // The path at the clock time (a stream: sampled, so it takes in and retires) and ahead
  // (a stream: peeked, nothing changes).
  Sample<Scalar> sample_here() noexcept {
    if constexpr (kStream) {
      return path_->template evaluate<Eval::Acceleration>(clock_.time());
    } else {
      return path_->template evaluate<Eval::Acceleration>(clock_.time(), cursor_);
    }
  }
  Sample<Scalar> sample_ahead(Scalar t) noexcept {
    if constexpr (kStream) {
      return path_->template peek<Eval::Acceleration>(t);
    } else {
      return path_->template evaluate<Eval::Acceleration>(t, ahead_cursor_);
    }
  }
  void govern(const Sample<Scalar>& path, Output& out) noexcept;
  void finish(const Input& in, Output& out) noexcept;

  const Chain<Dofs, Scalar>& chain_;
  Controller controller_;
  Config config_{};
  Limits limits_{};
  Scalar slowdown_rate_ = Scalar(1);
  Scalar lookahead_ = Scalar(1);
  Scalar stop_deceleration_ = Scalar(1);

  PathRef* path_ = nullptr;
  TrajectoryClock<Scalar> clock_;
  TrajectoryCursor cursor_;
  TrajectoryCursor ahead_cursor_;
  SpeedEnvelope<Scalar> envelope_;
  JointMotionFilter<Dofs, Scalar> filter_;
  SafeStop<Dofs, Scalar> safe_stop_;
  typename Controller::Command command_;
  JointVector position_command_ = JointVector::Zero();
  Scalar speed_ = Scalar(1);
  Scalar cap_ = Scalar(1);
  Scalar rate_bound_ = Scalar(1);
  Scalar rate_change_bound_ = Scalar(1);
  Scalar hold_left_ = Scalar(0);
  Scalar dt_ = Scalar(0.001);
  std::uint64_t gap_ = 1;  // releases since the last executed cycle (dt_ = gap_ periods)
  TrackingState state_ = TrackingState::Stopped;
  Phase phase_ = Phase::Done;
  StopReason reason_ = StopReason::None;
  std::int32_t reason_index_ = -1;
  std::uint64_t last_cycle_ = 0;
  bool started_ = false;
  bool paused_ = false;
};

template <int Dofs, class Scalar, class Path>
TrackingCycle<Dofs, Scalar, Path>::TrackingCycle(const Chain<Dofs, Scalar>& chain) noexcept
    : chain_(chain), controller_(chain) {
  static_cast<void>(configure(Config{}, WorkspaceControllerConfig<Scalar>{}, Limits{}, JointVector::Zero()));
}

template <int Dofs, class Scalar, class Path>
Status TrackingCycle<Dofs, Scalar, Path>::configure(const Config& config, const WorkspaceControllerConfig<Scalar>& control,
                                                    const Limits& limits, const JointVector& nominal) noexcept {
  using std::isfinite;
  const Scalar values[] = {config.period,     config.velocity_share,       config.acceleration_share,
                           config.path_share, config.jerk_share,           config.max_sigma_rate_change,
                           config.lookahead,  config.hold_time,            config.max_position_error,
                           config.max_orientation_error, config.rest_speed, config.stop_deceleration};
  for (const Scalar v : values) {
    if (!isfinite(v)) return Status(Error::NonFinite);
  }
  const auto share = [](Scalar v) { return v > Scalar(0) && v <= Scalar(1); };
  if (!(config.period > Scalar(0)) || !share(config.velocity_share) || !share(config.acceleration_share) ||
      !share(config.path_share) || config.path_share >= Scalar(1) || !share(config.jerk_share) ||
      !(config.max_sigma_rate_change > Scalar(0)) || config.lookahead < Scalar(0) || config.hold_time < Scalar(0) ||
      !(config.max_position_error > Scalar(0)) || !(config.max_orientation_error > Scalar(0)) ||
      !(config.rest_speed > Scalar(0)) || config.stop_deceleration < Scalar(0) || config.stale_limit == 0 ||
      config.late_cycles == 0) {
    return Status(Error::InvalidArgument);
  }
  if (const Status s = limits.validate(); !s.ok()) return s;
  WorkspaceControllerConfig<Scalar> unlimited = control;
  unlimited.limit_command = false;
  unlimited.period = config.period;
  if (const Status s = controller_.configure(unlimited, limits, nominal); !s.ok()) return s;
  // k: slowing at d(sigma)/d(tau) = -k with every joint at its velocity share costs at most
  // the part of the acceleration budget left for changing sigma.
  Scalar k = std::numeric_limits<Scalar>::infinity();
  Scalar slowest = std::numeric_limits<Scalar>::infinity();
  for (int i = 0; i < Dofs; ++i) {
    const Scalar rate_budget = (Scalar(1) - config.path_share) * config.acceleration_share * limits.acceleration(i);
    k = std::min(k, rate_budget / (config.velocity_share * limits.velocity(i)));
    slowest = std::min(slowest, limits.acceleration(i));
  }
  SafeStop<Dofs, Scalar> safe_stop;
  typename SafeStop<Dofs, Scalar>::Config stop_config;
  stop_config.max_deceleration = config.stop_deceleration > Scalar(0) ? config.stop_deceleration : slowest;
  stop_config.period = config.period;
  stop_config.stale_limit = config.stale_limit;
  if (const Status s = safe_stop.configure(stop_config); !s.ok()) return s;
  config_ = config;
  limits_ = limits;
  slowdown_rate_ = k;
  // Time to reach the full slow-down rate at the smallest rate change, plus the braking curve
  // from sigma = 1 to 0, with half of it again as margin.
  lookahead_ = config.lookahead > Scalar(0) ? config.lookahead : Scalar(1.5) / k;
  stop_deceleration_ = stop_config.max_deceleration;
  safe_stop_ = safe_stop;
  path_ = nullptr;
  started_ = false;
  state_ = TrackingState::Stopped;
  phase_ = Phase::Done;
  return Status();
}

template <int Dofs, class Scalar, class Path>
Status TrackingCycle<Dofs, Scalar, Path>::start(PathRef& path, Scalar speed) noexcept {
  if constexpr (kStream) {
    path.take_in();
    if (path.state() == StreamState::Empty) return Status(Error::TooFewWaypoints);
  } else {
    if (path.size() < 2) return Status(Error::TooFewWaypoints);
  }
  if (!(speed >= Scalar(0) && speed <= Scalar(1))) return Status(Error::InvalidArgument);
  path_ = &path;
  clock_.reset(path.start_time());
  cursor_ = TrajectoryCursor{};
  ahead_cursor_ = TrajectoryCursor{};
  envelope_.reset(slowdown_rate_, lookahead_);
  filter_.reset();
  safe_stop_.reset();
  command_ = typename Controller::Command{};
  speed_ = speed;
  cap_ = Scalar(1);
  rate_bound_ = config_.max_sigma_rate_change * config_.period;
  rate_change_bound_ = config_.max_sigma_rate_change;
  hold_left_ = config_.hold_time;
  state_ = TrackingState::Running;
  phase_ = Phase::Track;
  reason_ = StopReason::None;
  reason_index_ = -1;
  started_ = false;
  paused_ = false;
  return Status();
}

template <int Dofs, class Scalar, class Path>
void TrackingCycle<Dofs, Scalar, Path>::request_stop(StopReason reason) noexcept {
  stop_on_path(reason, -1);
}

template <int Dofs, class Scalar, class Path>
void TrackingCycle<Dofs, Scalar, Path>::abort(StopReason reason) noexcept {
  stop_in_joint_space(reason, last_cycle_);
}

template <int Dofs, class Scalar, class Path>
void TrackingCycle<Dofs, Scalar, Path>::stop_on_path(StopReason reason, std::int32_t index) noexcept {
  if (reason == StopReason::None || phase_ != Phase::Track || path_ == nullptr) return;
  state_ = TrackingState::Stopping;
  reason_ = reason;
  reason_index_ = index;
  hold_left_ = config_.hold_time;
  phase_ = Phase::Hold;
}

template <int Dofs, class Scalar, class Path>
void TrackingCycle<Dofs, Scalar, Path>::stop_in_joint_space(StopReason reason, std::uint64_t cycle) noexcept {
  if (reason == StopReason::None || phase_ == Phase::JointStop || phase_ == Phase::Done || path_ == nullptr) return;
  state_ = TrackingState::Stopping;
  reason_ = reason;
  reason_index_ = -1;
  phase_ = Phase::JointStop;
  static_cast<void>(safe_stop_.check_command(cycle, filter_.velocity()));
  safe_stop_.trigger(reason, cycle);
  if (reason == StopReason::DriveFault) filter_.reset();
}

template <int Dofs, class Scalar, class Path>
void TrackingCycle<Dofs, Scalar, Path>::update(const Input& in, Output& out) noexcept {
  out.filtered_joints = 0;
  out.limit = SpeedLimit::None;
  out.limiting_joint = -1;
  if (path_ == nullptr || phase_ == Phase::Done) {
    out.velocity.setZero();
    out.acceleration.setZero();
    out.state = TrackingState::Stopped;
    out.reason = reason_;
    out.reason_index = reason_index_;
    out.disable = true;
    return;
  }
  if (!started_) {
    started_ = true;
    last_cycle_ = in.cycle;
    position_command_ = in.valid && in.position.allFinite() ? in.position : JointVector::Zero();
  }
  const bool late = in.cycle > last_cycle_ + config_.late_cycles ||
                    !(in.lateness <= static_cast<Scalar>(config_.late_cycles) * config_.period);
  // Time since the last executed cycle: releases skipped within the late window still pass
  // (the drives move in real time); a longer gap stops, so the reference never jumps ahead.
  gap_ = in.cycle > last_cycle_ && !late ? in.cycle - last_cycle_ : 1;
  dt_ = config_.period * static_cast<Scalar>(gap_);
  last_cycle_ = in.cycle;
  if (late) stop_in_joint_space(StopReason::LateCycle, in.cycle);
  if (phase_ != Phase::JointStop) {
    if (in.drive_fault) {
      stop_in_joint_space(StopReason::DriveFault, in.cycle);
    } else if (in.drive_error) {
      stop_in_joint_space(StopReason::DriveError, in.cycle);
    } else if (!safe_stop_.check_measurement(in.cycle, in.valid && in.position.allFinite(), in.stamp)) {
      stop_in_joint_space(safe_stop_.reason(), in.cycle);
    }
  }
  switch (in.command) {
    case OperatorCommand::None: break;
    case OperatorCommand::Pause: paused_ = true; break;
    case OperatorCommand::Resume: paused_ = false; break;
    case OperatorCommand::Speed:
      if (in.speed >= Scalar(0) && in.speed <= Scalar(1)) speed_ = in.speed;
      break;
    case OperatorCommand::Stop: stop_on_path(StopReason::Request, -1); break;
  }
  if (phase_ == Phase::JointStop) {
    finish(in, out);
  } else {
    track(in, out);
  }
  out.position = position_command_;
  out.state = state_;
  out.reason = reason_;
  out.reason_index = reason_index_;
  out.finished = clock_.time() >= path_->end_time();
}

// Steps 2-5 of the file comment, and the stop on the path.
template <int Dofs, class Scalar, class Path>
void TrackingCycle<Dofs, Scalar, Path>::track(const Input& in, Output& out) noexcept {
  const Scalar dt = dt_;
  const Sample<Scalar> path = sample_here();
  out.reference = clock_.in_real_time(path);
  out.clock_time = clock_.time();
  out.sigma = clock_.sigma();
  out.sigma_rate = clock_.rate();
  const Status s = controller_.step(out.reference, in.position, command_);
  if (!s.ok()) {
    stop_in_joint_space(s.error() == Error::NonFinite ? StopReason::NonFiniteCommand : StopReason::ControllerError,
                        in.cycle);
    finish(in, out);
    return;
  }
  out.position_error = command_.position_error;
  out.orientation_error = command_.orientation_error;
  out.min_singular_value = command_.min_singular_value;
  out.damped = command_.damped;
  govern(path, out);

  const bool holding = phase_ != Phase::Track || paused_;
  state_ = phase_ != Phase::Track ? TrackingState::Stopping : paused_ ? TrackingState::Paused : TrackingState::Running;
  const Scalar target = holding ? Scalar(0) : std::min(speed_, cap_);
  // One clock step per period, also over skipped releases: sigma then follows the same
  // discrete law (and stays at or under its target) however late the cycle runs.
  for (std::uint64_t k = 0; k < gap_; ++k)
    clock_.advance(target, -rate_bound_, rate_bound_, rate_change_bound_, config_.period);

  JointVector want = command_.velocity;
  if (phase_ == Phase::Hold && clock_.sigma() <= Scalar(0) && clock_.rate() == Scalar(0)) {
    hold_left_ -= dt;
    if (hold_left_ <= Scalar(0)) phase_ = Phase::Settle;
  }
  if (phase_ == Phase::Settle) want.setZero();
  out.filtered_joints = filter_.step(want, in.position, limits_, dt, config_.period);
  out.velocity = filter_.velocity();
  out.acceleration = filter_.acceleration();
  position_command_ += out.velocity * dt;
  if (!safe_stop_.check_command(in.cycle, out.velocity)) {
    stop_in_joint_space(StopReason::NonFiniteCommand, in.cycle);
    finish(in, out);
    return;
  }
  if (phase_ == Phase::Settle && filter_.at_rest(config_.rest_speed)) {
    // The last command, at most rest_speed, goes out with the disable: zeroing it here would
    // be a step in acceleration.
    phase_ = Phase::Done;
    state_ = TrackingState::Stopped;
    out.disable = true;
    return;
  }
  out.disable = false;
  if (phase_ == Phase::Track && (command_.position_error > config_.max_position_error ||
                                 command_.orientation_error > config_.max_orientation_error)) {
    // The path cannot be followed: a joint braking at its limit, or the pose out of reach.
    std::int32_t joint = -1;
    for (int i = 0; i < Dofs && joint < 0; ++i) {
      const Scalar room = std::min(limits_.upper(i) - in.position(i), in.position(i) - limits_.lower(i));
      const Scalar v = std::abs(command_.velocity(i));
      if (JointMotionFilter<Dofs, Scalar>::braking_speed(limits_, i, room, dt) < std::min(v, limits_.velocity(i)))
        joint = i;
    }
    if (joint >= 0) {
      stop_on_path(StopReason::PositionLimit, joint);
    } else {
      stop_on_path(StopReason::OutOfReach, out.reference.index);
    }
    state_ = TrackingState::Stopping;
  }
}

// Step 4: the caps on sigma for the next cycle, here and ahead, and the bounds on its change.
template <int Dofs, class Scalar, class Path>
void TrackingCycle<Dofs, Scalar, Path>::govern(const Sample<Scalar>& path, Output& out) noexcept {
  using std::abs;
  using std::sqrt;
  const Eigen::Matrix<Scalar, Dofs, 6>& j_plus = controller_.pseudo_inverse();
  Eigen::Matrix<Scalar, 6, 2> here;
  here << path.v, path.a, path.omega, path.alpha;
  const Eigen::Matrix<Scalar, Dofs, 2> w = j_plus * here;
  const Scalar ahead_time = clock_.time() + lookahead_;
  if (ahead_time < path_->end_time() + lookahead_) {
    const Sample<Scalar> p = sample_ahead(ahead_time);
    Eigen::Matrix<Scalar, 6, 2> there;
    there << p.v, p.a, p.omega, p.alpha;
    const Eigen::Matrix<Scalar, Dofs, 2> w_ahead = j_plus * there;
    Scalar cap = std::numeric_limits<Scalar>::infinity();
    std::int32_t joint = -1;
    for (int i = 0; i < Dofs; ++i) {
      const Scalar budget = config_.acceleration_share * config_.path_share * limits_.acceleration(i);
      const Scalar c = std::min(config_.velocity_share * limits_.velocity(i) / abs(w_ahead(i, 0)),
                                sqrt(budget / abs(w_ahead(i, 1))));
      if (c < cap) {
        cap = c;
        joint = i;
      }
    }
    envelope_.push(ahead_time, cap, joint);
  }
  Scalar cap = envelope_.cap(clock_.time());
  SpeedLimit limit = SpeedLimit::Ahead;
  std::int32_t joint = envelope_.joint();
  Scalar rate = config_.max_sigma_rate_change;  // bound on |d sigma/dt|
  Scalar change = config_.max_sigma_rate_change;
  for (int i = 0; i < Dofs; ++i) {
    const Scalar wv = abs(w(i, 0));
    const Scalar budget = config_.acceleration_share * limits_.acceleration(i);
    const Scalar velocity_cap = config_.velocity_share * limits_.velocity(i) / wv;
    const Scalar acceleration_cap = sqrt(config_.path_share * budget / abs(w(i, 1)));
    if (velocity_cap < cap) {
      cap = velocity_cap;
      limit = SpeedLimit::Velocity;
      joint = i;
    }
    if (acceleration_cap < cap) {
      cap = acceleration_cap;
      limit = SpeedLimit::Acceleration;
      joint = i;
    }
    rate = std::min(rate, (Scalar(1) - config_.path_share) * budget / wv);
    change = std::min(change, config_.jerk_share * limits_.jerk(i) / wv);
  }
  cap_ = std::min(Scalar(1), cap);
  rate_bound_ = rate;
  rate_change_bound_ = change;
  if (cap_ < speed_ && phase_ == Phase::Track && !paused_) {
    out.limit = limit;
    out.limiting_joint = joint;
  }
}

// The joint-space stop: the safe stop's ramp through the filter, then disable.
template <int Dofs, class Scalar, class Path>
void TrackingCycle<Dofs, Scalar, Path>::finish(const Input& in, Output& out) noexcept {
  state_ = TrackingState::Stopping;
  out.reference = hold_reference(chain_.forward_kinematics(position_command_));
  out.clock_time = clock_.time();
  out.sigma = Scalar(0);
  out.sigma_rate = Scalar(0);
  const typename SafeStop<Dofs, Scalar>::Action action = safe_stop_.step();
  out.disable = false;
  if (reason_ == StopReason::DriveFault) {
    // A faulted drive follows no command: zero at once.
    filter_.reset();
    out.velocity.setZero();
    out.acceleration.setZero();
    out.disable = true;
  } else {
    const JointVector position = in.valid && in.position.allFinite() ? in.position : position_command_;
    out.filtered_joints = filter_.step(action.command, position, limits_, dt_, config_.period);
    out.velocity = filter_.velocity();
    out.acceleration = filter_.acceleration();
    position_command_ += out.velocity * dt_;
    // The ramp has ended and the command is at most rest_speed: it goes out with the disable
    // (zeroing it here would be a step in acceleration).
    out.disable = action.disable && filter_.at_rest(config_.rest_speed);
  }
  if (out.disable) {
    phase_ = Phase::Done;
    state_ = TrackingState::Stopped;
  }
}

/// The LWA4D (7 joints) instantiations are compiled once in core/src/tracking_cycle.cpp.
extern template class TrackingCycle<7, double>;
extern template class TrackingCycle<7, float>;

}  // namespace spb
