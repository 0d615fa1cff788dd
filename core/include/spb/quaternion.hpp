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

/// Sine and cosine of one angle.
template <class Scalar>
struct SinCos {
  Scalar sin;  ///< sin(x)
  Scalar cos;  ///< cos(x)
};

/// sin(x) and cos(x) together (rad), for the trajectory's per-sample angles. For double and
/// |x| <= 1e5: one reduction by pi/2 (Cody-Waite, two constants) and Taylor polynomials of
/// degree 17/16 on [-pi/4, pi/4], within 2 ulp of the libm results and about a third of the
/// cost of the libm sincos; elsewhere, and for float, the standard functions. Real-time safe.
template <class Scalar>
[[nodiscard]] inline SinCos<Scalar> sin_cos(Scalar x) noexcept {
  if constexpr (std::is_same_v<Scalar, double>) {
    if (std::abs(x) <= 1e5) {
      constexpr double kRound = 6755399441055744.0;  // 1.5 * 2^52: adding it rounds to an integer
      const double k = (x * 0.6366197723675814 + kRound) - kRound;
      const double r = (x - k * 1.5707963267341256) - k * 6.077100506506192e-11;
      const double r2 = r * r;
      const double sin_r =
          r + r * r2 *
                  (-0.16666666666666666 +
                   r2 * (0.008333333333333333 +
                         r2 * (-0.0001984126984126984 +
                               r2 * (2.7557319223985893e-06 +
                                     r2 * (-2.505210838544172e-08 +
                                           r2 * (1.6059043836821613e-10 +
                                                 r2 * (-7.647163731819816e-13 + r2 * 2.8114572543455206e-15)))))));
      const double cos_r =
          1.0 +
          r2 * (-0.5 +
                r2 * (0.041666666666666664 +
                      r2 * (-0.001388888888888889 +
                            r2 * (2.48015873015873e-05 +
                                  r2 * (-2.755731922398589e-07 +
                                        r2 * (2.08767569878681e-09 +
                                              r2 * (-1.1470745597729725e-11 + r2 * 4.779477332387385e-14)))))));
      switch (static_cast<long>(k) & 3) {
        case 0: return {sin_r, cos_r};
        case 1: return {cos_r, -sin_r};
        case 2: return {-sin_r, -cos_r};
        default: return {-cos_r, sin_r};
      }
    }
  }
  return {std::sin(x), std::cos(x)};
}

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
  Scalar f_uuu{};  ///< d3 f / d u3
  Scalar f_uul{};  ///< d3 f / d u2 d lambda
  Scalar f_ull{};  ///< d3 f / d u d lambda2
  Scalar f_lll{};  ///< d3 f / d lambda3
};

/// The two weights of slerp(q1, q2; u) = a q1 + b q2 (eq. 1): a = f(1 - u), b = f(u). The u
/// derivatives of a are taken with respect to u (not 1 - u).
template <class Scalar>
struct SlerpWeights {
  SlerpWeight<Scalar> a;  ///< weight of q1
  SlerpWeight<Scalar> b;  ///< weight of q2
};

/// Below this lambda = 1 - cos(theta) = |q1 - q2|^2 / 2 the slerp weights use their power
/// series in lambda (the closed forms lose digits to cancellation: relative error eps / theta^4
/// in the second lambda partial); 1e-3 (theta < 0.045 rad) for double, 1e-2 for float. The
/// switch does not depend on the order, so every order gives bit-identical lower partials.
template <class Scalar>
inline constexpr Scalar kSlerpSeriesLambda = std::is_same_v<Scalar, float> ? Scalar(1e-2) : Scalar(1e-3);

/// Number of series terms after the first that slerp_weights_series uses: enough for full
/// precision up to lambda = 4e-2 (double, truncation below 1e-18 relative) or 1e-2 (float).
template <class Scalar>
inline constexpr int kSlerpSeriesTerms = std::is_same_v<Scalar, float> ? 5 : 10;

