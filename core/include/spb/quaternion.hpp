#pragma once
// Quaternion algebra of the trajectory core. Conventions (stated once, here): Hamilton
// quaternions, an orientation q maps tool coordinates to world coordinates, angular velocity is
// in the world frame, omega = 2 q' (x) q*, angles in radians. Every function is real-time safe
// (no heap, no exceptions, no branches that can fail) and exact at zero angle: small angles use
// series so that identical or nearly identical quaternions (1e-12 rad apart) give finite,
// round-off-exact results.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <type_traits>

namespace spb {

/// Hamilton product a (x) b. Real-time safe.
template <class Scalar>
[[nodiscard]] inline Eigen::Quaternion<Scalar> quat_multiply(const Eigen::Quaternion<Scalar>& a,
                                                             const Eigen::Quaternion<Scalar>& b) noexcept {
  return a * b;
}

/// Conjugate q* = (w, -v); the inverse of a unit quaternion. Real-time safe.
template <class Scalar>
[[nodiscard]] inline Eigen::Quaternion<Scalar> quat_conjugate(const Eigen::Quaternion<Scalar>& q) noexcept {
  return q.conjugate();
}

/// Product (0, w) (x) q of a pure quaternion (a 3-vector) with q, without forming (0, w).
/// Real-time safe.
template <class Scalar>
[[nodiscard]] inline Eigen::Quaternion<Scalar> pure_multiply(const Eigen::Matrix<Scalar, 3, 1>& w,
                                                             const Eigen::Quaternion<Scalar>& q) noexcept {
  Eigen::Quaternion<Scalar> r;
  r.w() = -w.dot(q.vec());
  r.vec() = q.w() * w + w.cross(q.vec());
  return r;
}

/// Vector part of a (x) b*, the only part needed for omega = 2 q' (x) q* and its derivative.
/// Real-time safe.
template <class Scalar>
[[nodiscard]] inline Eigen::Matrix<Scalar, 3, 1> vec_multiply_conjugate(const Eigen::Quaternion<Scalar>& a,
                                                                        const Eigen::Quaternion<Scalar>& b) noexcept {
  return b.w() * a.vec() - a.w() * b.vec() - a.vec().cross(b.vec());
}

/// Quaternion exponential of a pure quaternion (0, v): (cos|v|, sin|v| v/|v|). |v| is half the
/// rotation angle (rad). Exact at v = 0 (series for |v| < 1e-4). Real-time safe.
template <class Scalar>
[[nodiscard]] inline Eigen::Quaternion<Scalar> quat_exp(const Eigen::Matrix<Scalar, 3, 1>& v) noexcept {
  const Scalar angle_sq = v.squaredNorm();
  Scalar c;
  Scalar sinc;
  if (angle_sq < Scalar(1e-8)) {
    c = Scalar(1) - angle_sq * (Scalar(0.5) - angle_sq / Scalar(24));
    sinc = Scalar(1) - angle_sq * (Scalar(1) / Scalar(6) - angle_sq / Scalar(120));
  } else {
    const Scalar angle = std::sqrt(angle_sq);
    c = std::cos(angle);
    sinc = std::sin(angle) / angle;
  }
  Eigen::Quaternion<Scalar> q;
  q.w() = c;
  q.vec() = sinc * v;
  return q;
}

/// Vector part of the quaternion logarithm of a unit q = (cos a, sin a n): returns a n with
/// a in [0, pi] (no sign flip: log(-q) differs from log(q)). Half the rotation vector of q.
/// Exact at the identity (series when |v|/w < 1e-4). Real-time safe.
template <class Scalar>
[[nodiscard]] inline Eigen::Matrix<Scalar, 3, 1> quat_log(const Eigen::Quaternion<Scalar>& q) noexcept {
  const Scalar s = q.vec().norm();
  const Scalar w = q.w();
  Scalar factor;
  if (w > Scalar(0) && s < Scalar(1e-4) * w) {
    const Scalar x_sq = (s / w) * (s / w);
    factor = (Scalar(1) - x_sq * (Scalar(1) / Scalar(3) - x_sq / Scalar(5))) / w;
  } else if (s == Scalar(0)) {
    factor = Scalar(0);
  } else {
    factor = std::atan2(s, w) / s;
  }
  return factor * q.vec();
}

/// Rotation vector (axis times angle, rad, angle in [0, pi]) of the rotation q; q and -q give
/// the same result. Real-time safe.
template <class Scalar>
[[nodiscard]] inline Eigen::Matrix<Scalar, 3, 1> rotation_vector(const Eigen::Quaternion<Scalar>& q) noexcept {
  const Eigen::Quaternion<Scalar> p = q.w() < Scalar(0) ? Eigen::Quaternion<Scalar>(-q.coeffs()) : q;
  return Scalar(2) * quat_log(p);
}

/// Unit quaternion of the rotation vector r (axis times angle, rad). Real-time safe.
template <class Scalar>
[[nodiscard]] inline Eigen::Quaternion<Scalar> from_rotation_vector(const Eigen::Matrix<Scalar, 3, 1>& r) noexcept {
  return quat_exp<Scalar>(Scalar(0.5) * r);
}

/// The 4-D angle theta = 2 atan2(|q1 - q2|, |q1 + q2|) in [0, pi] between two unit quaternions
/// (the paper's footnote 2); the rotation between them is 2 theta. Real-time safe.
template <class Scalar>
[[nodiscard]] inline Scalar quat_angle(const Eigen::Quaternion<Scalar>& q1, const Eigen::Quaternion<Scalar>& q2) noexcept {
  return Scalar(2) * std::atan2((q1.coeffs() - q2.coeffs()).norm(), (q1.coeffs() + q2.coeffs()).norm());
}

/// Angular velocity in the world frame, omega = 2 q' (x) q* (rad/s), of a unit q moving at
/// q' (1/s). Real-time safe.
template <class Scalar>
[[nodiscard]] inline Eigen::Matrix<Scalar, 3, 1> angular_velocity(const Eigen::Quaternion<Scalar>& q,
                                                                  const Eigen::Quaternion<Scalar>& q_dot) noexcept {
  return Scalar(2) * vec_multiply_conjugate(q_dot, q);
}

/// Angular acceleration in the world frame, d omega/dt = vec(2 q'' (x) q*) (rad/s^2); the
/// scalar part of 2 q'' q* is -2|q'|^2 and the term 2 q' q'* is real. Real-time safe.
template <class Scalar>
[[nodiscard]] inline Eigen::Matrix<Scalar, 3, 1> angular_acceleration(const Eigen::Quaternion<Scalar>& q,
                                                                      const Eigen::Quaternion<Scalar>& q_ddot) noexcept {
  return Scalar(2) * vec_multiply_conjugate(q_ddot, q);
}

/// One slerp weight f(u, lambda) = sin(u theta)/sin(theta), theta = acos(1 - lambda), with its
/// partial derivatives in u and lambda (fields not requested by the order are zero).
template <class Scalar>
struct SlerpWeight {
  Scalar f{};     ///< value
  Scalar f_u{};   ///< d f / d u
  Scalar f_l{};   ///< d f / d lambda
  Scalar f_uu{};  ///< d2 f / d u2
  Scalar f_ul{};  ///< d2 f / d u d lambda
  Scalar f_ll{};  ///< d2 f / d lambda2
};

/// The two weights of slerp(q1, q2; u) = a q1 + b q2 (eq. 1): a = f(1 - u), b = f(u). The u
/// derivatives of a are taken with respect to u (not 1 - u).
template <class Scalar>
struct SlerpWeights {
  SlerpWeight<Scalar> a;  ///< weight of q1
  SlerpWeight<Scalar> b;  ///< weight of q2
};

/// Below this lambda = 1 - cos(theta) = |q1 - q2|^2 / 2 (theta < 0.1415 rad) the slerp weights
/// use their power series in lambda; the direct sine forms would lose digits to cancellation.
template <class Scalar>
inline constexpr Scalar kSlerpSeriesLambda = Scalar(1e-2);

/// Number of series terms after the first: the truncation error at kSlerpSeriesLambda is below
/// 1e-19 relative for double (10 terms) and 1e-9 for float (5 terms), second derivatives included.
template <class Scalar>
inline constexpr int kSlerpSeriesTerms = std::is_same_v<Scalar, float> ? 5 : 10;

namespace detail {

template <int kOrder, class Scalar>
inline SlerpWeight<Scalar> slerp_weight_series(Scalar u, Scalar lambda) noexcept {
  // sin(u theta)/sin(theta) = sum_k P_k(u) lambda^k with P_0 = u and
  // P_k = P_(k-1) (k^2 - u^2) / (k (2k + 1)) (a hypergeometric series in lambda).
  SlerpWeight<Scalar> w;
  Scalar p = u;
  Scalar dp = Scalar(1);
  Scalar ddp = Scalar(0);
  Scalar pow_k = Scalar(1);
  Scalar pow_k1 = Scalar(0);
  w.f = p;
  if constexpr (kOrder >= 1) w.f_u = dp;
  for (int k = 1; k <= kSlerpSeriesTerms<Scalar>; ++k) {
    const Scalar ks = static_cast<Scalar>(k);
    const Scalar inv = Scalar(1) / (ks * (Scalar(2) * ks + Scalar(1)));
    const Scalar r = (ks * ks - u * u) * inv;
    const Scalar dr = Scalar(-2) * u * inv;
    const Scalar ddr = Scalar(-2) * inv;
    if constexpr (kOrder >= 2) ddp = ddp * r + Scalar(2) * dp * dr + p * ddr;
    if constexpr (kOrder >= 1) dp = dp * r + p * dr;
    p = p * r;
    const Scalar pow_k2 = pow_k1;
    pow_k1 = pow_k;
    pow_k = pow_k * lambda;
    w.f += p * pow_k;
    if constexpr (kOrder >= 1) {
      w.f_u += dp * pow_k;
      w.f_l += ks * p * pow_k1;
    }
    if constexpr (kOrder >= 2) {
      w.f_uu += ddp * pow_k;
      w.f_ul += ks * dp * pow_k1;
      w.f_ll += ks * (ks - Scalar(1)) * p * pow_k2;
    }
  }
  return w;
}

}  // namespace detail

/// Slerp weights by power series in lambda; accurate for lambda <= kSlerpSeriesLambda.
/// kOrder 0: values, 1: + first partials, 2: + second partials. Real-time safe.
template <int kOrder, class Scalar>
[[nodiscard]] inline SlerpWeights<Scalar> slerp_weights_series(Scalar u, Scalar lambda) noexcept {
  SlerpWeights<Scalar> w{detail::slerp_weight_series<kOrder>(Scalar(1) - u, lambda),
                         detail::slerp_weight_series<kOrder>(u, lambda)};
  w.a.f_u = -w.a.f_u;
  w.a.f_ul = -w.a.f_ul;
  return w;
}

/// Slerp weights by the closed sine forms (one atan2, one sincos); accurate for lambda >=
/// kSlerpSeriesLambda and theta away from pi. Same kOrder as above. Real-time safe.
template <int kOrder, class Scalar>
[[nodiscard]] inline SlerpWeights<Scalar> slerp_weights_direct(Scalar u, Scalar lambda) noexcept {
  const Scalar c = Scalar(1) - lambda;
  const Scalar s = std::sqrt(lambda * (Scalar(2) - lambda));
  const Scalar theta = std::atan2(s, c);
  const Scalar v = Scalar(1) - u;
  const Scalar su = std::sin(u * theta);
  const Scalar cu = std::cos(u * theta);
  const Scalar sv = s * cu - c * su;
  const Scalar cv = c * cu + s * su;
  const Scalar inv_s = Scalar(1) / s;
  SlerpWeights<Scalar> w;
  w.a.f = sv * inv_s;
  w.b.f = su * inv_s;
  if constexpr (kOrder >= 1) {
    const Scalar inv_s3 = inv_s * inv_s * inv_s;
    w.a.f_u = -theta * cv * inv_s;
    w.b.f_u = theta * cu * inv_s;
    const Scalar n_a = v * cv * s - sv * c;
    const Scalar n_b = u * cu * s - su * c;
    w.a.f_l = n_a * inv_s3;
    w.b.f_l = n_b * inv_s3;
    if constexpr (kOrder >= 2) {
      const Scalar theta_sq = theta * theta;
      const Scalar inv_s5 = inv_s3 * inv_s * inv_s;
      w.a.f_uu = -theta_sq * w.a.f;
      w.b.f_uu = -theta_sq * w.b.f;
      w.a.f_ul = -((cv - v * theta * sv) * s - theta * cv * c) * inv_s3;
      w.b.f_ul = ((cu - u * theta * su) * s - theta * cu * c) * inv_s3;
      w.a.f_ll = (sv * s * s * (Scalar(1) - v * v) - Scalar(3) * c * n_a) * inv_s5;
      w.b.f_ll = (su * s * s * (Scalar(1) - u * u) - Scalar(3) * c * n_b) * inv_s5;
    }
  }
  return w;
}

/// Slerp weights a = sin((1-u) theta)/sin theta, b = sin(u theta)/sin theta as functions of
/// u in [0, 1] and lambda = 1 - cos(theta) in [0, 2), with partials up to kOrder (0, 1, 2).
/// Smooth and exact through lambda = 0. Real-time safe.
template <int kOrder, class Scalar>
[[nodiscard]] inline SlerpWeights<Scalar> slerp_weights(Scalar u, Scalar lambda) noexcept {
  if (lambda < kSlerpSeriesLambda<Scalar>) return slerp_weights_series<kOrder>(u, lambda);
  return slerp_weights_direct<kOrder>(u, lambda);
}

/// Spherical linear interpolation (eq. 1) from q1 (u = 0) to q2 (u = 1) along the great arc of
/// angle theta = quat_angle(q1, q2) (no sign flip: align signs first for the shorter rotation).
/// Exact for identical q1, q2. Real-time safe.
template <class Scalar>
[[nodiscard]] inline Eigen::Quaternion<Scalar> slerp(const Eigen::Quaternion<Scalar>& q1,
                                                     const Eigen::Quaternion<Scalar>& q2, Scalar u) noexcept {
  const Scalar lambda = Scalar(0.5) * (q1.coeffs() - q2.coeffs()).squaredNorm();
  const SlerpWeights<Scalar> w = slerp_weights<0>(u, lambda);
  return Eigen::Quaternion<Scalar>(w.a.f * q1.coeffs() + w.b.f * q2.coeffs());
}

/// Derivative of slerp(q1, q2; u) with respect to u for fixed q1, q2 (eq. 3):
/// -q1 theta cos((1-u) theta)/sin theta + q2 theta cos(u theta)/sin theta. Real-time safe.
template <class Scalar>
[[nodiscard]] inline Eigen::Quaternion<Scalar> slerp_derivative(const Eigen::Quaternion<Scalar>& q1,
                                                                const Eigen::Quaternion<Scalar>& q2, Scalar u) noexcept {
  const Scalar lambda = Scalar(0.5) * (q1.coeffs() - q2.coeffs()).squaredNorm();
  const SlerpWeights<Scalar> w = slerp_weights<1>(u, lambda);
  return Eigen::Quaternion<Scalar>(w.a.f_u * q1.coeffs() + w.b.f_u * q2.coeffs());
}

}  // namespace spb
