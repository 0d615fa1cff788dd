#pragma once
// Retiming of a workspace waypoint path (trajectory.hpp) so that an arm's joints can follow it:
// every joint within its velocity and acceleration limits all along the path, as tight as those
// limits allow, with the path's geometry kept (waypoints never move; the same lines, constant
// rotation axes and blends around the same waypoints).
//
// Model. The arm tracks the reference with the damped least-squares workspace controller
// (workspace_controller.hpp) from the given start configuration, without its null-space term
// (k_phi = 0: that pull does not scale with the timing) and without its velocity limit (so the
// need is measured, not hidden); the joint velocity is the controller's command, J+ (twist -
// k_x e), the joint acceleration its difference over one period. Each sample's need is
//   r = max_i max(|phi'_i| / V_i, sqrt(|phi''_i| / A_i))
// (under a uniform slow-down by f, velocities divide by f and accelerations by f^2, so r is
// the slow-down that sample asks for) and is charged to the segment it lies on, a blend sample
// to both segments it joins.
//
// Search. Segment k (waypoint k to k+1) has a time-scale factor f_k: its duration is f_k times
// the given one, and blend j's time is tb_j min(f_(j-1), f_j), so blend windows that did not
// overlap still do not. Each iteration simulates the path and sets f_k <- f_k R_k / target,
// R_k the segment's largest need (change per iteration within [1/4, 4]); it stops when every
// need is at most 1 and every segment's need within [kTightShare target, 1]. If iterations run
// out, every factor is raised by the largest need until the whole path holds. No heap; O(n +
// samples) per iteration, a bounded number of iterations.

#include <Eigen/Core>
#include <cstddef>
#include <span>

#include "spb/chain.hpp"
#include "spb/lwa4d.hpp"
#include "spb/result.hpp"
#include "spb/trajectory.hpp"
#include "spb/workspace_controller.hpp"

namespace spb {

/// Parameters of JointRetiming; the defaults are valid.
template <class Scalar>
struct JointRetimingConfig {
  /// Controller gains and the simulation period (s); k_phi is ignored (see the file comment).
  WorkspaceControllerConfig<Scalar> controller{};
  Scalar target = Scalar(0.97);  ///< need each segment is scaled to, in (0, 1]
  int max_iterations = 40;       ///< search iterations (>= 1)
};

/// Where the retimed path comes closest to the joint limits.
template <class Scalar>
struct JointRetimingReport {
  Scalar velocity_share{};      ///< largest |phi'_i| / V_i along the path
  Scalar acceleration_share{};  ///< largest |phi''_i| / A_i along the path
  int velocity_joint = -1;      ///< joint of velocity_share
  int acceleration_joint = -1;  ///< joint of acceleration_share
  Scalar velocity_time{};       ///< time of velocity_share in the retimed path (s)
  Scalar acceleration_time{};   ///< time of acceleration_share in the retimed path (s)
  Scalar max_position_error{};  ///< largest tracking error |x - x_r| of the model (m)
  Scalar duration{};            ///< t_n - t_0 of the retimed path (s)
  /// t_n - t_0 of the given path with every segment scaled by one factor, its largest need /
  /// target (s): the duration a uniform speed factor gives for the same largest need.
  Scalar uniform_duration{};
  int iterations = 0;           ///< simulations run
};

/// Retimes waypoint paths for a Dofs-joint chain; holds the trajectory and work arrays
/// (allocate it statically or as a member). Instantiated for Capacity =
/// kDefaultTrajectoryCapacity and the LWA4D (7 joints) in double and float.
template <int Capacity, int Dofs, class Scalar = double>
class JointRetiming {
 public:
  using JointVector = Eigen::Matrix<Scalar, Dofs, 1>;

  /// Writes out[0..n) = `waypoints` (a valid timed path) with new t and tb (t_0 kept) such
  /// that the chain, tracking it from `start` (rad, the configuration at the first waypoint),
  /// keeps |phi'_i| <= limits.velocity(i) and |phi''_i| <= acceleration(i) (rad/s, rad/s^2)
  /// at every simulated period. Errors: the trajectory's (TooFewWaypoints, CapacityExceeded,
  /// NonFinite, NotUnitQuaternion, NonPositiveBlend, NonIncreasingTime, BlendOverlap: index =
  /// waypoint), NonFinite (start, limits, acceleration or config; index -1), InvalidArgument
  /// (config outside its domain, out too small), InfeasibleLimits (a limit <= 0: index = joint;
  /// no timing found: -1), JointLimit (the path drives a joint into its position limit: index =
  /// the waypoint the segment or blend belongs to). No heap.
  Status retime(const Chain<Dofs, Scalar>& chain, std::span<const Waypoint<Scalar>> waypoints,
                const JointVector& start, const JointLimits<Dofs, Scalar>& limits,
                const JointVector& acceleration, const JointRetimingConfig<Scalar>& config,
                std::span<Waypoint<Scalar>> out) noexcept;

  /// How close the last successful retime() came to the limits.
  [[nodiscard]] const JointRetimingReport<Scalar>& report() const noexcept { return report_; }

  /// Share of a segment's need below which retime() keeps searching (see the file comment).
  static constexpr Scalar kTightShare = Scalar(0.97);

 private:
  Status simulate(const Chain<Dofs, Scalar>& chain, const JointVector& start,
                  const JointLimits<Dofs, Scalar>& limits, const JointVector& acceleration,
                  const JointRetimingConfig<Scalar>& config) noexcept;
  void apply(std::span<const Waypoint<Scalar>> waypoints, int n) noexcept;

  Trajectory<Capacity, Scalar> trajectory_;
  static constexpr std::size_t kStorage = static_cast<std::size_t>(Capacity);
  Waypoint<Scalar> work_[kStorage] = {};
  Scalar factor_[kStorage] = {};
  Scalar need_[kStorage] = {};
  int count_ = 0;
  JointRetimingReport<Scalar> report_{};
};

extern template class JointRetiming<kDefaultTrajectoryCapacity, kLwa4dDofs, double>;
extern template class JointRetiming<kDefaultTrajectoryCapacity, kLwa4dDofs, float>;

}  // namespace spb
