#pragma once
// Position inverse kinematics of a serial chain (chain.hpp): joint angles whose tool pose is a
// target pose, by damped least-squares iterations with the redundancy resolved toward a
// nominal configuration. Iteration k, with the pose error of the workspace controller
// (workspace_controller.hpp) e = [x - x_t; rotation_vector(q (x) q_t*)] at phi_k:
//
//   delta = -gain J+ e - nullspace_gain (I - J+ J)(phi_k - phi0)
//   delta *= min(1, min_i max_step_i / |delta_i|)           (direction kept)
//   phi_(k+1) = phi_k + delta, each joint clamped to [lower_i, upper_i]
//
// J+ is the damped pseudo-inverse (eq. 32, damped_pseudo_inverse.hpp), so the iteration stays
// bounded through singularities. It stops at the first iterate whose position error and
// rotation angle are both below tolerance (converged) or after max_iterations; a target out of
// reach is not an error, the solution reports the remaining error. With gain = k_x T,
// nullspace_gain = k_phi T and max_step = velocity limit * T this is exactly the workspace
// controller run on a stationary reference at period T. Fixed-size, no heap, no exceptions.

#include <Eigen/Core>
#include <type_traits>

#include "spb/chain.hpp"
#include "spb/lwa4d.hpp"
#include "spb/result.hpp"

namespace spb {

/// Parameters of inverse_kinematics(); the defaults are valid (full damped least-squares steps
/// of at most 0.2 rad per joint).
template <int Dofs, class Scalar>
struct InverseKinematicsConfig {
  using JointVector = Eigen::Matrix<Scalar, Dofs, 1>;
  Scalar gain = Scalar(1);              ///< share of the least-squares step taken, in (0, 1]
  Scalar nullspace_gain = Scalar(0.1);  ///< share of the null-space offset removed, in [0, 1]
  Scalar s_min = Scalar(0.01);          ///< damping threshold of eq. 32 (> 0)
  JointVector max_step = JointVector::Constant(Scalar(0.2));  ///< largest |delta_i| (rad, > 0)
  /// Position (m) and rotation angle (rad) errors below which it stops (>= 0; 0: never).
  Scalar tolerance = std::is_same_v<Scalar, float> ? Scalar(2e-6) : Scalar(1e-10);
  int max_iterations = 500;             ///< iterations at most (>= 0)
};

/// Result of inverse_kinematics().
template <int Dofs, class Scalar>
struct InverseKinematicsSolution {
  Eigen::Matrix<Scalar, Dofs, 1> phi = Eigen::Matrix<Scalar, Dofs, 1>::Zero();  ///< joint angles (rad)
  Scalar position_error{};     ///< |x(phi) - x_target| (m)
  Scalar orientation_error{};  ///< rotation angle between q(phi) and q_target (rad)
  Scalar min_singular_value{}; ///< smallest singular value of J at phi
  int iterations = 0;          ///< iterations done (steps taken)
  bool converged = false;      ///< both errors below tolerance at phi
};

/// Joint angles whose tool pose is `target` (world), iterating from `seed` with the null space
/// toward `nominal` within `limits` (position only; see the file comment). Errors: NonFinite
/// (a NaN/inf in target, seed, nominal, limits or config, or in an iterate; index -1),
/// NotUnitQuaternion (| |target.q| - 1 | > 1e-3), InvalidArgument (a config value outside its
/// domain), InfeasibleLimits (lower >= upper, index = joint), JointLimit (seed outside the
/// limits, index = joint). On error out.phi is the seed. No heap; bounded work
/// (max_iterations FK + Jacobian + pseudo-inverse). Instantiated for the LWA4D (7 joints) in
/// double and float.
template <int Dofs, class Scalar>
Status inverse_kinematics(const Chain<Dofs, Scalar>& chain, const Pose<Scalar>& target,
                          const Eigen::Matrix<Scalar, Dofs, 1>& seed,
                          const Eigen::Matrix<Scalar, Dofs, 1>& nominal,
                          const JointLimits<Dofs, Scalar>& limits,
                          const InverseKinematicsConfig<Dofs, Scalar>& config,
                          InverseKinematicsSolution<Dofs, Scalar>& out) noexcept;

extern template Status inverse_kinematics<kLwa4dDofs, double>(
    const Chain<kLwa4dDofs, double>&, const Pose<double>&, const Eigen::Matrix<double, kLwa4dDofs, 1>&,
    const Eigen::Matrix<double, kLwa4dDofs, 1>&, const JointLimits<kLwa4dDofs, double>&,
    const InverseKinematicsConfig<kLwa4dDofs, double>&, InverseKinematicsSolution<kLwa4dDofs, double>&) noexcept;
extern template Status inverse_kinematics<kLwa4dDofs, float>(
    const Chain<kLwa4dDofs, float>&, const Pose<float>&, const Eigen::Matrix<float, kLwa4dDofs, 1>&,
    const Eigen::Matrix<float, kLwa4dDofs, 1>&, const JointLimits<kLwa4dDofs, float>&,
    const InverseKinematicsConfig<kLwa4dDofs, float>&, InverseKinematicsSolution<kLwa4dDofs, float>&) noexcept;

}  // namespace spb
