#pragma once
// The per-cycle call of a joint-space move to a configuration (the move to a task's start):
// the synchronised time-optimal JointMove (joint_move.hpp) within a share (95 %) of the
// velocity, acceleration and jerk limits as the reference, a position
// feedback that pulls the measured joints back onto it, and the tracking cycle's last stage,
// the JointMotionFilter (joint_motion_filter.hpp), so that every command is bounded in
// velocity, acceleration and jerk and brakes ahead of position limits whatever the feedback
// asks. A stop request brings the command to rest through the same filter (jerk-bounded, no
// step), then the state is Stopped. Time is passed in as the period; no heap, no exceptions,
// real-time safe, float and double.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "spb/joint_limits.hpp"
#include "spb/joint_motion_filter.hpp"
#include "spb/joint_move.hpp"
#include "spb/result.hpp"

namespace spb {

/// State of a JointMoveCycle.
enum class JointMoveState : std::uint8_t {
  Idle,      ///< not started (or start() failed): zero command
  Moving,    ///< following the move
  Stopping,  ///< a stop was requested: the command comes to rest
  Arrived,   ///< the move has ended and the joints are on the target (within the tolerance)
  Stopped,   ///< at rest after a stop: disable the drives
};

/// Short, stable name of a joint move state (never null).
constexpr const char* to_string(JointMoveState s) noexcept {
  switch (s) {
    case JointMoveState::Idle: return "idle";
    case JointMoveState::Moving: return "moving";
    case JointMoveState::Stopping: return "stopping";
    case JointMoveState::Arrived: return "arrived";
    case JointMoveState::Stopped: return "stopped";
  }
  return "unknown";
}

/// Parameters of a JointMoveCycle; the defaults suit the LWA4D at 1 kHz.
template <class Scalar>
struct JointMoveCycleConfig {
  Scalar period = Scalar(0.001);       ///< cycle time (s), > 0
  Scalar position_gain = Scalar(20);   ///< feedback toward the move's position (1/s), >= 0
  Scalar tolerance = Scalar(1e-4);     ///< largest joint error (rad) counted as arrived, > 0
  /// Share of each velocity, acceleration and jerk limit the planned move uses, (0, 1]; the
  /// rest is the feedback's, so the filter follows the move without lag.
  Scalar share = Scalar(0.95);
  /// Command speed (rad/s) below which, on the target after the move's time, the command
  /// settles to zero without feedback, > 0.
  Scalar rest_speed = Scalar(1e-3);
};

/// One cycle's output.
template <int Dofs, class Scalar>
struct JointMoveCycleOutput {
  using JointVector = Eigen::Matrix<Scalar, Dofs, 1>;
  JointVector velocity = JointVector::Zero();      ///< joint velocity command (rad/s)
  JointVector acceleration = JointVector::Zero();  ///< its change over the period (rad/s^2)
  JointVector reference = JointVector::Zero();     ///< the move's position at this cycle (rad)
  Scalar time{};                                   ///< time since start() (s)
  Scalar error{};                                  ///< largest |reference - measured| (rad)
  JointMoveState state = JointMoveState::Idle;
};

/// Moves a Dofs-joint arm to a configuration, one update() per cycle (see the file comment).
template <int Dofs, class Scalar = double>
class JointMoveCycle {
 public:
  using JointVector = Eigen::Matrix<Scalar, Dofs, 1>;
  using Output = JointMoveCycleOutput<Dofs, Scalar>;

  /// Plans the move from `from` (the measured configuration, at rest) to `target` (rad) within
  /// `limits` (velocity, acceleration, jerk; the target within the position limits). Errors:
  /// JointMove::plan()'s (index = joint), NonFinite / InvalidArgument (config; index -1).
  Status start(const JointVector& from, const JointVector& target, const JointLimits<Dofs, Scalar>& limits,
               const JointMoveCycleConfig<Scalar>& config = {}) noexcept {
    state_ = JointMoveState::Idle;
    const Scalar values[] = {config.period, config.position_gain, config.tolerance, config.rest_speed, config.share};
    for (const Scalar v : values) {
      if (!std::isfinite(v)) return Status(Error::NonFinite);
    }
    if (!(config.period > Scalar(0)) || config.position_gain < Scalar(0) || !(config.tolerance > Scalar(0)) ||
        !(config.rest_speed > Scalar(0)) || !(config.share > Scalar(0)) || config.share > Scalar(1)) {
      return Status(Error::InvalidArgument);
    }
    if (const Status s = limits.validate(); !s.ok()) return s;
    JointLimits<Dofs, Scalar> planned = limits;
    planned.velocity *= config.share;
    if (const Status s = move_.plan(from, target, planned, limits.acceleration * config.share, limits.jerk * config.share);
        !s.ok()) {
      return s;
    }
    config_ = config;
    limits_ = limits;
    filter_.reset();
    time_ = Scalar(0);
    settle_time_ = Scalar(0);
    settling_ = false;
    state_ = JointMoveState::Moving;
    return Status();
  }

