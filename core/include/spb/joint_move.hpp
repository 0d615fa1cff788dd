#pragma once
// Synchronised joint-space point-to-point move, rest to rest, with velocity, acceleration and
// jerk bounded per joint (what industrial controllers call PTP or movej).
//
// Each joint i moving a distance D_i = |target_i - start_i| gets the minimum-time symmetric
// jerk-limited ("double S", seven-phase) profile for its bounds V_i, A_i, J_i (Biagiotti and
// Melchiorri, Trajectory Planning for Automatic Machines and Robots, Springer 2008, sect. 3.4,
// zero boundary velocities): jerk phases of Tj, an acceleration phase of Ta >= 2 Tj, a cruise of
// Tv, then the mirror image, T_i = 2 Ta + Tv:
//   V_i J_i >= A_i^2: Tj = A/J, Ta = Tj + V/A;  else Tj = sqrt(V/J), Ta = 2 Tj;  Tv = D/V - Ta
//   if Tv < 0 (V not reached), Tv = 0 and: D >= 2 A^3/J^2: Tj = A/J, Ta = Tj/2 + sqrt(Tj^2/4 + D/A)
//                                           else Tj = (D/(2J))^(1/3), Ta = 2 Tj.
// The move lasts T = max_i T_i, the slowest joint's minimum time, so it is time-optimal within
// the bounds (for the shared duration: no joint can finish sooner than T_i). Every other joint
// follows its own minimum-time profile stretched in time by k = T/T_i (phase durations times k,
// jerk divided by k^3), so it uses V_i/k, A_i/k^2, J_i/k^3 and all joints start and stop
// together. The jerk magnitude of each profile is recomputed from its phase durations and D_i,
// so the end position is exact. Sampling is closed-form, O(1). No heap, no exceptions.

#include <Eigen/Core>
#include <cstddef>

#include "spb/chain.hpp"
#include "spb/lwa4d.hpp"
#include "spb/result.hpp"

namespace spb {

/// Position, velocity and acceleration of every joint at one instant of a JointMove.
template <int Dofs, class Scalar>
struct JointMoveSample {
  Eigen::Matrix<Scalar, Dofs, 1> position = Eigen::Matrix<Scalar, Dofs, 1>::Zero();      ///< rad
  Eigen::Matrix<Scalar, Dofs, 1> velocity = Eigen::Matrix<Scalar, Dofs, 1>::Zero();      ///< rad/s
  Eigen::Matrix<Scalar, Dofs, 1> acceleration = Eigen::Matrix<Scalar, Dofs, 1>::Zero();  ///< rad/s^2
};

/// A planned synchronised rest-to-rest joint move (see the file comment). Default-constructed
/// or after a failed plan(): a zero-length move at the zero configuration.
template <int Dofs, class Scalar = double>
class JointMove {
 public:
  using JointVector = Eigen::Matrix<Scalar, Dofs, 1>;

  /// Plans the move from `start` to `target` (rad) within `limits` (position: target only;
  /// velocity, rad/s), `acceleration` (rad/s^2) and `jerk` (rad/s^3). A start outside the
  /// position limits is accepted (each joint moves monotonically toward its target). Errors,
  /// index = joint: NonFinite (a NaN/inf anywhere), InfeasibleLimits (lower >= upper, or a
  /// velocity, acceleration or jerk bound <= 0), JointLimit (target outside [lower, upper]).
  /// O(Dofs), no heap.
  Status plan(const JointVector& start, const JointVector& target, const JointLimits<Dofs, Scalar>& limits,
              const JointVector& acceleration, const JointVector& jerk) noexcept;

  /// Duration of the move (s): the slowest joint's minimum time; 0 when start == target.
  [[nodiscard]] Scalar duration() const noexcept { return duration_; }
  /// The start configuration (rad).
  [[nodiscard]] const JointVector& start() const noexcept { return start_; }
  /// The target configuration (rad).
  [[nodiscard]] const JointVector& target() const noexcept { return target_; }
  /// Index of the joint whose minimum time is the duration (-1 when nothing moves).
  [[nodiscard]] int slowest_joint() const noexcept { return slowest_; }

  /// The move at time t (s) since its start: start at rest for t <= 0 (and NaN), target at
  /// rest for t >= duration(). O(Dofs), real-time safe.
  [[nodiscard]] JointMoveSample<Dofs, Scalar> sample(Scalar t) const noexcept;

 private:
  // One joint's profile: distance and direction, phase durations, jerk magnitude.
  struct Profile {
    Scalar distance{};  // |target - start| (rad)
    Scalar sign{1};     // direction of motion
    Scalar tj{};        // jerk phase (s)
    Scalar ta{};        // acceleration phase (s), >= 2 tj
    Scalar tv{};        // cruise (s)
    Scalar jerk{};      // jerk magnitude (rad/s^3)
  };

  JointVector start_ = JointVector::Zero();
  JointVector target_ = JointVector::Zero();
  Profile profile_[static_cast<std::size_t>(Dofs)] = {};
  Scalar duration_{};
  int slowest_ = -1;
};

/// LWA4D acceleration bounds (rad/s^2) of a JointMove: lwa4d_limits().acceleration (Schunk's
/// figures; see lwa4d.hpp).
template <class Scalar = double>
[[nodiscard]] Eigen::Matrix<Scalar, kLwa4dDofs, 1> lwa4d_move_acceleration_limits() noexcept {
  return lwa4d_limits<Scalar>().acceleration;
}

/// LWA4D jerk bounds (rad/s^3) of a JointMove: lwa4d_limits().jerk (spb's stated default, see
/// lwa4d.hpp).
template <class Scalar = double>
[[nodiscard]] Eigen::Matrix<Scalar, kLwa4dDofs, 1> lwa4d_move_jerk_limits() noexcept {
  return lwa4d_limits<Scalar>().jerk;
}

/// The LWA4D (7 joints) instantiations are compiled once in core/src/joint_move.cpp.
extern template class JointMove<kLwa4dDofs, double>;
extern template class JointMove<kLwa4dDofs, float>;

}  // namespace spb
