#pragma once
// Pre-flight check of a workspace path on an arm: what the path asks of the joints at its own
// timing, and what a run of the tracking cycle did, accumulated cycle by cycle.
//
// The need at the path's timing (speed factor 1), at the configuration phi the arm has when
// the trajectory clock is at tau, with J the chain's Jacobian and J+ the controller's damped
// pseudo-inverse:
//   joint velocity      w   = J+ [v; omega](tau)
//   joint acceleration  w_a = J+ ([a; alpha](tau) - J' w),  J' w = (J(phi + h w) - J(phi - h w)) w / (2 h)
// (the second derivative of phi(tau) along the damped least-squares solution; h = jacobian_step
// seconds of path time). A joint whose |w_i| exceeds its velocity limit or |w_a,i| its
// acceleration limit cannot follow the path as timed: the path needs the speed factor
//   sigma_needed = min over tau and i of min(V_i / |w_i|, sqrt(A_i / |w_a,i|))
// (velocities scale with sigma, the path's accelerations with sigma^2), capped at 1.
// Besides the need, the check keeps the peaks of the commands actually sent (velocity,
// acceleration, jerk), the smallest distance of every joint to its position limits and the
// smallest singular value of J, each with the path time and waypoint where it occurred, and the
// first problem in path time.
//
// No heap, no exceptions; O(Dofs^2) per observation (two Jacobians). Not meant for the
// real-time loop (it doubles the cost of a cycle), but safe in it.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "spb/chain.hpp"
#include "spb/joint_limits.hpp"
#include "spb/trajectory.hpp"

namespace spb {

/// What a PathCheck found first.
enum class PathProblem : std::uint8_t {
  None,           ///< nothing: the path is feasible as far as observed
  Velocity,       ///< a joint's velocity need passes its limit
  Acceleration,   ///< a joint's acceleration need passes its limit
  PositionLimit,  ///< a joint reached its position limit (margin <= 0)
  Singular,       ///< the smallest singular value fell below PathCheckConfig::min_singular_value
};

/// Short, stable name of a path problem (never null).
constexpr const char* to_string(PathProblem p) noexcept {
  switch (p) {
    case PathProblem::None: return "none";
    case PathProblem::Velocity: return "joint velocity";
    case PathProblem::Acceleration: return "joint acceleration";
    case PathProblem::PositionLimit: return "joint position limit";
    case PathProblem::Singular: return "singularity";
  }
  return "unknown";
}

/// Parameters of a PathCheck.
template <class Scalar>
struct PathCheckConfig {
  Scalar jacobian_step = Scalar(1e-3);      ///< h of the file comment (s of path time), > 0
  Scalar min_singular_value = Scalar(0);    ///< below this: PathProblem::Singular (0: never)
};

/// One cycle as the check sees it.
template <int Dofs, class Scalar>
struct PathObservation {
  using JointVector = Eigen::Matrix<Scalar, Dofs, 1>;
  Scalar tau{};                           ///< path (trajectory clock) time (s)
  Sample<Scalar> path;                    ///< the path at tau, at its own timing (not sigma-scaled)
  JointVector phi = JointVector::Zero();  ///< joint angles (rad) at this cycle
  const Eigen::Matrix<Scalar, Dofs, 6>* pseudo_inverse = nullptr;  ///< J+ at phi (required)
  Scalar min_singular_value{};            ///< smallest singular value of J at phi
  JointVector velocity = JointVector::Zero();      ///< the joint velocity command sent (rad/s)
  JointVector acceleration = JointVector::Zero();  ///< the joint acceleration command (rad/s^2)
  Scalar period = Scalar(0.001);          ///< time since the previous observation (s), > 0
};

/// A peak and where it occurred.
template <class Scalar>
struct PathPeak {
  Scalar value{};           ///< the peak (units of the quantity)
  Scalar tau{};             ///< path time (s)
  std::int32_t index = -1;  ///< waypoint the path region belongs to (-1: none observed)
  Region region = Region::Hold;
};

/// The first problem found, in path time.
template <class Scalar>
struct PathProblemAt {
  PathProblem problem = PathProblem::None;
  std::int32_t joint = -1;  ///< the joint (-1 for Singular)
  Scalar tau{};             ///< path time (s)
  std::int32_t index = -1;  ///< waypoint of the path region
  Region region = Region::Hold;
  Scalar value{};           ///< the need, margin or singular value found
  Scalar limit{};           ///< the limit it passed
};

/// Accumulates the pre-flight check of a path on a Dofs-joint chain (see the file comment).
/// Holds a reference to the chain, which must outlive it.
template <int Dofs, class Scalar = double>
class PathCheck {
 public:
  using JointVector = Eigen::Matrix<Scalar, Dofs, 1>;
  using Observation = PathObservation<Dofs, Scalar>;
  using Peak = PathPeak<Scalar>;

