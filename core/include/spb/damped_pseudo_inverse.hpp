#pragma once
// Damped (singularity-robust) pseudo-inverse of a 6xN Jacobian, the paper's eq. 32:
//   J+ = sum_i s_i / max(s_i^2, s_min^2) v_i u_i^T,   J = U S V^T.
// Computed without an SVD: with J J^T = U diag(s_i^2) U^T (a fixed-size 6x6 symmetric
// eigen-decomposition) and J^T u_i = s_i v_i,
//   J+ = J^T U diag(1 / max(s_i^2, s_min^2)) U^T,
// which is the same matrix term by term (including s_i = 0, whose term vanishes in both).
//
// Two exact ways to evaluate it (Method):
//  - Undamped: when every s_i >= s_min the max() picks s_i^2 in every term, so
//    J+ = J^T U diag(1 / s_i^2) U^T = J^T (J J^T)^-1, the plain Moore-Penrose inverse. Whether
//    every s_i >= s_min is decided by a Cholesky factorisation of J J^T - s_min^2 I: it
//    succeeds exactly when that matrix is positive definite, i.e. when every s_i^2 > s_min^2.
//    Then J+ comes from a Cholesky solve of (J J^T) X = J (J+ = X^T) and the singular values
//    from the eigenvalues alone (no eigenvectors; a small fixed-size tridiagonal QL).
//  - EigenDecomposition: otherwise (some s_i < s_min, or so close to it that the factorisation
//    fails), the eigen-decomposition form above.
// At s_i = s_min both give the same matrix; near it they differ by round-off only.
// Tests check both against Eigen's JacobiSVD to 1e-9 relative (double) on random,
// near-singular and rank-deficient J. Fixed-size, no heap, real-time safe.

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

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

  /// How the last compute() evaluated eq. 32 (see the file comment); both are exact.
  enum class Method : std::uint8_t {
    None,                ///< no successful compute() yet, or the last one failed
    Undamped,            ///< every s_i >= s_min: J^T (J J^T)^-1 through Cholesky
    EigenDecomposition,  ///< general case: eigen-decomposition of J J^T
  };

  /// Computes J+ of j with damping threshold s_min (> 0, same units as the singular values).
  /// Errors: InvalidArgument (s_min not > 0 or not finite), NonFinite (j or the result has a
  /// NaN/inf; the stored result is then zero).
  Status compute(const Input& j, Scalar s_min) noexcept;

  /// The damped pseudo-inverse of the last successful compute() (zero after an error).
  [[nodiscard]] const Output& matrix() const noexcept { return result_; }
  /// Singular values of the last input, largest first (rank-deficient J: trailing zeros).
  [[nodiscard]] const SingularValues& singular_values() const noexcept { return singular_values_; }
  /// True when at least one singular value was below s_min (damping active).
  [[nodiscard]] bool damped() const noexcept { return damped_; }
  /// How the last compute() evaluated eq. 32 (Method::None after an error).
  [[nodiscard]] Method method() const noexcept { return method_; }

 private:
  using Matrix6 = Eigen::Matrix<Scalar, 6, 6>;

  // In-place Cholesky factor L (lower triangle of a; the strict upper triangle is left as it
  // was) of a symmetric a = L L^T, with the reciprocals of L's diagonal in inv_diag. False,
  // with a partly overwritten, when a pivot is not > 0 (a not positive definite, or NaN).
  static bool cholesky(Matrix6& a, Eigen::Matrix<Scalar, 6, 1>& inv_diag) noexcept {
    using std::sqrt;
    for (int k = 0; k < 6; ++k) {
      Scalar d = a(k, k);
      for (int p = 0; p < k; ++p) d -= a(k, p) * a(k, p);
      if (!(d > Scalar(0))) return false;
      const Scalar l = sqrt(d);
      a(k, k) = l;
      inv_diag(k) = Scalar(1) / l;
      for (int i = k + 1; i < 6; ++i) {
        Scalar s = a(i, k);
        for (int p = 0; p < k; ++p) s -= a(i, p) * a(k, p);
        a(i, k) = s * inv_diag(k);
      }
    }
    return true;
  }

  // The Undamped method; false (result_ and singular_values_ unspecified) when it does not
  // apply, and the caller falls back to compute_eigen.
  bool compute_undamped(const Input& j, const Matrix6& jjt, Scalar s_min2) noexcept {
    Eigen::Matrix<Scalar, 6, 1> inv_diag;
    Matrix6 shifted = jjt;
    shifted.diagonal().array() -= s_min2;
    if (!cholesky(shifted, inv_diag)) return false;
    Matrix6 l = jjt;
    if (!cholesky(l, inv_diag)) return false;
    // J+ = J^T (L L^T)^-1 from the right, a whole column (length Cols) at a time: Z L^T = J^T
    // by forward substitution, then J+ L = Z by back substitution, both in place in result_.
    result_ = j.transpose();
    for (int i = 0; i < 6; ++i) {
      for (int p = 0; p < i; ++p) result_.col(i) -= l(i, p) * result_.col(p);
      result_.col(i) *= inv_diag(i);
    }
    for (int i = 5; i >= 0; --i) {
      for (int p = i + 1; p < 6; ++p) result_.col(i) -= l(p, i) * result_.col(p);
      result_.col(i) *= inv_diag(i);
    }
    if (!result_.allFinite()) return false;
    Eigen::Matrix<Scalar, 6, 1> eigenvalues;
    if (!symmetric_eigenvalues(jjt, eigenvalues)) return false;
    using std::sqrt;
    for (int i = 0; i < 6; ++i) singular_values_(i) = sqrt(std::max(eigenvalues(i), Scalar(0)));
    return true;
  }

  // Eigenvalues of the symmetric a (its lower triangle), largest first: Householder reduction
  // to tridiagonal form, then the implicit QL iteration with Wilkinson shifts (tred2 and tqli
  // of Numerical Recipes, without eigenvectors). Converges to round-off like Eigen's
  // SelfAdjointEigenSolver, at a fraction of its cost for a fixed 6x6. False when an
  // eigenvalue takes more than 30 iterations or a value is not finite.
  static bool symmetric_eigenvalues(Matrix6 a, Eigen::Matrix<Scalar, 6, 1>& d) noexcept {
    using std::abs;
    using std::sqrt;
    constexpr int n = 6;
    Eigen::Matrix<Scalar, 6, 1> e;
    for (int i = n - 1; i > 0; --i) {
      const int l = i - 1;
      Scalar h(0);
      Scalar scale(0);
      for (int k = 0; k <= l; ++k) scale += abs(a(i, k));
      if (l == 0 || scale == Scalar(0)) {
        e(i) = a(i, l);
        continue;
      }
      const Scalar inv_scale = Scalar(1) / scale;
      for (int k = 0; k <= l; ++k) {
        a(i, k) *= inv_scale;
        h += a(i, k) * a(i, k);
      }
      Scalar f = a(i, l);
      Scalar g = f >= Scalar(0) ? -sqrt(h) : sqrt(h);
      e(i) = scale * g;
      h -= f * g;
      a(i, l) = f - g;
      const Scalar inv_h = Scalar(1) / h;
      f = Scalar(0);
      for (int j = 0; j <= l; ++j) {
        g = Scalar(0);
        for (int k = 0; k <= j; ++k) g += a(j, k) * a(i, k);
        for (int k = j + 1; k <= l; ++k) g += a(k, j) * a(i, k);
        e(j) = g * inv_h;
        f += e(j) * a(i, j);
      }
      const Scalar hh = f * inv_h * Scalar(0.5);
      for (int j = 0; j <= l; ++j) {
        f = a(i, j);
        g = e(j) - hh * f;
        e(j) = g;
        for (int k = 0; k <= j; ++k) a(j, k) -= f * e(k) + g * a(i, k);
      }
    }
    for (int i = 0; i < n; ++i) d(i) = a(i, i);
    // Off-diagonal: e(i) couples d(i) and d(i + 1).
    for (int i = 1; i < n; ++i) e(i - 1) = e(i);
    e(n - 1) = Scalar(0);
    const Scalar eps = std::numeric_limits<Scalar>::epsilon();
    for (int l = 0; l < n; ++l) {
      for (int iteration = 0;; ++iteration) {
        int m = l;
        for (; m < n - 1; ++m) {
          if (abs(e(m)) <= eps * (abs(d(m)) + abs(d(m + 1)))) break;
        }
        if (m == l) break;
        if (iteration == 30) return false;
        Scalar g = (d(l + 1) - d(l)) / (Scalar(2) * e(l));
        Scalar r = sqrt(g * g + Scalar(1));
        g = d(m) - d(l) + e(l) / (g + (g >= Scalar(0) ? r : -r));
        Scalar s(1);
        Scalar c(1);
        Scalar p(0);
        int i = m - 1;
        for (; i >= l; --i) {
          const Scalar f = s * e(i);
          const Scalar b = c * e(i);
          r = sqrt(f * f + g * g);
          e(i + 1) = r;
          if (r == Scalar(0)) {
            d(i + 1) -= p;
            e(m) = Scalar(0);
            break;
          }
          s = f / r;
          c = g / r;
          g = d(i + 1) - p;
          r = (d(i) - g) * s + Scalar(2) * c * b;
          p = s * r;
          d(i + 1) = g + p;
          g = c * r - b;
        }
        if (r == Scalar(0) && i >= l) continue;
        d(l) -= p;
        e(l) = g;
        e(m) = Scalar(0);
      }
    }
    if (!d.allFinite()) return false;
    std::sort(d.data(), d.data() + n, [](Scalar x, Scalar y) { return x > y; });
    return true;
  }

  Status compute_eigen(const Input& j, const Matrix6& jjt, Scalar s_min2) noexcept {
    solver_.compute(jjt, Eigen::ComputeEigenvectors);
    if (solver_.info() != Eigen::Success) return Status(Error::NonFinite);
    set_singular_values();
    Eigen::Matrix<Scalar, 6, 1> weight;
    for (int i = 0; i < 6; ++i) {
      const Scalar s2 = std::max(solver_.eigenvalues()(i), Scalar(0));
      if (s2 < s_min2) damped_ = true;
      weight(i) = Scalar(1) / std::max(s2, s_min2);
    }
    const Matrix6& u = solver_.eigenvectors();
    result_.noalias() = j.transpose() * (u * weight.asDiagonal() * u.transpose());
    if (!result_.allFinite()) {
      result_.setZero();
      return Status(Error::NonFinite);
    }
    method_ = Method::EigenDecomposition;
    return Status();
  }

  // singular_values_ from the eigenvalues of J J^T (ascending; negative round-off -> 0).
  void set_singular_values() noexcept {
    using std::sqrt;
    for (int i = 0; i < 6; ++i)
      singular_values_(5 - i) = sqrt(std::max(solver_.eigenvalues()(i), Scalar(0)));
  }

  Eigen::SelfAdjointEigenSolver<Matrix6> solver_;
  Output result_ = Output::Zero();
  SingularValues singular_values_ = SingularValues::Zero();
  bool damped_ = false;
  Method method_ = Method::None;
};

template <int Cols, class Scalar>
Status DampedPseudoInverse<Cols, Scalar>::compute(const Input& j, Scalar s_min) noexcept {
  using std::isfinite;
  result_.setZero();
  singular_values_.setZero();
  damped_ = false;
  method_ = Method::None;
  if (!(s_min > Scalar(0)) || !isfinite(s_min)) return Status(Error::InvalidArgument);
  if (!j.allFinite()) return Status(Error::NonFinite);
  Matrix6 jjt;
  jjt.noalias() = j * j.transpose();
  const Scalar s_min2 = s_min * s_min;
  if (compute_undamped(j, jjt, s_min2)) {
    method_ = Method::Undamped;
    return Status();
  }
  result_.setZero();
  singular_values_.setZero();
  return compute_eigen(j, jjt, s_min2);
}

/// The LWA4D (7 joints) instantiations are compiled once in core/src/control.cpp.
extern template class DampedPseudoInverse<7, double>;
extern template class DampedPseudoInverse<7, float>;

}  // namespace spb
