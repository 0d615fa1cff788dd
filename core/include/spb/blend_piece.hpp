#pragma once
// The pieces of a spherical blend trajectory, shared by Trajectory (trajectory.hpp) and
// WaypointStream (waypoint_stream.hpp): a constant-axis slerp segment between two knots and
// the blend window around a knot between its incoming and outgoing segments, how each is
// precomputed and how it is evaluated. The math and its conventions are trajectory.hpp's
// (see its file comment); this header only lets the two containers store knots their own way
// (an array, a ring) and evaluate the very same arithmetic. Internal: namespace spb::detail.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <type_traits>

#include "spb/quaternion.hpp"

namespace spb {

/// Which kind of piece a sample lies in.
enum class Region : std::uint8_t {
  Blend,   ///< blend window around waypoint `index` (0..n-1)
  Linear,  ///< constant-axis slerp from waypoint `index` to `index + 1`
  Hold,    ///< before t0 or after tn: end pose held at rest; index = 0 or n-1
};

/// Pose, twist and acceleration at one instant. World frame, SI units.
template <class Scalar>
struct Sample {
  Eigen::Matrix<Scalar, 3, 1> x;      ///< position (m)
  Eigen::Quaternion<Scalar> q;        ///< orientation
  Eigen::Matrix<Scalar, 3, 1> v;      ///< linear velocity (m/s)
  Eigen::Matrix<Scalar, 3, 1> omega;  ///< angular velocity, world frame (rad/s)
  Eigen::Matrix<Scalar, 3, 1> a;      ///< linear acceleration (m/s^2)
  Eigen::Matrix<Scalar, 3, 1> alpha;  ///< angular acceleration d(omega)/dt, world (rad/s^2)
  Eigen::Matrix<Scalar, 3, 1> jerk;   ///< linear jerk da/dt (m/s^3)
  Eigen::Matrix<Scalar, 3, 1> angular_jerk;  ///< angular jerk d(alpha)/dt, world (rad/s^3)
  Region region;
  std::int32_t index;  ///< user waypoint index (0..n-1) the region belongs to
};

/// How much of a Sample an evaluation computes; fields beyond the level are set to zero.
enum class Eval : std::uint8_t {
  Pose,          ///< x, q, region, index
  Velocity,      ///< + v, omega
  Acceleration,  ///< + a, alpha
  Jerk,          ///< + jerk, angular_jerk (everything)
};

/// Shape of the interpolation parameters inside each blend window, chosen at generation.
enum class BlendProfile : std::uint8_t {
  Parabolic,  ///< the paper's: constant second derivatives (eqs. 12-17, 29-30); acceleration steps, C1
  C2,         ///< cubic velocity ramps and a quintic u_j (docs/c2-blends.md); acceleration continuous
};

namespace detail {

// v - v: 0 for a finite v, NaN for inf or NaN (per coefficient, summed for a vector).
template <std::floating_point Scalar>
[[nodiscard]] inline Scalar finite_residual(Scalar v) noexcept {
  return v - v;
}
template <class Derived>
[[nodiscard]] inline typename Derived::Scalar finite_residual(const Eigen::MatrixBase<Derived>& v) noexcept {
  return (v - v).sum();
}

// True when every coefficient of every value is finite: the sum of the residuals is 0 exactly
// when each is 0 (a NaN stays NaN). The same test as std::isfinite / allFinite() on each, in
// one branch instead of one per coefficient.
template <class Scalar, class... Values>
[[nodiscard]] inline bool all_finite(const Values&... values) noexcept {
  return (Scalar(0) + ... + finite_residual(values)) == Scalar(0);
}

template <class Scalar>
[[nodiscard]] inline Sample<Scalar> rest_sample(const Eigen::Matrix<Scalar, 3, 1>& x,
                                                const Eigen::Quaternion<Scalar>& q, Region region,
                                                std::int32_t index) noexcept {
  const Eigen::Matrix<Scalar, 3, 1> zero = Eigen::Matrix<Scalar, 3, 1>::Zero();
  return Sample<Scalar>{x, q, zero, zero, zero, zero, zero, zero, region, index};
}

// Constant-axis slerp from knot j to knot j + 1: q = cos(phi) q_j + sin(phi) n (x) q_j with n
// the unit world axis of q_(j+1) q_j* (zero when the angle is 0) and phi from 0 to theta.
template <class Scalar>
struct BlendSegment {
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  using Vector4 = Eigen::Matrix<Scalar, 4, 1>;
  Vector4 turn_start;      // n (x) q_j (quaternion coefficients x, y, z, w)
  Vector4 turn_end;        // n (x) q_(j+1)
  Vector3 omega;           // 2 theta n / (t_(j+1) - t_j), rad/s
  Vector3 velocity;        // (x_(j+1) - x_j) / (t_(j+1) - t_j), m/s
  Scalar theta{};          // 4-D angle between q_j and q_(j+1), rad
  Scalar theta_sq{};       // theta^2
  Scalar theta_rate{};     // theta / (t_(j+1) - t_j), rad/s
};

template <class Scalar>
struct BlendWindow {         // blend around knot j (between segments j-1 and j)
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  Vector3 x_start;          // position at the blend start, m
  Vector3 x_end;            // position at the blend end, m
  Vector3 accel;            // (v_jk - v_ij) / tb, m/s^2
  Scalar start{};           // blend start time, s
  Scalar end{};             // blend end time, s (t0 + tb0 for the first, tn for the last)
  Scalar tb{};              // blend duration, s
  Scalar half_tb{};         // tb / 2
  Scalar c_in{};            // 1 / (2 tb t_ij): 1 - u_ij = c_in (tb - dt)^2
  Scalar c_out{};           // 1 / (2 tb t_jk): u_jk = c_out dt^2
  Scalar u_accel{};         // u_j'' = 4 / tb^2 (eq. 29)
  Scalar inv_tb{};          // 1 / tb
  Scalar rate_in{};         // 1 / t_ij: u_ij' before the blend
  Scalar rate_out{};        // 1 / t_jk: u_jk' after the blend
};

// Time derivatives 0..3 of one interpolation parameter at one instant.
template <class Scalar>
struct BlendRamp {
  Scalar f{};
  Scalar d{};
  Scalar dd{};
  Scalar ddd{};
};

// The segment from knot (qa, xa) to knot (qb, xb) over dt > 0 s (qa.qb >= 0, both unit).
// False when a value is not finite (s is then unspecified).
template <class Scalar>
[[nodiscard]] inline bool make_segment(const Eigen::Quaternion<Scalar>& qa, const Eigen::Quaternion<Scalar>& qb,
                                       const Eigen::Matrix<Scalar, 3, 1>& xa, const Eigen::Matrix<Scalar, 3, 1>& xb,
                                       Scalar dt, BlendSegment<Scalar>& s) noexcept {
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  const Scalar inv_dt = Scalar(1) / dt;
  const Vector3 rel = vec_multiply_conjugate(qb, qa);
  const Scalar rel_norm = rel.norm();
  // quat_angle(qa, qb) = 2 atan2(|qa - qb|, |qa + qb|), as 2 atan(|qa - qb| / |qa + qb|) where
  // the ratio is below 1 (always, after the hemisphere flip: |qa + qb| >= sqrt 2):
  // the same identity at half the cost of libm's atan2, within an ulp of it.
  const Scalar diff_norm = (qb.coeffs() - qa.coeffs()).norm();
  const Scalar sum_norm = (qb.coeffs() + qa.coeffs()).norm();
  s.theta = diff_norm < sum_norm ? Scalar(2) * std::atan(diff_norm / sum_norm) : quat_angle(qa, qb);
  s.theta_sq = s.theta * s.theta;
  const Vector3 axis = rel_norm > Scalar(0) && s.theta > Scalar(0) ? Vector3(rel / rel_norm) : Vector3::Zero();
  s.turn_start = pure_multiply(axis, qa).coeffs();
  s.turn_end = pure_multiply(axis, qb).coeffs();
  s.theta_rate = s.theta * inv_dt;
  s.omega = (Scalar(2) * s.theta_rate) * axis;
  s.velocity = inv_dt * (xb - xa);
  return all_finite<Scalar>(inv_dt, s.theta_rate, s.omega, s.velocity, axis);
}

// The blend window [start, end] of duration tb around the knot at x_knot between segment `in`
// (of duration t_in) and `out` (of duration t_out). False when a value is not finite.
template <class Scalar>
[[nodiscard]] inline bool make_blend(const Eigen::Matrix<Scalar, 3, 1>& x_knot, const BlendSegment<Scalar>& in,
                                     const BlendSegment<Scalar>& out, Scalar t_in, Scalar t_out, Scalar tb,
                                     Scalar start, Scalar end, BlendWindow<Scalar>& b) noexcept {
  const Scalar half = Scalar(0.5);
  b.tb = tb;
  b.half_tb = half * tb;
  b.start = start;
  b.c_in = Scalar(1) / (Scalar(2) * tb * t_in);
  b.c_out = Scalar(1) / (Scalar(2) * tb * t_out);
  b.u_accel = Scalar(4) / (tb * tb);
  b.inv_tb = Scalar(1) / tb;
  b.rate_in = Scalar(1) / t_in;
  b.rate_out = Scalar(1) / t_out;
  b.accel = (out.velocity - in.velocity) / tb;
  b.end = end;
  b.x_start = x_knot - b.half_tb * in.velocity;
  b.x_end = x_knot + b.half_tb * out.velocity;
  return all_finite<Scalar>(b.c_in, b.c_out, b.u_accel, b.inv_tb, b.rate_in, b.rate_out, b.accel, b.x_start,
                            b.x_end);
}

// The linear region along segment g from the knot (t_knot, q_knot, x_knot) at time t.
template <Eval kLevel, class Scalar>
inline void evaluate_linear(Scalar t, Scalar t_knot, const Eigen::Quaternion<Scalar>& q_knot,
                            const Eigen::Matrix<Scalar, 3, 1>& x_knot, const BlendSegment<Scalar>& g,
                            Sample<Scalar>& s) noexcept {
  const Scalar tau = t - t_knot;
  const SinCos<Scalar> phi = sin_cos(tau * g.theta_rate);
  s.q.coeffs() = phi.cos * q_knot.coeffs() + phi.sin * g.turn_start;
  s.x = x_knot + tau * g.velocity;
  if constexpr (kLevel != Eval::Pose) {
    s.v = g.velocity;
    s.omega = g.omega;
  }
}

// The blend window b around the knot of orientation q_knot between segments in and out, at t.
template <Eval kLevel, class Scalar>
inline void evaluate_blend(Scalar t, BlendProfile profile, const Eigen::Quaternion<Scalar>& q_knot,
                           const BlendWindow<Scalar>& b, const BlendSegment<Scalar>& in,
                           const BlendSegment<Scalar>& out, Sample<Scalar>& s) noexcept {
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  using Vector4 = Eigen::Matrix<Scalar, 4, 1>;
  using Quaternion = Eigen::Quaternion<Scalar>;
  using Ramp = BlendRamp<Scalar>;
  constexpr int kOrder = kLevel == Eval::Pose ? 0 : (kLevel == Eval::Velocity ? 1 : (kLevel == Eval::Acceleration ? 2 : 3));
  // Time since the blend start and until its end, each exact at its own end (rest at t0, tn).
  const Scalar dt = t - b.start;
  const Scalar r = b.end - t;
  const bool first_half = dt <= b.half_tb;

  // beta = 1 - u_ij, gamma = u_jk, u = u_j and their time derivatives; the translation
  // x, v, a and jerk. The linear regions fix every value at the window ends.
  Ramp beta;
  Ramp gamma;
  Ramp u;
  Vector3 jerk = Vector3::Zero();
  if (profile == BlendProfile::Parabolic) {
    // 1 - u_ij = c_in r^2, u_jk = c_out dt^2 (eqs. 14, 17); u_j with constant |u_j''| = 4 / tb^2,
    // switching sign at the blend middle (eqs. 29-30); the translation's classic parabola.
    beta = {b.c_in * r * r, Scalar(-2) * b.c_in * r, Scalar(2) * b.c_in, Scalar(0)};
    gamma = {b.c_out * dt * dt, Scalar(2) * b.c_out * dt, Scalar(2) * b.c_out, Scalar(0)};
    if (first_half) {
      u = {Scalar(0.5) * b.u_accel * dt * dt, b.u_accel * dt, b.u_accel, Scalar(0)};
      s.x = b.x_start + dt * (in.velocity + Scalar(0.5) * dt * b.accel);
    } else {
      u = {Scalar(1) - Scalar(0.5) * b.u_accel * r * r, b.u_accel * r, -b.u_accel, Scalar(0)};
      s.x = b.x_end - r * (out.velocity - Scalar(0.5) * r * b.accel);
    }
    if constexpr (kOrder >= 1) s.v = first_half ? Vector3(in.velocity + dt * b.accel) : Vector3(out.velocity - r * b.accel);
    if constexpr (kOrder >= 2) s.a = b.accel;
  } else {
    // Velocity ramps S(y) = 3y^2 - 2y^3 (S' = 6y(1 - y) vanishes at both ends) with integral
    // G(y) = y^3 - y^4/2: 1 - u_ij = (tb/t_ij) G(r/tb), u_jk = (tb/t_jk) G(dt/tb) and
    // v = v_ij + (v_jk - v_ij) S(dt/tb); u_j = 6y^5 - 15y^4 + 10y^3, whose first two
    // derivatives vanish at both ends. Each half is written from its own end (y = dt/tb or
    // r/tb), as the parabolic profile is: S' and u_j' are symmetric, S'' and u_j'' change sign.
    const Scalar sigma = dt * b.inv_tb;
    const Scalar rho = r * b.inv_tb;
    const auto ramp = [&](Scalar y, Scalar rate, Scalar sign) {
      return Ramp{b.tb * rate * y * y * y * (Scalar(1) - Scalar(0.5) * y),
                  sign * rate * y * y * (Scalar(3) - Scalar(2) * y), rate * b.inv_tb * Scalar(6) * y * (Scalar(1) - y),
                  sign * rate * b.inv_tb * b.inv_tb * (Scalar(6) - Scalar(12) * y)};
    };
    beta = ramp(rho, b.rate_in, Scalar(-1));
    gamma = ramp(sigma, b.rate_out, Scalar(1));
    const Scalar y = first_half ? sigma : rho;
    const Scalar sign = first_half ? Scalar(1) : Scalar(-1);
    const Scalar y2 = y * y;
    const Scalar y_m = Scalar(1) - y;
    const Scalar quintic = y2 * y * (Scalar(10) + y * (Scalar(-15) + Scalar(6) * y));
    u = {first_half ? quintic : Scalar(1) - quintic, Scalar(30) * y2 * y_m * y_m * b.inv_tb,
         sign * Scalar(60) * y * y_m * (Scalar(1) - Scalar(2) * y) * b.inv_tb * b.inv_tb,
         Scalar(60) * (Scalar(1) - Scalar(6) * y + Scalar(6) * y2) * b.inv_tb * b.inv_tb * b.inv_tb};
    const Scalar g = b.tb * b.tb * y2 * y * (Scalar(1) - Scalar(0.5) * y);
    s.x = first_half ? Vector3(b.x_start + dt * in.velocity + g * b.accel)
                     : Vector3(b.x_end - r * out.velocity + g * b.accel);
    if constexpr (kOrder >= 1) {
      const Scalar ramp_v = b.tb * y2 * (Scalar(3) - Scalar(2) * y);
      s.v = first_half ? Vector3(in.velocity + ramp_v * b.accel) : Vector3(out.velocity - ramp_v * b.accel);
    }
    if constexpr (kOrder >= 2) s.a = (Scalar(6) * y * y_m) * b.accel;
    if constexpr (kOrder >= 3) jerk = (sign * b.inv_tb * (Scalar(6) - Scalar(12) * y)) * b.accel;
  }

  // q_ij = slerp(q_i, q_j; u_ij) = exp(-(1 - u_ij) theta_ij n_ij) q_j and
  // q_jk = exp(u_jk theta_jk n_jk) q_j (eqs. 18-19).
  const SinCos<Scalar> sc1 = sin_cos(beta.f * in.theta);
  const SinCos<Scalar> sc2 = sin_cos(gamma.f * out.theta);
  const Scalar c1 = sc1.cos;
  const Scalar s1 = sc1.sin;
  const Scalar c2 = sc2.cos;
  const Scalar s2 = sc2.sin;
  const Vector4& qj = q_knot.coeffs();
  const Vector4 q1 = c1 * qj - s1 * in.turn_end;
  const Vector4 q2 = c2 * qj + s2 * out.turn_start;

  const Vector4 d = q1 - q2;
  const Scalar lambda = Scalar(0.5) * d.squaredNorm();
  const SlerpWeights<Scalar> w = slerp_weights<kOrder>(u.f, lambda);
  s.q.coeffs() = w.a.f * q1 + w.b.f * q2;
  if constexpr (kLevel == Eval::Pose) return;

  // n_ij (x) q_ij and n_jk (x) q_jk (n (x) n = -1); q_ij' = -(1 - u_ij)' theta_ij n_ij (x) q_ij.
  const Vector4 n1q1 = c1 * in.turn_end + s1 * qj;
  const Vector4 n2q2 = c2 * out.turn_start - s2 * qj;
  const Vector4 q1_d = (-beta.d * in.theta) * n1q1;
  const Vector4 q2_d = (gamma.d * out.theta) * n2q2;
  const Vector4 d_d = q1_d - q2_d;
  const Scalar lambda_d = d.dot(d_d);
  const Scalar a_d = w.a.f_u * u.d + w.a.f_l * lambda_d;
  const Scalar b_d = w.b.f_u * u.d + w.b.f_l * lambda_d;
  const Quaternion q_d(w.a.f * q1_d + w.b.f * q2_d + a_d * q1 + b_d * q2);
  s.omega = angular_velocity(s.q, q_d);
  if constexpr (kLevel == Eval::Velocity) return;

  const Vector4 q1_dd = (-beta.dd * in.theta) * n1q1 - (beta.d * beta.d * in.theta_sq) * q1;
  const Vector4 q2_dd = (gamma.dd * out.theta) * n2q2 - (gamma.d * gamma.d * out.theta_sq) * q2;
  const Vector4 d_dd = q1_dd - q2_dd;
  const Scalar lambda_dd = d_d.squaredNorm() + d.dot(d_dd);
  const Scalar a_dd = w.a.f_uu * u.d * u.d + Scalar(2) * w.a.f_ul * u.d * lambda_d + w.a.f_ll * lambda_d * lambda_d +
                      w.a.f_u * u.dd + w.a.f_l * lambda_dd;
  const Scalar b_dd = w.b.f_uu * u.d * u.d + Scalar(2) * w.b.f_ul * u.d * lambda_d + w.b.f_ll * lambda_d * lambda_d +
                      w.b.f_u * u.dd + w.b.f_l * lambda_dd;
  const Quaternion q_dd(w.a.f * q1_dd + w.b.f * q2_dd + Scalar(2) * (a_d * q1_d + b_d * q2_d) + a_dd * q1 + b_dd * q2);
  s.alpha = angular_acceleration(s.q, q_dd);
  if constexpr (kLevel == Eval::Acceleration) return;

  // With phi = (1 - u_ij) theta_ij: q_ij''' = (phi'^3 - phi''') n_ij (x) q_ij - 3 phi' phi'' q_ij,
  // q_jk''' likewise with the turn reversed; the third derivative of a q_ij + b q_jk; and
  // angular jerk = vec(2 q''' (x) q* + 2 q'' (x) q'*) (the other terms of the product rule are real).
  const Scalar p1 = beta.d * in.theta;
  const Scalar p2 = gamma.d * out.theta;
  const Vector4 q1_ddd = (p1 * p1 * p1 - beta.ddd * in.theta) * n1q1 - (Scalar(3) * p1 * beta.dd * in.theta) * q1;
  const Vector4 q2_ddd = (gamma.ddd * out.theta - p2 * p2 * p2) * n2q2 - (Scalar(3) * p2 * gamma.dd * out.theta) * q2;
  const Scalar lambda_ddd = Scalar(3) * d_d.dot(d_dd) + d.dot(q1_ddd - q2_ddd);
  const auto third = [&](const SlerpWeight<Scalar>& f) {
    return f.f_uuu * u.d * u.d * u.d + Scalar(3) * f.f_uul * u.d * u.d * lambda_d +
           Scalar(3) * f.f_ull * u.d * lambda_d * lambda_d + f.f_lll * lambda_d * lambda_d * lambda_d +
           Scalar(3) * f.f_uu * u.d * u.dd + Scalar(3) * f.f_ul * (u.dd * lambda_d + u.d * lambda_dd) +
           Scalar(3) * f.f_ll * lambda_d * lambda_dd + f.f_u * u.ddd + f.f_l * lambda_ddd;
  };
  const Scalar a_ddd = third(w.a);
  const Scalar b_ddd = third(w.b);
  const Quaternion q_ddd(w.a.f * q1_ddd + w.b.f * q2_ddd + Scalar(3) * (a_d * q1_dd + b_d * q2_dd) +
                         Scalar(3) * (a_dd * q1_d + b_dd * q2_d) + a_ddd * q1 + b_ddd * q2);
  s.angular_jerk = Scalar(2) * (vec_multiply_conjugate(q_ddd, s.q) + vec_multiply_conjugate(q_dd, q_d));
  s.jerk = jerk;
}

}  // namespace detail

}  // namespace spb