namespace detail {

// 1 / (k (2k + 1)) for k = 1..10.
inline constexpr double kSeriesRatio[] = {1.0 / 3,   1.0 / 10,  1.0 / 21,  1.0 / 36,  1.0 / 55,
                                          1.0 / 78,  1.0 / 105, 1.0 / 136, 1.0 / 171, 1.0 / 210};

template <int kOrder, class Scalar>
inline SlerpWeights<Scalar> slerp_weights_series_terms(Scalar u, Scalar lambda, int terms) noexcept {
  // sin(u theta)/sin(theta) = sum_k P_k(u) lambda^k with P_0 = u and
  // P_k = P_(k-1) (k^2 - u^2) / (k (2k + 1)) (a hypergeometric series in lambda). Both weights
  // at once: b = f(u), a = f(v) with v = 1 - u (so d/du of a is -d/dv).
  const Scalar v = Scalar(1) - u;
  SlerpWeights<Scalar> w;
  Scalar pb = u, dpb = Scalar(1), ddpb = Scalar(0), dddpb = Scalar(0);
  Scalar pa = v, dpa = Scalar(1), ddpa = Scalar(0), dddpa = Scalar(0);
  Scalar pow_k = Scalar(1);
  Scalar pow_k1 = Scalar(0);
  Scalar pow_k2 = Scalar(0);
  w.b.f = pb;
  w.a.f = pa;
  if constexpr (kOrder >= 1) {
    w.b.f_u = dpb;
    w.a.f_u = dpa;
  }
  for (int k = 1; k <= terms; ++k) {
    const Scalar ks = static_cast<Scalar>(k);
    const Scalar inv = static_cast<Scalar>(kSeriesRatio[k - 1]);
    const Scalar k_sq = ks * ks;
    const Scalar rb = (k_sq - u * u) * inv;
    const Scalar ra = (k_sq - v * v) * inv;
    const Scalar ddr = Scalar(-2) * inv;
    if constexpr (kOrder >= 3) {
      dddpb = dddpb * rb + Scalar(3) * ddpb * (u * ddr) + Scalar(3) * dpb * ddr;
      dddpa = dddpa * ra + Scalar(3) * ddpa * (v * ddr) + Scalar(3) * dpa * ddr;
    }
    if constexpr (kOrder >= 2) {
      ddpb = ddpb * rb + Scalar(2) * dpb * (u * ddr) + pb * ddr;
      ddpa = ddpa * ra + Scalar(2) * dpa * (v * ddr) + pa * ddr;
    }
    if constexpr (kOrder >= 1) {
      dpb = dpb * rb + pb * (u * ddr);
      dpa = dpa * ra + pa * (v * ddr);
    }
    pb *= rb;
    pa *= ra;
    const Scalar pow_k3 = pow_k2;
    pow_k2 = pow_k1;
    pow_k1 = pow_k;
    pow_k *= lambda;
    w.b.f += pb * pow_k;
    w.a.f += pa * pow_k;
    if constexpr (kOrder >= 1) {
      w.b.f_u += dpb * pow_k;
      w.a.f_u += dpa * pow_k;
      w.b.f_l += ks * pb * pow_k1;
      w.a.f_l += ks * pa * pow_k1;
    }
    if constexpr (kOrder >= 2) {
      w.b.f_uu += ddpb * pow_k;
      w.a.f_uu += ddpa * pow_k;
      w.b.f_ul += ks * dpb * pow_k1;
      w.a.f_ul += ks * dpa * pow_k1;
      const Scalar kk1 = ks * (ks - Scalar(1)) * pow_k2;
      w.b.f_ll += kk1 * pb;
      w.a.f_ll += kk1 * pa;
    }
    if constexpr (kOrder >= 3) {
      w.b.f_uuu += dddpb * pow_k;
      w.a.f_uuu += dddpa * pow_k;
      w.b.f_uul += ks * ddpb * pow_k1;
      w.a.f_uul += ks * ddpa * pow_k1;
      const Scalar kk1 = ks * (ks - Scalar(1)) * pow_k2;
      w.b.f_ull += kk1 * dpb;
      w.a.f_ull += kk1 * dpa;
      const Scalar kk2 = ks * (ks - Scalar(1)) * (ks - Scalar(2)) * pow_k3;
      w.b.f_lll += kk2 * pb;
      w.a.f_lll += kk2 * pa;
    }
  }
  w.a.f_u = -w.a.f_u;
  w.a.f_ul = -w.a.f_ul;
  w.a.f_uuu = -w.a.f_uuu;
  w.a.f_ull = -w.a.f_ull;
  return w;
}

}  // namespace detail

