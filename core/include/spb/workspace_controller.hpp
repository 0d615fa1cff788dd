#pragma once
// Workspace controller (the paper's Sect. V-C, eqs. 33-34 with the NOTES.md corrections):
// turns a pose/twist reference and measured joint angles into a joint velocity command.
//
//   phi_r' = J+ ([v_r; omega_r] - k_x e) - k_phi (I - J+ J)(phi - phi0)
//
// J+ is the damped pseudo-inverse (eq. 32, damped_pseudo_inverse.hpp) of the geometric
// Jacobian (chain.hpp, world frame). The null-space sign is the corrected one (NOTES 1): it
// pulls phi toward the nominal phi0. The pose error is (NOTES 11)
//
//   e = [x - x_r;  rotation_vector(q (x) q_r*)]     (m; rad, world frame)
//
// where rotation_vector (quaternion.hpp) is angle * axis of the shortest rotation, i.e.
// 2 ln(q (x) q_r*), not the paper's half angle ln(q (x) q_r*). For small errors e' = [v - v_r;
// omega - omega_r], so the single gain k_x (1/s) gives the same time constant to the
// translation and the rotation error.
//
// After eq. 34 (unless Config::limit_command is false: the tracking cycle, tracking_cycle.hpp,
// keeps the limits itself by slowing along the path) the command is limited, in this order:
//  1. velocity: if any |phi_r'_i| > limit_i the whole vector is scaled by one factor in
//     (0, 1) (direction kept) and Command::velocity_scaled is set;
//  2. position: each joint's command is clamped so that one period of it cannot carry the
//     joint past its limit, and a joint at or past a limit is never commanded deeper
//     (it may move back); Command::position_limited and the joint mask are set.
// A non-finite input or intermediate result returns Error::NonFinite with a zero command.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>

#include "spb/chain.hpp"
#include "spb/damped_pseudo_inverse.hpp"
#include "spb/quaternion.hpp"
#include "spb/result.hpp"
#include "spb/trajectory.hpp"

namespace spb {

/// Gains and limits of WorkspaceController; the defaults are valid and suit the LWA4D at 1 kHz.
template <class Scalar>
struct WorkspaceControllerConfig {
  Scalar k_x = Scalar(20);       ///< pose error gain (1/s), translation and rotation alike
  Scalar k_phi = Scalar(0.5);    ///< null-space gain toward the nominal configuration (1/s)
  Scalar s_min = Scalar(0.01);   ///< damping threshold of eq. 32 (the paper's LWA4 value)
  Scalar period = Scalar(0.001); ///< control period (s), used by the position limit
  bool limit_command = true;     ///< false: return eq. 34 unlimited (the caller limits it)
};

/// Damped least-squares workspace controller for a Dofs-joint chain (see the file comment).
/// Holds a reference to the chain, which must outlive it. No heap; step() is real-time safe.
template <int Dofs, class Scalar = double>
class WorkspaceController {
  static_assert(Dofs <= 32, "Command::limited_joints holds one bit per joint");

 public:
  using JointVector = Eigen::Matrix<Scalar, Dofs, 1>;
  using Vector6 = Eigen::Matrix<Scalar, 6, 1>;
  using Config = WorkspaceControllerConfig<Scalar>;
  using Limits = JointLimits<Dofs, Scalar>;

  /// Output of one control step.
  struct Command {
    JointVector velocity = JointVector::Zero();  ///< joint velocity command (rad/s)
    Pose<Scalar> pose;                           ///< measured tool pose (FK of phi), world
    Vector6 error = Vector6::Zero();  ///< e = [x - x_r (m); rotation vector (rad)], world
    Scalar position_error{};          ///< |x - x_r| (m)
    Scalar orientation_error{};       ///< rotation angle between q and q_r (rad)
    Scalar velocity_scale = Scalar(1);  ///< factor applied by the velocity limit (1: none)
    Scalar min_singular_value{};        ///< smallest singular value of J
    std::uint32_t limited_joints = 0;   ///< bit i set: joint i clamped by its position limit
    bool velocity_scaled = false;       ///< the whole vector was scaled by velocity_scale
    bool position_limited = false;      ///< at least one joint was clamped (limited_joints)
    bool damped = false;                ///< J had a singular value below s_min
  };

  /// Controller for `chain` with the default Config, default JointLimits (+-3 rad, 1 rad/s)
  /// and phi0 = 0; call configure() with the arm's real limits and nominal configuration.
  explicit WorkspaceController(const Chain<Dofs, Scalar>& chain) noexcept : chain_(chain) {
    static_cast<void>(configure(Config{}, Limits{}, JointVector::Zero()));
  }

  /// Sets gains, joint limits and the null-space target phi0 (rad). Errors: NonFinite,
  /// InvalidArgument (k_x < 0, k_phi < 0, s_min <= 0, period <= 0), InfeasibleLimits
  /// (JointLimits::validate(); index = joint). On error the previous configuration is kept.
  Status configure(const Config& config, const Limits& limits, const JointVector& nominal) noexcept;

