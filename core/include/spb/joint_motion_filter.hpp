#pragma once
// The last stage of the tracking cycle: every joint command bounded in velocity, acceleration
// and jerk, every cycle, whatever the controller asks (a step at start, a singularity, an
// unreachable target, a stop). Each joint's commanded velocity follows the controller's
// through a second-order limiter (second_order_limiter.hpp: rate = acceleration, change =
// jerk), from the state it was left in, so consecutive commands never differ by more than
// acceleration * dt, and accelerations by more than jerk * dt.
//
// Position limits are kept by braking ahead, never by a clamp: toward a limit d away, the
// velocity is capped by the speed from which the joint still stops in d while its deceleration
// builds up at the jerk limit (a delay t_d = a_b / jerk + dt, then a_b = acceleration / 2):
//   v_max(d) = a_b (sqrt(t_d^2 + 2 d / a_b) - t_d),      v_max(d <= 0) = 0,
// so the joint decelerates smoothly and stands still at its limit.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "spb/joint_limits.hpp"
#include "spb/second_order_limiter.hpp"

namespace spb {

/// Velocity, acceleration and jerk bounded joint commands with braking ahead of position
/// limits. No heap; real-time safe.
template <int Dofs, class Scalar>
class JointMotionFilter {
 public:
  using Vector = Eigen::Matrix<Scalar, Dofs, 1>;

  /// Back to rest: velocity and acceleration zero.
  void reset() noexcept {
    velocity_.setZero();
    acceleration_.setZero();
    last_target_.setZero();
  }

  /// The fastest speed (rad/s, >= 0) from which joint i still stops within `distance` rad
  /// (see the file comment); 0 for distance <= 0.
  [[nodiscard]] static Scalar braking_speed(const JointLimits<Dofs, Scalar>& limits, int i, Scalar distance,
                                            Scalar dt) noexcept {
    if (!(distance > Scalar(0))) return Scalar(0);
    const Scalar a = Scalar(0.5) * limits.acceleration(i);
    const Scalar delay = a / limits.jerk(i) + dt;
    return a * (std::sqrt(delay * delay + Scalar(2) * distance / a) - delay);
  }

  /// One cycle of `dt` s: the command follows `target` (rad/s) from the last one, for joints
  /// measured at `position` (rad). `period`: the step expected next (default: dt); a longer dt
  /// (releases skipped) then leaves a command that still brakes before the velocity bounds in
  /// steps of `period` (second_order_step()). Returns a mask with bit i set where the command
  /// differs from target(i) by more than 1e-6 rad/s; bit 31 of the result is never used.
  /// Real-time safe.
  std::uint32_t step(const Vector& target, const Vector& position, const JointLimits<Dofs, Scalar>& limits,
                     Scalar dt, Scalar period = Scalar(0)) noexcept {
    std::uint32_t limited = 0;
    for (int i = 0; i < Dofs; ++i) {
      const Scalar hi = std::min(limits.velocity(i), braking_speed(limits, i, limits.upper(i) - position(i), dt));
      const Scalar lo = -std::min(limits.velocity(i), braking_speed(limits, i, position(i) - limits.lower(i), dt));
      const Scalar want = std::clamp(target(i), lo, hi);
      const Scalar want_rate = (want - last_target_(i)) / dt;
      last_target_(i) = want;
      second_order_step(velocity_(i), acceleration_(i), want,
                        std::clamp(want_rate, -limits.acceleration(i), limits.acceleration(i)), lo, hi,
                        -limits.acceleration(i), limits.acceleration(i), limits.jerk(i), dt, period);
      if (std::abs(velocity_(i) - target(i)) > Scalar(1e-6)) limited |= std::uint32_t{1} << static_cast<unsigned>(i);
    }
    return limited;
  }

  /// Commanded joint velocity (rad/s).
  [[nodiscard]] const Vector& velocity() const noexcept { return velocity_; }
  /// Commanded joint acceleration (rad/s^2), the change of velocity() over the last cycle.
  [[nodiscard]] const Vector& acceleration() const noexcept { return acceleration_; }
  /// True when every joint's commanded speed is at most `speed` (rad/s). Near a target the
  /// limiter settles to within about jerk * dt^2 of it (6e-5 rad/s at 1 kHz), not exactly.
  [[nodiscard]] bool at_rest(Scalar speed) const noexcept { return velocity_.cwiseAbs().maxCoeff() <= speed; }

 private:
  Vector velocity_ = Vector::Zero();
  Vector acceleration_ = Vector::Zero();
  Vector last_target_ = Vector::Zero();
};

}  // namespace spb
