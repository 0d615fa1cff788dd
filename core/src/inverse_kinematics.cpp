// Damped least-squares position inverse kinematics (see inverse_kinematics.hpp), compiled
// with the shipping flags for the LWA4D in double and float.

#include "spb/inverse_kinematics.hpp"

#include <cmath>

#include "spb/damped_pseudo_inverse.hpp"
#include "spb/quaternion.hpp"

namespace spb {

namespace {

template <int Dofs, class Scalar>
Status check_inputs(const Pose<Scalar>& target, const Eigen::Matrix<Scalar, Dofs, 1>& seed,
                    const Eigen::Matrix<Scalar, Dofs, 1>& nominal, const JointLimits<Dofs, Scalar>& limits,
                    const InverseKinematicsConfig<Dofs, Scalar>& config) noexcept {
  using std::abs;
  using std::isfinite;
  if (!target.x.allFinite() || !target.q.coeffs().allFinite() || !seed.allFinite() || !nominal.allFinite() ||
      !limits.lower.allFinite() || !limits.upper.allFinite() || !config.max_step.allFinite() ||
      !isfinite(config.gain) || !isfinite(config.nullspace_gain) || !isfinite(config.s_min) ||
      !isfinite(config.tolerance)) {
    return Status(Error::NonFinite);
  }
  if (abs(target.q.norm() - Scalar(1)) > Scalar(1e-3)) return Status(Error::NotUnitQuaternion);
  if (!(config.gain > Scalar(0)) || config.gain > Scalar(1) || config.nullspace_gain < Scalar(0) ||
      config.nullspace_gain > Scalar(1) || !(config.s_min > Scalar(0)) || config.tolerance < Scalar(0) ||
      config.max_iterations < 0 || !(config.max_step.minCoeff() > Scalar(0))) {
    return Status(Error::InvalidArgument);
  }
  for (int i = 0; i < Dofs; ++i) {
    if (!(limits.lower(i) < limits.upper(i))) return Status(Error::InfeasibleLimits, i);
    if (seed(i) < limits.lower(i) || seed(i) > limits.upper(i)) return Status(Error::JointLimit, i);
  }
  return Status();
}

}  // namespace

template <int Dofs, class Scalar>
Status inverse_kinematics(const Chain<Dofs, Scalar>& chain, const Pose<Scalar>& target,
                          const Eigen::Matrix<Scalar, Dofs, 1>& seed,
                          const Eigen::Matrix<Scalar, Dofs, 1>& nominal,
                          const JointLimits<Dofs, Scalar>& limits,
                          const InverseKinematicsConfig<Dofs, Scalar>& config,
                          InverseKinematicsSolution<Dofs, Scalar>& out) noexcept {
  using JointVector = Eigen::Matrix<Scalar, Dofs, 1>;
  using Vector6 = Eigen::Matrix<Scalar, 6, 1>;
  out = InverseKinematicsSolution<Dofs, Scalar>{};
  out.phi = seed;
  if (const Status s = check_inputs(target, seed, nominal, limits, config); !s.ok()) return s;
  const Eigen::Quaternion<Scalar> q_t(target.q.coeffs() / target.q.norm());
  DampedPseudoInverse<Dofs, Scalar> pinv;
  typename Chain<Dofs, Scalar>::Jacobian j;
  Pose<Scalar> pose;
  JointVector phi = seed;
  for (int k = 0;; ++k) {
    chain.kinematics(phi, pose, j);
    if (const Status s = pinv.compute(j, config.s_min); !s.ok()) return s;
    Vector6 e;
    e.template head<3>() = pose.x - target.x;
    e.template tail<3>() = rotation_vector<Scalar>(pose.q * q_t.conjugate());
    out.phi = phi;
    out.position_error = e.template head<3>().norm();
    out.orientation_error = e.template tail<3>().norm();
    out.min_singular_value = pinv.singular_values()(5);
    out.iterations = k;
    out.converged = out.position_error < config.tolerance && out.orientation_error < config.tolerance;
    if (out.converged || k == config.max_iterations) return Status();
    const auto& j_plus = pinv.matrix();
    const JointVector offset = phi - nominal;
    JointVector delta = j_plus * (-config.gain * e);
    delta.noalias() -= config.nullspace_gain * (offset - j_plus * (j * offset));
    if (!delta.allFinite()) return Status(Error::NonFinite);
    Scalar scale = Scalar(1);
    for (int i = 0; i < Dofs; ++i) {
      const Scalar m = std::abs(delta(i));
      if (m * scale > config.max_step(i)) scale = config.max_step(i) / m;
    }
    phi += scale * delta;
    phi = phi.cwiseMax(limits.lower).cwiseMin(limits.upper);
  }
}

template Status inverse_kinematics<kLwa4dDofs, double>(
    const Chain<kLwa4dDofs, double>&, const Pose<double>&, const Eigen::Matrix<double, kLwa4dDofs, 1>&,
    const Eigen::Matrix<double, kLwa4dDofs, 1>&, const JointLimits<kLwa4dDofs, double>&,
    const InverseKinematicsConfig<kLwa4dDofs, double>&, InverseKinematicsSolution<kLwa4dDofs, double>&) noexcept;
template Status inverse_kinematics<kLwa4dDofs, float>(
    const Chain<kLwa4dDofs, float>&, const Pose<float>&, const Eigen::Matrix<float, kLwa4dDofs, 1>&,
    const Eigen::Matrix<float, kLwa4dDofs, 1>&, const JointLimits<kLwa4dDofs, float>&,
    const InverseKinematicsConfig<kLwa4dDofs, float>&, InverseKinematicsSolution<kLwa4dDofs, float>&) noexcept;

}  // namespace spb