/// Slerp weights by power series in lambda with kSlerpSeriesTerms terms; full precision for
/// lambda <= 4e-2 (double). kOrder 0: values, 1: + first partials, 2: + second, 3: + third.
/// Real-time safe.
template <int kOrder, class Scalar>
[[nodiscard]] inline SlerpWeights<Scalar> slerp_weights_series(Scalar u, Scalar lambda) noexcept {
  return detail::slerp_weights_series_terms<kOrder>(u, lambda, kSlerpSeriesTerms<Scalar>);
}

/// Slerp weights by the closed sine forms (one atan2, one sincos); accurate for lambda >=
/// kSlerpSeriesLambda and theta away from pi. Same kOrder as above. Real-time safe.
template <int kOrder, class Scalar>
[[nodiscard]] inline SlerpWeights<Scalar> slerp_weights_direct(Scalar u, Scalar lambda) noexcept {
  const Scalar c = Scalar(1) - lambda;
  const Scalar s = std::sqrt(lambda * (Scalar(2) - lambda));
  const Scalar theta = std::atan2(s, c);
  const Scalar v = Scalar(1) - u;
  const SinCos<Scalar> sc = sin_cos(u * theta);
  const Scalar su = sc.sin;
  const Scalar cu = sc.cos;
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
      if constexpr (kOrder >= 3) {
        // Third partials of F(x, theta) = sin(x theta)/sin(theta) (x = u for b, 1 - u for a)
        // by Leibniz in theta, then the chain rule to lambda with theta' = 1/s,
        // theta'' = -c/s^3, theta''' = (1 + 2c^2)/s^5.
        const Scalar k1 = -c * inv_s * inv_s;
        const Scalar k2 = (Scalar(1) + c * c) * inv_s3;
        const Scalar k3 = -c * (Scalar(5) + c * c) * inv_s3 * inv_s;
        const Scalar t1 = inv_s;
        const Scalar t2 = k1 * inv_s;
        const Scalar t3 = (Scalar(1) + Scalar(2) * c * c) * inv_s5;
        const auto third = [&](Scalar x, Scalar sx, Scalar cx, SlerpWeight<Scalar>& f, Scalar sign) {
          const Scalar f_t = x * cx * inv_s + sx * k1;
          const Scalar f_tt = -x * x * sx * inv_s + Scalar(2) * x * cx * k1 + sx * k2;
          const Scalar f_ttt = -x * x * x * cx * inv_s - Scalar(3) * x * x * sx * k1 + Scalar(3) * x * cx * k2 + sx * k3;
          const Scalar s_xt = cx - x * theta * sx;
          const Scalar f_xt = s_xt * inv_s + theta * cx * k1;
          const Scalar f_xtt = (Scalar(-2) * x * sx - x * x * theta * cx) * inv_s + Scalar(2) * s_xt * k1 + theta * cx * k2;
          const Scalar f_xxt = (Scalar(-2) * theta * sx - x * theta_sq * cx) * inv_s - theta_sq * sx * k1;
          f.f_uuu = -sign * theta_sq * theta * cx * inv_s;
          f.f_uul = f_xxt * t1;
          f.f_ull = sign * (f_xtt * t1 * t1 + f_xt * t2);
          f.f_lll = f_ttt * t1 * t1 * t1 + Scalar(3) * f_tt * t1 * t2 + f_t * t3;
        };
        third(u, su, cu, w.b, Scalar(1));
        third(v, sv, cv, w.a, Scalar(-1));
      }
    }
  }
  return w;
}

/// Slerp weights a = sin((1-u) theta)/sin theta, b = sin(u theta)/sin theta as functions of
/// u in [0, 1] and lambda = 1 - cos(theta) in [0, 2), with partials up to kOrder (0 to 3).
/// Smooth and exact through lambda = 0. Real-time safe.
template <int kOrder, class Scalar>
[[nodiscard]] inline SlerpWeights<Scalar> slerp_weights(Scalar u, Scalar lambda) noexcept {
  if (!(lambda < kSlerpSeriesLambda<Scalar>)) return slerp_weights_direct<kOrder>(u, lambda);
  // Terms for truncation below ~1e-17 relative: (lambda/2)^(K+1) with |P_k| < 2^-k.
  int terms = kSlerpSeriesTerms<Scalar>;
  if constexpr (std::is_same_v<Scalar, double>) terms = lambda < Scalar(1e-4) ? 4 : 5;
  return detail::slerp_weights_series_terms<kOrder>(u, lambda, terms);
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
