#pragma once
// Limits of a chain's joints: position (rad), velocity (rad/s), acceleration (rad/s^2) and
// jerk (rad/s^3). The tracking cycle (tracking_cycle.hpp) keeps every joint command within all
// four; the workspace controller's own limiting (workspace_controller.hpp) uses position and
// velocity only.

#include <Eigen/Core>
#include <cmath>

#include "spb/result.hpp"

namespace spb {

/// Per-joint limits. Invariant (validate()): lower < upper and velocity, acceleration and jerk
/// > 0, all finite.
template <int Dofs, class Scalar>
struct JointLimits {
  using Vector = Eigen::Matrix<Scalar, Dofs, 1>;
  Vector lower = Vector::Constant(Scalar(-3));        ///< rad
  Vector upper = Vector::Constant(Scalar(3));         ///< rad
  Vector velocity = Vector::Constant(Scalar(1));      ///< rad/s
  Vector acceleration = Vector::Constant(Scalar(2));  ///< rad/s^2
  Vector jerk = Vector::Constant(Scalar(40));         ///< rad/s^3

  /// Errors: NonFinite (any entry), InfeasibleLimits (lower >= upper or a velocity,
  /// acceleration or jerk <= 0; index = joint).
  [[nodiscard]] Status validate() const noexcept {
    if (!lower.allFinite() || !upper.allFinite() || !velocity.allFinite() || !acceleration.allFinite() ||
        !jerk.allFinite()) {
      return Status(Error::NonFinite);
    }
    for (int i = 0; i < Dofs; ++i) {
      if (!(lower(i) < upper(i)) || !(velocity(i) > Scalar(0)) || !(acceleration(i) > Scalar(0)) ||
          !(jerk(i) > Scalar(0))) {
        return Status(Error::InfeasibleLimits, i);
      }
    }
    return Status();
  }
};

}  // namespace spb