  /// A check on `chain`; call reset() with the arm's limits.
  explicit PathCheck(const Chain<Dofs, Scalar>& chain) noexcept : chain_(chain) {}

  /// Starts the check afresh against `limits`. Errors: the limits' validate(), NonFinite or
  /// InvalidArgument (config: jacobian_step <= 0, min_singular_value < 0).
  Status reset(const JointLimits<Dofs, Scalar>& limits, const PathCheckConfig<Scalar>& config = {}) noexcept {
    if (const Status s = limits.validate(); !s.ok()) return s;
    if (!std::isfinite(config.jacobian_step) || !std::isfinite(config.min_singular_value)) {
      return Status(Error::NonFinite);
    }
    if (!(config.jacobian_step > Scalar(0)) || config.min_singular_value < Scalar(0)) {
      return Status(Error::InvalidArgument);
    }
    limits_ = limits;
    config_ = config;
    for (int i = 0; i < Dofs; ++i) {
      need_velocity_[i] = need_acceleration_[i] = Peak{};
      command_velocity_[i] = command_acceleration_[i] = command_jerk_[i] = Peak{};
      margin_[i] = Peak{};
      margin_[i].value = std::numeric_limits<Scalar>::infinity();
    }
    singular_ = Peak{};
    singular_.value = std::numeric_limits<Scalar>::infinity();
    first_ = PathProblemAt<Scalar>{};
    need_ = Peak{};
    previous_acceleration_ = JointVector::Zero();
    last_velocity_ = last_acceleration_ = JointVector::Zero();
    observations_ = 0;
    return Status();
  }

  /// Adds one cycle. Errors: InvalidArgument (no pseudo-inverse, period <= 0), NonFinite (a
  /// non-finite input or need); the check is unchanged then. Real-time safe, no heap.
  Status observe(const Observation& o) noexcept {
    using std::abs;
    if (o.pseudo_inverse == nullptr || !(o.period > Scalar(0))) return Status(Error::InvalidArgument);
    if (!o.phi.allFinite() || !o.velocity.allFinite() || !o.acceleration.allFinite() || !std::isfinite(o.tau)) {
      return Status(Error::NonFinite);
    }
    const Eigen::Matrix<Scalar, Dofs, 6>& j_plus = *o.pseudo_inverse;
    Eigen::Matrix<Scalar, 6, 1> twist;
    twist << o.path.v, o.path.omega;
    Eigen::Matrix<Scalar, 6, 1> accel;
    accel << o.path.a, o.path.alpha;
    const JointVector w = j_plus * twist;
    const Scalar h = config_.jacobian_step;
    const Eigen::Matrix<Scalar, 6, Dofs> dj = (chain_.jacobian(o.phi + h * w) - chain_.jacobian(o.phi - h * w)) / (Scalar(2) * h);
    const JointVector w_a = j_plus * (accel - dj * w);
    if (!w.allFinite() || !w_a.allFinite()) return Status(Error::NonFinite);
    const auto raise = [&](Peak& p, Scalar value) {
      if (value > p.value || p.index < 0) {
        p.value = value;
        p.tau = o.tau;
        p.index = o.path.index;
        p.region = o.path.region;
      }
    };
    const auto lower = [&](Peak& p, Scalar value) {
      if (value < p.value) {
        p.value = value;
        p.tau = o.tau;
        p.index = o.path.index;
        p.region = o.path.region;
      }
    };
    Scalar need(0);
    for (int i = 0; i < Dofs; ++i) {
      const Scalar v = abs(w(i));
      const Scalar a = abs(w_a(i));
      raise(need_velocity_[i], v);
      raise(need_acceleration_[i], a);
      raise(command_velocity_[i], abs(o.velocity(i)));
      raise(command_acceleration_[i], abs(o.acceleration(i)));
      raise(command_jerk_[i], observations_ == 0 ? Scalar(0) : abs(o.acceleration(i) - previous_acceleration_(i)) / o.period);
      const Scalar margin = std::min(limits_.upper(i) - o.phi(i), o.phi(i) - limits_.lower(i));
      lower(margin_[i], margin);
      need = std::max({need, v / limits_.velocity(i), std::sqrt(a / limits_.acceleration(i))});
      if (first_.problem == PathProblem::None) {
        if (v > limits_.velocity(i)) {
          set_first(PathProblem::Velocity, i, o, v, limits_.velocity(i));
        } else if (a > limits_.acceleration(i)) {
          set_first(PathProblem::Acceleration, i, o, a, limits_.acceleration(i));
        } else if (!(margin > Scalar(0))) {
          set_first(PathProblem::PositionLimit, i, o, margin, Scalar(0));
        }
      }
    }
    raise(need_, need);
    lower(singular_, o.min_singular_value);
    if (first_.problem == PathProblem::None && o.min_singular_value < config_.min_singular_value) {
      set_first(PathProblem::Singular, -1, o, o.min_singular_value, config_.min_singular_value);
    }
    previous_acceleration_ = o.acceleration;
    last_velocity_ = w;
    last_acceleration_ = w_a;
    ++observations_;
    return Status();
  }

