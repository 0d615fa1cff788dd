#pragma once
// Serial kinematic chain of revolute joints described by standard (distal) Denavit-Hartenberg
// parameters: forward kinematics (tool pose) and the geometric Jacobian, both in the world
// frame. Fixed-size Eigen, no heap, real-time safe.
//
// Convention (standard DH, Craig's "distal" form, as in Spong/Siciliano):
//   T_world_tool = base * A_1(phi_1) * ... * A_n(phi_n) * tool,
//   A_i(phi) = Rz(phi + offset_i) * Tz(d_i) * Tx(a_i) * Rx(alpha_i).
// Joint i rotates about the z axis of frame i-1 (frame 0 = base), positive by the right-hand
// rule. Lengths in m, angles in rad.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstddef>

#include "spb/joint_limits.hpp"

namespace spb {

/// Standard DH parameters of one revolute joint: a and d in m, alpha and offset in rad.
template <class Scalar>
struct DhJoint {
  Scalar a{};       ///< link length along x_i (m)
  Scalar alpha{};   ///< link twist about x_i (rad)
  Scalar d{};       ///< link offset along z_(i-1) (m)
  Scalar offset{};  ///< joint angle offset added to phi_i (rad)
};

/// The DH rows of a Dofs-joint chain, joint 1 first.
template <int Dofs, class Scalar>
using DhTable = std::array<DhJoint<Scalar>, static_cast<std::size_t>(Dofs)>;

/// Tool pose in the world frame: position (m) and unit Hamilton quaternion (tool in world).
template <class Scalar>
struct Pose {
  Eigen::Matrix<Scalar, 3, 1> x = Eigen::Matrix<Scalar, 3, 1>::Zero();
  Eigen::Quaternion<Scalar> q = Eigen::Quaternion<Scalar>::Identity();
};

/// Rigid transform stored as rotation matrix and translation (world <- local).
template <class Scalar>
struct Frame {
  Eigen::Matrix<Scalar, 3, 3> rotation = Eigen::Matrix<Scalar, 3, 3>::Identity();
  Eigen::Matrix<Scalar, 3, 1> translation = Eigen::Matrix<Scalar, 3, 1>::Zero();
};

/// A serial chain of Dofs revolute joints (standard DH, see the file comment) with a fixed
/// base frame (world <- frame 0) and tool frame (frame n <- tool).
template <int Dofs, class Scalar = double>
class Chain {
 public:
  static_assert(Dofs >= 1, "a chain needs at least one joint");
  using JointVector = Eigen::Matrix<Scalar, Dofs, 1>;
  /// Rows 0-2: linear velocity of the tool point (m/s per rad/s); rows 3-5: angular velocity
  /// (rad/s per rad/s); both in the world frame.
  using Jacobian = Eigen::Matrix<Scalar, 6, Dofs>;
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  using Matrix3 = Eigen::Matrix<Scalar, 3, 3>;

  /// Chain from DH rows; base and tool default to identity.
  explicit Chain(const DhTable<Dofs, Scalar>& joints,
                           const Frame<Scalar>& base = {}, const Frame<Scalar>& tool = {}) noexcept
      : joints_(joints), base_(base), tool_(tool) {
    using std::cos;
    using std::sin;
    for (std::size_t k = 0; k < joints_.size(); ++k) {
      cos_alpha_[k] = cos(joints_[k].alpha);
      sin_alpha_[k] = sin(joints_[k].alpha);
    }
  }

  /// The DH row of joint i (0-based).
  [[nodiscard]] const DhJoint<Scalar>& joint(int i) const noexcept {
    return joints_[static_cast<std::size_t>(i)];
  }
  /// World <- frame 0.
  [[nodiscard]] const Frame<Scalar>& base() const noexcept { return base_; }
  /// Frame n <- tool.
  [[nodiscard]] const Frame<Scalar>& tool() const noexcept { return tool_; }

  /// Tool pose in the world frame at joint angles phi (rad). Real-time safe. Non-finite
  /// phi gives a non-finite pose (callers check; WorkspaceController does).
  [[nodiscard]] Pose<Scalar> forward_kinematics(const JointVector& phi) const noexcept {
    Frame<Scalar> f = base_;
    for (int i = 0; i < Dofs; ++i) f = compose(f, link(i, phi(i)));
    return to_pose(compose(f, tool_));
  }

  /// Geometric Jacobian of the tool point at phi, world frame (see Jacobian). Real-time safe.
  [[nodiscard]] Jacobian jacobian(const JointVector& phi) const noexcept {
    Pose<Scalar> pose;
    Jacobian j;
    kinematics(phi, pose, j);
    return j;
  }

  /// Forward kinematics and Jacobian in one pass (cheaper than both calls). Real-time safe.
  void kinematics(const JointVector& phi, Pose<Scalar>& pose, Jacobian& j) const noexcept;

 private:
  static Frame<Scalar> compose(const Frame<Scalar>& a, const Frame<Scalar>& b) noexcept {
    Frame<Scalar> r;
    r.rotation = a.rotation * b.rotation;
    r.translation = a.translation + a.rotation * b.translation;
    return r;
  }

  static Pose<Scalar> to_pose(const Frame<Scalar>& f) noexcept {
    Pose<Scalar> p;
    p.x = f.translation;
    p.q = Eigen::Quaternion<Scalar>(f.rotation);
    p.q.normalize();
    return p;
  }

  Frame<Scalar> link(int i, Scalar phi) const noexcept {
    const auto k = static_cast<std::size_t>(i);
    const DhJoint<Scalar>& dh = joints_[k];
    using std::cos;
    using std::sin;
    const Scalar ct = cos(phi + dh.offset);
    const Scalar st = sin(phi + dh.offset);
    const Scalar ca = cos_alpha_[k];
    const Scalar sa = sin_alpha_[k];
    Frame<Scalar> f;
    f.rotation << ct, -st * ca, st * sa,
                  st, ct * ca, -ct * sa,
                  Scalar(0), sa, ca;
    f.translation << dh.a * ct, dh.a * st, dh.d;
    return f;
  }

  DhTable<Dofs, Scalar> joints_;
  Frame<Scalar> base_;
  Frame<Scalar> tool_;
  // cos and sin of each joint's constant alpha, computed once here instead of every call.
  std::array<Scalar, static_cast<std::size_t>(Dofs)> cos_alpha_{};
  std::array<Scalar, static_cast<std::size_t>(Dofs)> sin_alpha_{};
};

template <int Dofs, class Scalar>
void Chain<Dofs, Scalar>::kinematics(const JointVector& phi, Pose<Scalar>& pose, Jacobian& j) const noexcept {
  std::array<Vector3, static_cast<std::size_t>(Dofs)> axis;
  std::array<Vector3, static_cast<std::size_t>(Dofs)> origin;
  Frame<Scalar> f = base_;
  for (int i = 0; i < Dofs; ++i) {
    const auto k = static_cast<std::size_t>(i);
    axis[k] = f.rotation.col(2);
    origin[k] = f.translation;
    f = compose(f, link(i, phi(i)));
  }
  f = compose(f, tool_);
  for (int i = 0; i < Dofs; ++i) {
    const auto k = static_cast<std::size_t>(i);
    j.template block<3, 1>(0, i) = axis[k].cross(f.translation - origin[k]);
    j.template block<3, 1>(3, i) = axis[k];
  }
  pose = to_pose(f);
}

/// The LWA4D (7 joints) instantiations are compiled once in core/src/control.cpp.
extern template class Chain<7, double>;
extern template class Chain<7, float>;

}  // namespace spb