  /// One cycle with the joints measured at `measured` (rad); `stop` asks to stop (kept once
  /// given). A non-finite measurement stops too. `dt`: time since the last cycle (s; releases
  /// skipped by a loaded host pass, as the drives' time does), 0 or less: the period. After
  /// Arrived or Stopped: a zero command. Real-time safe, O(Dofs).
  void update(const JointVector& measured, bool stop, Output& out, Scalar dt = Scalar(0)) noexcept {
    const bool valid = measured.allFinite();
    if (state_ == JointMoveState::Idle || state_ == JointMoveState::Arrived || state_ == JointMoveState::Stopped) {
      out.velocity.setZero();
      out.acceleration.setZero();
      out.state = state_;
      return;
    }
    if ((stop || !valid) && state_ == JointMoveState::Moving) state_ = JointMoveState::Stopping;
    if (!(dt > Scalar(0)) || !std::isfinite(dt)) dt = config_.period;
    time_ += dt;
    const JointMoveSample<Dofs, Scalar> s = move_.sample(time_);
    const JointVector position = valid ? measured : s.position;
    const Scalar to_target = (move_.target() - position).cwiseAbs().maxCoeff();
    JointVector want = JointVector::Zero();
    if (state_ == JointMoveState::Moving && !settling_) {
      want = s.velocity + config_.position_gain * (s.position - position);
    }
    filter_.step(want, position, limits_, dt, config_.period);
    out.velocity = filter_.velocity();
    out.acceleration = filter_.acceleration();
    out.reference = s.position;
    out.time = time_;
    out.error = (move_.target() - position).cwiseAbs().maxCoeff();
    if (state_ == JointMoveState::Moving) {
      out.error = (s.position - position).cwiseAbs().maxCoeff();
      // On the target and nearly at rest: the command settles to exactly zero through the
      // filter (jerk-bounded), without the feedback that would keep it dithering at the
      // resolution of the measurement.
      if (time_ >= move_.duration() && to_target <= config_.tolerance && filter_.at_rest(config_.rest_speed)) {
        settling_ = true;
      }
      if (settling_ && settled()) state_ = JointMoveState::Arrived;
    } else if (settled()) {
      state_ = JointMoveState::Stopped;
    }
    out.state = state_;
  }

  [[nodiscard]] JointMoveState state() const noexcept { return state_; }
  /// The planned move (its duration, slowest joint, start and target).
  [[nodiscard]] const JointMove<Dofs, Scalar>& move() const noexcept { return move_; }

 private:
  // The command is so close to rest that the zero command after it is a step within half the
  // jerk limit (|v| <= J dt^2 / 4 and |a| <= J dt / 4 per joint), or the settling took 1 s.
  bool settled() noexcept {
    settle_time_ += settling_ || state_ == JointMoveState::Stopping ? config_.period : Scalar(0);
    const Scalar dt = config_.period;
    for (int i = 0; i < Dofs; ++i) {
      const Scalar j = Scalar(0.25) * limits_.jerk(i) * dt;
      if (std::abs(filter_.velocity()(i)) > j * dt || std::abs(filter_.acceleration()(i)) > j) {
        return settle_time_ > Scalar(1);
      }
    }
    return true;
  }

  JointMove<Dofs, Scalar> move_;
  JointMotionFilter<Dofs, Scalar> filter_;
  JointLimits<Dofs, Scalar> limits_{};
  JointMoveCycleConfig<Scalar> config_{};
  Scalar time_{};
  Scalar settle_time_{};
  bool settling_ = false;
  JointMoveState state_ = JointMoveState::Idle;
};

}  // namespace spb