  /// Peak |w_i| (rad/s) of joint i at the path's timing.
  [[nodiscard]] const Peak& need_velocity(int i) const noexcept { return need_velocity_[i]; }
  /// Peak |w_a,i| (rad/s^2) of joint i at the path's timing.
  [[nodiscard]] const Peak& need_acceleration(int i) const noexcept { return need_acceleration_[i]; }
  /// Peak |command velocity| (rad/s) sent to joint i.
  [[nodiscard]] const Peak& command_velocity(int i) const noexcept { return command_velocity_[i]; }
  /// Peak |command acceleration| (rad/s^2) of joint i.
  [[nodiscard]] const Peak& command_acceleration(int i) const noexcept { return command_acceleration_[i]; }
  /// Peak |command jerk| (rad/s^3) of joint i (difference of accelerations over the period).
  [[nodiscard]] const Peak& command_jerk(int i) const noexcept { return command_jerk_[i]; }
  /// Smallest distance (rad) of joint i to its nearer position limit (+inf before any cycle).
  [[nodiscard]] const Peak& margin(int i) const noexcept { return margin_[i]; }
  /// Smallest singular value of J (+inf before any cycle).
  [[nodiscard]] const Peak& min_singular_value() const noexcept { return singular_; }
  /// Largest max_i(|w_i| / V_i, sqrt(|w_a,i| / A_i)): the slow-down the path asks for.
  [[nodiscard]] const Peak& need() const noexcept { return need_; }
  /// The speed factor the path needs (see the file comment), in (0, 1].
  [[nodiscard]] Scalar speed_factor_needed() const noexcept {
    return need_.value > Scalar(1) ? Scalar(1) / need_.value : Scalar(1);
  }
  /// The first problem in path time (problem None: none).
  [[nodiscard]] const PathProblemAt<Scalar>& first_problem() const noexcept { return first_; }
  /// w (rad/s) of the last observation: each joint's velocity at the path's timing.
  [[nodiscard]] const JointVector& last_velocity_need() const noexcept { return last_velocity_; }
  /// w_a (rad/s^2) of the last observation.
  [[nodiscard]] const JointVector& last_acceleration_need() const noexcept { return last_acceleration_; }
  /// Observations since reset().
  [[nodiscard]] long observations() const noexcept { return observations_; }

 private:
  void set_first(PathProblem p, int joint, const Observation& o, Scalar value, Scalar limit) noexcept {
    first_.problem = p;
    first_.joint = joint;
    first_.tau = o.tau;
    first_.index = o.path.index;
    first_.region = o.path.region;
    first_.value = value;
    first_.limit = limit;
  }

  static constexpr std::size_t kDofs = static_cast<std::size_t>(Dofs);
  const Chain<Dofs, Scalar>& chain_;
  JointLimits<Dofs, Scalar> limits_{};
  PathCheckConfig<Scalar> config_{};
  Peak need_velocity_[kDofs] = {};
  Peak need_acceleration_[kDofs] = {};
  Peak command_velocity_[kDofs] = {};
  Peak command_acceleration_[kDofs] = {};
  Peak command_jerk_[kDofs] = {};
  Peak margin_[kDofs] = {};
  Peak singular_{};
  Peak need_{};
  PathProblemAt<Scalar> first_{};
  JointVector previous_acceleration_ = JointVector::Zero();
  JointVector last_velocity_ = JointVector::Zero();
  JointVector last_acceleration_ = JointVector::Zero();
  long observations_ = 0;
};

}  // namespace spb