  [[nodiscard]] const Config& config() const noexcept { return config_; }
  [[nodiscard]] const Limits& limits() const noexcept { return limits_; }
  [[nodiscard]] const JointVector& nominal() const noexcept { return nominal_; }
  /// The damped pseudo-inverse J+ (Dofs x 6) of the last successful step().
  [[nodiscard]] const Eigen::Matrix<Scalar, Dofs, 6>& pseudo_inverse() const noexcept { return pinv_.matrix(); }

  /// One control step: reference `ref` (pose, v, omega; world) and measured joint angles
  /// `phi` (rad) give `out` (see Command). Errors: NonFinite (a NaN/inf in ref or phi or in
  /// the result; out.velocity is then zero), NotUnitQuaternion (|ref.q| off 1 by > 1e-3;
  /// zero command). Real-time safe, no heap.
  Status step(const Sample<Scalar>& ref, const JointVector& phi, Command& out) noexcept;

 private:
  static Status fail(Command& out, Status s) noexcept {
    out.velocity.setZero();
    return s;
  }

  const Chain<Dofs, Scalar>& chain_;
  DampedPseudoInverse<Dofs, Scalar> pinv_;
  Config config_{};
  Limits limits_{};
  JointVector nominal_ = JointVector::Zero();
};

template <int Dofs, class Scalar>
Status WorkspaceController<Dofs, Scalar>::configure(const Config& config, const Limits& limits, const JointVector& nominal) noexcept {
  using std::isfinite;
  if (!isfinite(config.k_x) || !isfinite(config.k_phi) || !isfinite(config.s_min) ||
      !isfinite(config.period) || !nominal.allFinite()) {
    return Status(Error::NonFinite);
  }
  if (config.k_x < Scalar(0) || config.k_phi < Scalar(0) || !(config.s_min > Scalar(0)) ||
      !(config.period > Scalar(0))) {
    return Status(Error::InvalidArgument);
  }
  if (const Status s = limits.validate(); !s.ok()) return s;
  config_ = config;
  limits_ = limits;
  nominal_ = nominal;
  return Status();
}

template <int Dofs, class Scalar>
Status WorkspaceController<Dofs, Scalar>::step(const Sample<Scalar>& ref, const JointVector& phi, Command& out) noexcept {
  out = Command{};
  if (!phi.allFinite() || !ref.x.allFinite() || !ref.q.coeffs().allFinite() ||
      !ref.v.allFinite() || !ref.omega.allFinite()) {
    return Status(Error::NonFinite);
  }
  using std::abs;
  const Scalar qn = ref.q.norm();
  if (abs(qn - Scalar(1)) > Scalar(1e-3)) return Status(Error::NotUnitQuaternion);
  const Eigen::Quaternion<Scalar> q_r(ref.q.coeffs() / qn);

  typename Chain<Dofs, Scalar>::Jacobian j;
  chain_.kinematics(phi, out.pose, j);
  if (const Status s = pinv_.compute(j, config_.s_min); !s.ok()) return fail(out, s);
  const Eigen::Matrix<Scalar, Dofs, 6>& j_plus = pinv_.matrix();
  out.min_singular_value = pinv_.singular_values()(5);
  out.damped = pinv_.damped();

  out.error.template head<3>() = out.pose.x - ref.x;
  out.error.template tail<3>() = rotation_vector<Scalar>(out.pose.q * q_r.conjugate());
  out.position_error = out.error.template head<3>().norm();
  out.orientation_error = out.error.template tail<3>().norm();

  Vector6 twist;
  twist << ref.v, ref.omega;
  const JointVector dphi = phi - nominal_;
  JointVector cmd = j_plus * (twist - config_.k_x * out.error);
  cmd.noalias() -= config_.k_phi * (dphi - j_plus * (j * dphi));
  if (!cmd.allFinite()) return fail(out, Status(Error::NonFinite));
  if (!config_.limit_command) {
    out.velocity = cmd;
    return Status();
  }

  Scalar scale = Scalar(1);
  for (int i = 0; i < Dofs; ++i) {
    const Scalar m = abs(cmd(i));
    if (m * scale > limits_.velocity(i)) scale = limits_.velocity(i) / m;
  }
  if (scale < Scalar(1)) {
    cmd *= scale;
    out.velocity_scale = scale;
    out.velocity_scaled = true;
  }

  for (int i = 0; i < Dofs; ++i) {
    const Scalar hi = std::max(Scalar(0), (limits_.upper(i) - phi(i)) / config_.period);
    const Scalar lo = std::min(Scalar(0), (limits_.lower(i) - phi(i)) / config_.period);
    if (cmd(i) > hi || cmd(i) < lo) {
      cmd(i) = cmd(i) > hi ? hi : lo;
      out.limited_joints |= std::uint32_t{1} << static_cast<unsigned>(i);
      out.position_limited = true;
    }
  }
  out.velocity = cmd;
  return Status();
}

/// A reference that holds `pose` at rest (zero twist and acceleration, Region::Hold, index 0),
/// for WorkspaceController::step(). Real-time safe.
template <class Scalar>
[[nodiscard]] Sample<Scalar> hold_reference(const Pose<Scalar>& pose) noexcept {
  return detail::rest_sample(pose.x, pose.q, Region::Hold, 0);
}

/// The LWA4D (7 joints) instantiations are compiled once in core/src/control.cpp.
extern template class WorkspaceController<7, double>;
extern template class WorkspaceController<7, float>;

}  // namespace spb
