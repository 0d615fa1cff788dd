#pragma once
// Damped (singularity-robust) pseudo-inverse of a 6xN Jacobian, the paper's eq. 32:
//   J+ = sum_i s_i / max(s_i^2, s_min^2) v_i u_i^T,   J = U S V^T.
// Computed without an SVD: with J J^T = U diag(s_i^2) U^T (a fixed-size 6x6 symmetric
// eigen-decomposition) and J^T u_i = s_i v_i,
//   J+ = J^T U diag(1 / max(s_i^2, s_min^2)) U^T,
// which is the same matrix term by term (including s_i = 0, whose term vanishes in both).
// Tests check it against Eigen's JacobiSVD to 1e-9 relative (double) on random,
// near-singular and rank-deficient J. Fixed-size, no heap, real-time safe.

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "spb/result.hpp"

namespace spb {

/// Damped pseudo-inverse of 6 x Cols matrices (eq. 32), with the singular values of the last
/// input. Real-time safe.
template <int Cols, class Scalar = double>
class DampedPseudoInverse {
 public:
  using Input = Eigen::Matrix<Scalar, 6, Cols>;
  using Output = Eigen::Matrix<Scalar, Cols, 6>;
  using SingularValues = Eigen::Matrix<Scalar, 6, 1>;

  /// Computes J+ of j with damping threshold s_min (> 0, same units as the singular values).
  /// Errors: InvalidArgument (s_min not > 0 or not finite), NonFinite (j or the result has a
  /// NaN/inf; the stored result is then zero).
  Status compute(const Input& j, Scalar s_min) noexcept {
    using std::isfinite;
    using std::sqrt;
    result_.setZero();
    singular_values_.setZero();
    damped_ = false;
    if (!(s_min > Scalar(0)) || !isfinite(s_min)) return Status(Error::InvalidArgument);
    if (!j.allFinite()) return Status(Error::NonFinite);
    const Eigen::Matrix<Scalar, 6, 6> jjt = j * j.transpose();
    solver_.compute(jjt, Eigen::ComputeEigenvectors);
    if (solver_.info() != Eigen::Success) return Status(Error::NonFinite);
    const Scalar s_min2 = s_min * s_min;
    Eigen::Matrix<Scalar, 6, 1> weight;
    for (int i = 0; i < 6; ++i) {
      const Scalar s2 = std::max(solver_.eigenvalues()(i), Scalar(0));
      singular_values_(5 - i) = sqrt(s2);
      if (s2 < s_min2) damped_ = true;
      weight(i) = Scalar(1) / std::max(s2, s_min2);
    }
    const Eigen::Matrix<Scalar, 6, 6>& u = solver_.eigenvectors();
    result_.noalias() = j.transpose() * (u * weight.asDiagonal() * u.transpose());
    if (!result_.allFinite()) {
      result_.setZero();
      return Status(Error::NonFinite);
    }
    return Status();
  }

  /// The damped pseudo-inverse of the last successful compute() (zero after an error).
  [[nodiscard]] const Output& matrix() const noexcept { return result_; }
  /// Singular values of the last input, largest first (rank-deficient J: trailing zeros).
  [[nodiscard]] const SingularValues& singular_values() const noexcept { return singular_values_; }
  /// True when at least one singular value was below s_min (damping active).
  [[nodiscard]] bool damped() const noexcept { return damped_; }

 private:
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<Scalar, 6, 6>> solver_;
  Output result_ = Output::Zero();
  SingularValues singular_values_ = SingularValues::Zero();
  bool damped_ = false;
};

}  // namespace spb
