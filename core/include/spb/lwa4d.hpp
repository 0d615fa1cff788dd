#pragma once
// Built-in model of the 7-DOF Schunk LWA4D arm (2015 geometry of the public ROS description
// schunk_description lwa4d.urdf.xacro), as standard DH rows (see chain.hpp).
//
// Sign convention: every joint turns positively about its +z DH axis. The factory URDF uses
// the opposite sign on joints 1-5 (indices 0-4): phi_spb[i] = -phi_urdf[i] for i = 0..4,
// phi_spb[i] = phi_urdf[i] for i = 5, 6. At phi = 0 the arm points straight up (+z world).
// World frame = the mounting flange of the podest (0.14 m podest + 0.24 m to joint 2).
// Tool frame = the flange of joint 7 (0.0824 m past the wrist centre), no tool attached.

#include <array>
#include <numbers>

#include "spb/chain.hpp"

namespace spb {

/// Joints of the LWA4D.
inline constexpr int kLwa4dDofs = 7;

/// The LWA4D kinematic chain: d = [0.38, 0, 0.328, 0, 0.323, 0, 0.0824] m, a = 0,
/// alpha = [-pi/2, pi/2, -pi/2, pi/2, -pi/2, pi/2, 0], no offsets.
template <class Scalar = double>
[[nodiscard]] Chain<kLwa4dDofs, Scalar> lwa4d_chain() noexcept {
  constexpr Scalar h = std::numbers::pi_v<Scalar> / Scalar(2);
  const DhTable<kLwa4dDofs, Scalar> rows{{
      {Scalar(0), -h, Scalar(0.38), Scalar(0)},
      {Scalar(0), h, Scalar(0), Scalar(0)},
      {Scalar(0), -h, Scalar(0.328), Scalar(0)},
      {Scalar(0), h, Scalar(0), Scalar(0)},
      {Scalar(0), -h, Scalar(0.323), Scalar(0)},
      {Scalar(0), h, Scalar(0), Scalar(0)},
      {Scalar(0), Scalar(0), Scalar(0.0824), Scalar(0)},
  }};
  return Chain<kLwa4dDofs, Scalar>(rows);
}

/// Safety margin (rad) subtracted from each hard position limit, as in the ROS description.
inline constexpr double kLwa4dLimitMargin = 0.02;

/// Time the jerk limit of lwa4d_limits() takes to build up each joint's full acceleration (s):
/// spb's stated default, not a Schunk figure (the PRL+ datasheets give no jerk limit).
inline constexpr double kLwa4dJerkTime = 0.05;

/// LWA4D joint limits: position +-(3.14, 2.14, 3.14, 2.18, 3.14, 2.09, 2.96) rad minus
/// kLwa4dLimitMargin, velocity (0.436, 0.436, 0.419, 0.419, 0.436, 1.257, 1.257) rad/s,
/// acceleration (2.79, 2.79, 2.65, 2.65, 2.79, 8.73, 8.73) rad/s^2 (Schunk's public ROS
/// description, ipa320/schunk_robots schunk_lwa4d/config/arm_cartesian_controller.yaml, "taken
/// from MTS"), jerk = acceleration / kLwa4dJerkTime (55.8 ... 174.6 rad/s^3).
template <class Scalar = double>
[[nodiscard]] JointLimits<kLwa4dDofs, Scalar> lwa4d_limits() noexcept {
  JointLimits<kLwa4dDofs, Scalar> l;
  const Scalar m = static_cast<Scalar>(kLwa4dLimitMargin);
  l.upper << Scalar(3.14) - m, Scalar(2.14) - m, Scalar(3.14) - m, Scalar(2.18) - m,
      Scalar(3.14) - m, Scalar(2.09) - m, Scalar(2.96) - m;
  l.lower = -l.upper;
  l.velocity << Scalar(0.436), Scalar(0.436), Scalar(0.419), Scalar(0.419), Scalar(0.436),
      Scalar(1.257), Scalar(1.257);
  l.acceleration << Scalar(2.79), Scalar(2.79), Scalar(2.65), Scalar(2.65), Scalar(2.79), Scalar(8.73),
      Scalar(8.73);
  l.jerk = l.acceleration / static_cast<Scalar>(kLwa4dJerkTime);
  return l;
}

/// A nominal, well-conditioned LWA4D configuration (rad): elbow and wrist bent so that the
/// flange points forward-down in front of the base. Null-space target of the built-in tasks.
template <class Scalar = double>
[[nodiscard]] Eigen::Matrix<Scalar, kLwa4dDofs, 1> lwa4d_nominal() noexcept {
  Eigen::Matrix<Scalar, kLwa4dDofs, 1> phi;
  phi << Scalar(0), Scalar(0.6), Scalar(0), Scalar(1.2), Scalar(0), Scalar(0.9), Scalar(0);
  return phi;
}

}  // namespace spb
