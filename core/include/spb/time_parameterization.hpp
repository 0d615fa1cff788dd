#pragma once
// Time parameterization: waypoint times t and blend times tb for the spherical parabolic blend
// trajectory (trajectory.hpp) computed from speed and acceleration limits, so that the
// trajectory respects every limit at every instant.
//
// Model (NOTES.md 5-7). Blend centres are the virtual waypoint at t0 + tb0/2, the interior
// waypoints, and the virtual waypoint at tn - tbn/2. Between consecutive centres k, k+1 the
// motion is a constant-axis, constant-speed segment of duration D_k with translation
// v_k = (x_{k+1} - x_k)/D_k and rotation vector rate w_k = Log(q_{k+1} q_k*)/D_k (the virtual
// segments at both ends are at rest). Blend windows must fit: (tb_k + tb_{k+1})/2 <= D_k.
//
// Translation inside blend j (tb = tb_j, v1 = v_{j-1}, v2 = v_j): constant acceleration
// (v2 - v1)/tb, speed between |v1| and |v2|, deviation from x_j at t_j = |v2 - v1| tb/8. Exact.
//
// Rotation inside blend j. With tau the time since the blend start, sigma = tau/tb in [0, 1],
// W1 = w1 tb/2, W2 = w2 tb/2, c_i = |W_i|, n_i = W_i/c_i, and the waypoint q_j as origin:
//   A = Exp(-a n1) q_j,  a = c1 (1 - sigma)^2      (the first slerp, eq. 18)
//   B = Exp( b n2) q_j,  b = c2 sigma^2            (the second slerp, eq. 19)
//   q = Exp(s r) A,  r = Log(B A*),  s = u_j(sigma) = 2 sigma^2 or 1 - 2 (1 - sigma)^2  (eq. 20)
// Primes are d/dsigma; omega = omega'/tb and alpha = alpha''/tb^2 in SI units.
// Linear part. If n1 and n2 commute (parallel, or one side at rest as in the end blends) the
// rotation vector is exactly phi = f1 W1 + f2 W2 with f1 = (s - 1)(1 - sigma)^2, f2 = s sigma^2:
//   first half:  f1 = 2s^4 - 4s^3 + s^2 + 2s - 1,  f2 = 2s^4             (s = sigma)
//   second half: f1 = -2p^4,  f2 = -(2p^4 - 4p^3 + p^2 + 2p - 1)        (p = 1 - sigma)
// so omega_lin = (f1' w1 + f2' w2)/2 does not depend on tb (up to 4.4 % above max(|w1|, |w2|)
// at an end blend, 4.8 % for two equal collinear segments) and alpha_lin = (f1'' w1 + f2'' w2)
// /(2 tb) (3 |w|/tb at an end blend, 5 |w|/tb for a reversal). Its supremum over a piece of
// width h around sigma_m is bounded by max(|P(m) +- P'(m) h/2|) + |P''| h^2/8 (P quadratic).
// Remainder. In general alpha = J(z) z'' + J(z)' z' + omega_P x R_P omega_A + R_P alpha_A with
// z = s r, J the left Jacobian of SO(3), P = Exp(z), omega_A = -a' n1, alpha_A = -a'' n1, and
// r' = J^-1(r) omega_C, omega_C = b' n2 + a' R_C n1 (C = B A*). With rho >= |r| (|r| <= a + b),
// kappa = (rho/2)/sin(rho/2) = ||J^-1(r)||, mu = ||J^-1(r) - I|| = sqrt((1 - (rho/2)cot(rho/2))^2
// + rho^2/4), ||J(z) - I|| <= |z|/2, ||J(z)'|| <= |z'|/2 (J = int_0^1 exp(l [z]x) dl), ||R - I||
// <= angle, and |r - r0| <= int_0^sigma |r' - r0'| (r = r0 = a n1 at sigma = 0), subtracting the
// linear part leaves a remainder bounded on each piece by sums of products of the suprema of
// a, b, |a'|, |b'|, a'', b'', s, |s'|, |s''| (monotone on each piece, so suprema sit at piece
// ends); see spherical_blend_bound below for the exact sum. The remainder is O(c^2)/tb^2; the
// bound is exact (remainder 0) when one side is at rest (end blends, pure translations) and
// conservative otherwise: bound / true peak of |alpha| averages 1.05, 1.3, 2.0 and 3.4 for
// c1 + c2 in [0, 0.1), [0.1, 0.5), [0.5, 1), [1, 2] (time_parameterization_test measures it
// against the trajectory). Blends are capped at c1 + c2 <= kMaxBlendHalfAngle (so A.B > 0:
// the third slerp never goes the long way).
// Rotational deviation at t_j: q(t_j) is the geodesic midpoint of A and B, whose distances from
// q_j are c1/4 and c2/4; by convexity of distance within pi/2 on S^3 it is at most (c1 + c2)/8.
//
// C2 profile (docs/c2-blends.md). Translation, exact: speed between |v1| and |v2|, peak
// acceleration 1.5 |v2 - v1|/tb at the blend middle, peak jerk 6 |v2 - v1|/tb^2 at its ends,
// deviation 3 |v2 - v1| tb/32. Rotation: q(t_j) is the geodesic midpoint of A and B, now
// 3 c1/16 and 3 c2/16 from q_j, so the deviation is at most 3 (c1 + c2)/32. |omega|,
// |d omega/dt| and the angular jerk come from c2_blend_bound: the trajectory's own exact
// values at 65 instants of the blend, each raised by a quarter of the largest second
// difference of its samples (the interpolation error h^2/8 |f''| with |f''| taken as twice
// the sampled second differences over h^2). That margin assumes the sampled second
// differences see the curvature; it is a dense-sample bound, not a proof like the
// parabolic one above, and time_parameterization_test checks it against 513 samples.
//
// Search. Segment durations start at the speed limits; each pass sizes every blend to the
// smallest tb meeting its acceleration limits (translation exactly, rotation with the certified
// bound), then lengthens segments whose blends overlap, or whose blends cannot meet a limit at
// any tb (angular speed overshoot, deviation, fixed blend time). O(n) per pass, a bounded number
// of passes, no heap.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <type_traits>

#include "spb/quaternion.hpp"
#include "spb/result.hpp"
#include "spb/trajectory.hpp"

namespace spb {

/// Speed and acceleration limits of the tool. SI units; every value finite and > 0.
template <class Scalar>
struct MotionLimits {
  Scalar max_speed{};              ///< linear speed |v| (m/s)
  Scalar max_accel{};              ///< linear acceleration |a| (m/s^2)
  Scalar max_angular_speed{};      ///< angular speed |omega| (rad/s)
  Scalar max_angular_accel{};      ///< angular acceleration |d omega/dt| (rad/s^2)
  /// Linear jerk |da/dt| (m/s^3); infinite (the default): no limit. C2 profile only.
  Scalar max_jerk = std::numeric_limits<Scalar>::infinity();
  /// Angular jerk |d alpha/dt| (rad/s^3); infinite (the default): no limit. C2 profile only.
  Scalar max_angular_jerk = std::numeric_limits<Scalar>::infinity();
};

/// A waypoint without times: pose plus optional per-waypoint blend constraints.
template <class Scalar>
struct PoseWaypoint {
  Eigen::Matrix<Scalar, 3, 1> x = Eigen::Matrix<Scalar, 3, 1>::Zero();  ///< position (m, world)
  Eigen::Quaternion<Scalar> q = Eigen::Quaternion<Scalar>::Identity();  ///< unit, tool in world
  Scalar blend_time = 0;  ///< 0: computed; > 0: fixed blend time (s)
  /// Largest distance (m) between the trajectory at t_j and x_j; interior waypoints only.
  Scalar max_deviation = std::numeric_limits<Scalar>::infinity();
  /// Largest rotation angle (rad) between the trajectory at t_j and q_j; interior only.
  Scalar max_angular_deviation = std::numeric_limits<Scalar>::infinity();
};

/// Upper bounds of |omega| (rad/s), |d omega/dt| (rad/s^2) and, for the C2 profile, the
/// angular jerk (rad/s^3) over one blend.
template <class Scalar>
struct SphericalBlendBound {
  Scalar angular_speed{};
  Scalar angular_accel{};
  Scalar angular_jerk{};
};

/// Largest c1 + c2 (rad) of a rotational blend (see the header comment); keeps |r| < pi.
template <class Scalar>
inline constexpr Scalar kMaxBlendHalfAngle = Scalar(2);

namespace detail {

template <class Scalar>
using Vec3 = Eigen::Matrix<Scalar, 3, 1>;

/// Pieces per half blend for the piecewise bounds; more is tighter and slower.
inline constexpr int kBoundPieces = 12;

/// f1 and f2 of the header comment and their derivatives 0..4 at sigma, on half `second`.
template <class Scalar>
struct BlendShape {
  Scalar f1[5];
  Scalar f2[5];
};

template <class Scalar>
BlendShape<Scalar> blend_shape(Scalar sigma, bool second) noexcept {
  // g(x) = 2x^4 - 4x^3 + x^2 + 2x - 1 and its derivatives; h(x) = 2x^4.
  auto g = [](Scalar x, Scalar* d) {
    d[0] = (((Scalar(2) * x - Scalar(4)) * x + Scalar(1)) * x + Scalar(2)) * x - Scalar(1);
    d[1] = ((Scalar(8) * x - Scalar(12)) * x + Scalar(2)) * x + Scalar(2);
    d[2] = (Scalar(24) * x - Scalar(24)) * x + Scalar(2);
    d[3] = Scalar(48) * x - Scalar(24);
    d[4] = Scalar(48);
  };
  auto h = [](Scalar x, Scalar* d) {
    d[0] = Scalar(2) * x * x * x * x;
    d[1] = Scalar(8) * x * x * x;
    d[2] = Scalar(24) * x * x;
    d[3] = Scalar(48) * x;
    d[4] = Scalar(48);
  };
  BlendShape<Scalar> r{};
  if (!second) {
    g(sigma, r.f1);
    h(sigma, r.f2);
  } else {
    // f1(sigma) = -h(p), f2(sigma) = -g(p), p = 1 - sigma; d/dsigma = -d/dp.
    const Scalar p = Scalar(1) - sigma;
    Scalar dg[5];
    Scalar dh[5];
    g(p, dg);
    h(p, dh);
    Scalar sign = Scalar(-1);
    for (int i = 0; i < 5; ++i) {
      r.f1[i] = sign * dh[i];
      r.f2[i] = sign * dg[i];
      sign = -sign;
    }
  }
  return r;
}

}  // namespace detail

/// Certified bounds on |omega| and |alpha| over the rotational blend between segments rotating
/// at w_in and w_out (rotation-vector rates, rad/s, world frame) with blend time tb (s, > 0).
/// Requires (|w_in| + |w_out|) tb/2 <= kMaxBlendHalfAngle; returns infinities otherwise, and
/// for non-finite inputs. Exact (up to the piecewise polynomial bound, < 0.1 %) when w_in or
/// w_out is zero. Real-time safe (fixed work, no heap).
template <class Scalar>
SphericalBlendBound<Scalar> spherical_blend_bound(const Eigen::Matrix<Scalar, 3, 1>& w_in,
                                                  const Eigen::Matrix<Scalar, 3, 1>& w_out,
                                                  Scalar tb) noexcept {
  using Vec3 = detail::Vec3<Scalar>;
  constexpr Scalar kInf = std::numeric_limits<Scalar>::infinity();
  const Scalar c1 = w_in.norm() * tb / Scalar(2);
  const Scalar c2 = w_out.norm() * tb / Scalar(2);
  if (!(tb > Scalar(0)) || !std::isfinite(c1) || !std::isfinite(c2) ||
      c1 + c2 > kMaxBlendHalfAngle<Scalar>) {
    return {kInf, kInf};
  }
  const Vec3 W1 = w_in * (tb / Scalar(2));
  const Vec3 W2 = w_out * (tb / Scalar(2));
  const bool exact = c1 == Scalar(0) || c2 == Scalar(0);
  constexpr int kN = detail::kBoundPieces;
  const Scalar h = Scalar(1) / Scalar(2 * kN);
  Scalar best_w = 0;
  Scalar best_a = 0;
  Scalar r_acc = 0;  // bound on |r - r0| at the start of the current piece
  for (int half = 0; half < 2; ++half) {
    const bool second = half == 1;
    for (int p = 0; p < kN; ++p) {
      const Scalar sa = Scalar(half) / Scalar(2) + Scalar(p) * h;
      const Scalar sb = sa + h;
      const Scalar sm = sa + h / Scalar(2);
      const auto f = detail::blend_shape(sm, second);
      const Vec3 Q = f.f1[1] * W1 + f.f2[1] * W2;
      const Vec3 P = f.f1[2] * W1 + f.f2[2] * W2;
      const Vec3 P1 = f.f1[3] * W1 + f.f2[3] * W2;
      const Scalar P2 = (f.f1[4] * W1 + f.f2[4] * W2).norm();
      const Scalar hh = h / Scalar(2);
      const Scalar lin_a = std::max((P + P1 * hh).norm(), (P - P1 * hh).norm()) + P2 * hh * hh / Scalar(2);
      const Scalar lin_w = std::max((Q + P * hh).norm(), (Q - P * hh).norm()) +
                           P1.norm() * hh * hh / Scalar(2) + P2 * hh * hh * hh / Scalar(6);
      Scalar e_a = 0;
      Scalar e_w = 0;
      if (!exact) {
        const Scalar A0 = c1 * (Scalar(1) - sa) * (Scalar(1) - sa);
        const Scalar B0 = c2 * sb * sb;
        const Scalar A1 = Scalar(2) * c1 * (Scalar(1) - sa);
        const Scalar B1 = Scalar(2) * c2 * sb;
        const Scalar A2 = Scalar(2) * c1;
        const Scalar B2 = Scalar(2) * c2;
        const Scalar S0 = second ? Scalar(1) - Scalar(2) * (Scalar(1) - sb) * (Scalar(1) - sb)
                                 : Scalar(2) * sb * sb;
        const Scalar S1 = second ? Scalar(4) * (Scalar(1) - sa) : Scalar(4) * sb;
        const Scalar S2 = Scalar(4);
        const Scalar rho = A0 + B0;
        const Scalar x = rho / Scalar(2);
        Scalar kappa;
        Scalar one_minus_h;
        if (x < Scalar(1e-3)) {
          kappa = Scalar(1) + x * x / Scalar(6);
          one_minus_h = x * x / Scalar(3) + x * x * x * x / Scalar(45);
        } else {
          kappa = x / std::sin(x);
          one_minus_h = Scalar(1) - x * std::cos(x) / std::sin(x);
        }
        const Scalar mu = std::sqrt(one_minus_h * one_minus_h + x * x);
        const Scalar wc = A1 + B1;                       // |omega_C|
        const Scalar rd = kappa * wc;                    // |r'|
        const Scalar dr1 = mu * wc + A1 * rho;           // |r' - r0'|
        const Scalar ac = B2 + A1 * wc + A2;             // |alpha_C|
        const Scalar dr2 = kappa * kappa * rd * wc / Scalar(2) + mu * ac + A1 * wc + A2 * rho;
        const Scalar r0 = r_acc + h * dr1;               // |r - r0| on this piece
        r_acc = r0;
        const Scalar rdd = A2 + B2 + dr2;                // |r''|
        const Scalar z0 = S0 * rho;
        const Scalar z1 = S1 * rho + S0 * rd;
        const Scalar z2 = S2 * rho + Scalar(2) * S1 * rd + S0 * rdd;
        e_a = z0 * z2 / Scalar(2) + S2 * r0 + Scalar(2) * S1 * dr1 + S0 * dr2 +
              z1 * z1 / Scalar(2) + z1 * A1 + z0 * A2;
        e_w = z0 * z1 / Scalar(2) + S1 * r0 + S0 * dr1 + z0 * A1;
      }
      best_a = std::max(best_a, lin_a + e_a);
      best_w = std::max(best_w, lin_w + e_w);
    }
  }
  return {best_w / tb, best_a / (tb * tb)};
}

/// Bounds on |omega|, |alpha| and the angular jerk over the C2 blend between segments rotating
/// at w_in and w_out (rad/s, world) with blend time tb (s, > 0), by the dense-sample rule of
/// the header comment. Same domain as spherical_blend_bound (infinities outside it). No heap;
/// fixed work (one small trajectory, 65 samples).
template <class Scalar>
SphericalBlendBound<Scalar> c2_blend_bound(const Eigen::Matrix<Scalar, 3, 1>& w_in,
                                           const Eigen::Matrix<Scalar, 3, 1>& w_out, Scalar tb) noexcept {
  constexpr Scalar kInf = std::numeric_limits<Scalar>::infinity();
  const Scalar ws = w_in.norm() + w_out.norm();
  if (!(tb > Scalar(0)) || !std::isfinite(ws * tb) || ws * tb / Scalar(2) > kMaxBlendHalfAngle<Scalar>) {
    return {kInf, kInf, kInf};
  }
  // Segments of length tb/2 + e around the blend (the rates alone shape it), end blends e.
  const Scalar e = Scalar(1e-3) * tb;
  const Scalar d = tb / Scalar(2) + e;
  std::array<Waypoint<Scalar>, 3> w{};
  w[0].tb = e;
  w[1].t = e / Scalar(2) + d;
  w[1].tb = tb;
  w[1].q = from_rotation_vector<Scalar>(Eigen::Matrix<Scalar, 3, 1>(w_in * d));
  w[2].t = w[1].t + d + e / Scalar(2);
  w[2].tb = e;
  w[2].q = from_rotation_vector<Scalar>(Eigen::Matrix<Scalar, 3, 1>(w_out * d)) * w[1].q;
  Trajectory<3, Scalar> blend;
  if (!blend.generate(w, BlendProfile::C2).ok()) return {kInf, kInf, kInf};
  constexpr int kSteps = 64;
  const Scalar start = blend.piece_start(2);
  const Scalar end = blend.piece_start(3);
  Eigen::Matrix<Scalar, 3, 1> f[3][3];
  for (auto& row : f) {
    for (auto& v : row) v.setZero();
  }
  Scalar peak[3] = {};
  Scalar curvature[3] = {};
  TrajectoryCursor cursor;
  for (int k = 0; k <= kSteps; ++k) {
    const Scalar t = k == kSteps ? std::nextafter(end, start) : start + (end - start) * Scalar(k) / Scalar(kSteps);
    const Sample<Scalar> s = blend.template evaluate<Eval::Jerk>(t, cursor);
    const Eigen::Matrix<Scalar, 3, 1> now[3] = {s.omega, s.alpha, s.angular_jerk};
    for (int i = 0; i < 3; ++i) {
      f[i][0] = f[i][1];
      f[i][1] = f[i][2];
      f[i][2] = now[i];
      peak[i] = std::max(peak[i], now[i].norm());
      if (k >= 2) curvature[i] = std::max(curvature[i], (f[i][2] - Scalar(2) * f[i][1] + f[i][0]).norm());
    }
  }
  return {peak[0] + curvature[0] / Scalar(4), peak[1] + curvature[1] / Scalar(4), peak[2] + curvature[2] / Scalar(4)};
}

/// Computes waypoint and blend times from limits for at most Capacity waypoints. Holds its
/// work arrays (allocate it statically or as a member); no heap. Not real-time safe in the
/// sense of a fixed per-cycle budget: O(n) work per pass, at most kMaxPasses passes.
template <int Capacity, class Scalar = double>
class TimeParameterization {
 public:
  static_assert(Capacity >= 2, "a trajectory needs at least two waypoints");
  using Vec3 = detail::Vec3<Scalar>;
  static constexpr int kMaxPasses = 400;
  /// Iterations of the per-blend search for the rotational blend time.
  static constexpr int kMaxBlendIterations = 60;
  /// Smallest blend time as a fraction of the shorter adjacent segment (blends that need no
  /// acceleration at all still need tb > 0).
  static constexpr Scalar kMinBlendFraction = Scalar(1e-3);

  /// Times the waypoints with one set of limits. Writes out[0..n) with t (t0 = 0) and tb.
  /// Errors (index = offending waypoint, or -1): TooFewWaypoints, CapacityExceeded (more than
  /// Capacity waypoints or out too small), NonFinite, NotUnitQuaternion, NonPositiveBlend
  /// (negative blend_time), InfeasibleLimits (a limit or deviation <= 0, or no timing found),
  /// ZeroLengthSegment (waypoint equal to the previous one in position and orientation),
  /// InvalidArgument (a finite jerk limit with the parabolic profile, whose jerk is unbounded).
  /// The times are for the given profile: generate the trajectory with the same one.
  Status compute(std::span<const PoseWaypoint<Scalar>> waypoints, const MotionLimits<Scalar>& limits,
                 std::span<Waypoint<Scalar>> out, BlendProfile profile = BlendProfile::Parabolic) noexcept {
    profile_ = profile;
    return run(waypoints, &limits, 0, out);
  }

  /// As above with limits per waypoint (limits.size() == waypoints.size(), else
  /// InvalidArgument): waypoint j's limits hold on its blend and on both adjacent segments.
  Status compute(std::span<const PoseWaypoint<Scalar>> waypoints,
                 std::span<const MotionLimits<Scalar>> limits,
                 std::span<Waypoint<Scalar>> out, BlendProfile profile = BlendProfile::Parabolic) noexcept {
    if (limits.size() != waypoints.size()) return {Error::InvalidArgument, -1};
    profile_ = profile;
    return run(waypoints, limits.data(), 1, out);
  }

  /// Passes the last successful compute() needed.
  [[nodiscard]] int passes() const noexcept { return passes_; }

 private:
  static constexpr Scalar kEps = std::numeric_limits<Scalar>::epsilon();
  // Same tolerance as Trajectory::kUnitNormTolerance.
  static constexpr Scalar kUnitTolerance = std::is_same_v<Scalar, float> ? Scalar(1e-5) : Scalar(1e-6);

  static bool finite_limits(const MotionLimits<Scalar>& l) noexcept {
    return std::isfinite(l.max_speed) && std::isfinite(l.max_accel) && std::isfinite(l.max_angular_speed) &&
           std::isfinite(l.max_angular_accel) && !std::isnan(l.max_jerk) && !std::isnan(l.max_angular_jerk);
  }
  static bool positive_limits(const MotionLimits<Scalar>& l) noexcept {
    return l.max_speed > 0 && l.max_accel > 0 && l.max_angular_speed > 0 && l.max_angular_accel > 0 &&
           l.max_jerk > 0 && l.max_angular_jerk > 0;
  }
  bool c2() const noexcept { return profile_ == BlendProfile::C2; }
  SphericalBlendBound<Scalar> rotation_bound(const Vec3& w1, const Vec3& w2, Scalar tb) const noexcept {
    return c2() ? c2_blend_bound(w1, w2, tb) : spherical_blend_bound(w1, w2, tb);
  }

  struct BlendOutcome {
    Scalar tb = 0;
    Scalar grow_in = 1;   // > 1: segment j-1 must become this much slower
    Scalar grow_out = 1;  // > 1: segment j must become this much slower
  };

  // Smallest feasible blend for waypoint j with the current segment durations, or the factors
  // by which its adjacent segments must slow down before one exists.
  BlendOutcome size_blend(int j, int n, const PoseWaypoint<Scalar>& wp, const MotionLimits<Scalar>& l) const noexcept {
    constexpr Scalar kInf = std::numeric_limits<Scalar>::infinity();
    const Scalar min_grow = Scalar(1) + Scalar(64) * kEps;
    const Vec3 zero = Vec3::Zero();
    const Vec3 v1 = j > 0 ? Vec3(dx_[j - 1] / d_[j - 1]) : zero;
    const Vec3 v2 = j < n - 1 ? Vec3(dx_[j] / d_[j]) : zero;
    const Vec3 w1 = j > 0 ? Vec3(rv_[j - 1] / d_[j - 1]) : zero;
    const Vec3 w2 = j < n - 1 ? Vec3(rv_[j] / d_[j]) : zero;
    const bool interior = j > 0 && j < n - 1;
    const Scalar dv = (v2 - v1).norm();
    const Scalar ws = w1.norm() + w2.norm();
    BlendOutcome o;
    // Upper limits on tb: the deviations (interior waypoints) and the half-angle cap.
    Scalar hi_dev = kInf;
    // Deviation and peaks per unit |v2 - v1| (translation) and ws tb (rotation) by profile.
    const Scalar dev_trans = c2() ? Scalar(32) / Scalar(3) : Scalar(8);
    const Scalar dev_rot = c2() ? Scalar(64) / Scalar(3) : Scalar(16);
    if (interior && std::isfinite(wp.max_deviation) && dv > 0) hi_dev = dev_trans * wp.max_deviation / dv;
    if (interior && std::isfinite(wp.max_angular_deviation) && ws > 0)
      hi_dev = std::min(hi_dev, dev_rot * wp.max_angular_deviation / ws);
    const Scalar hi_cap = ws > 0 ? Scalar(2) * kMaxBlendHalfAngle<Scalar> / ws * (Scalar(1) - Scalar(64) * kEps) : kInf;
    const Scalar lo_trans = c2() ? std::max(Scalar(1.5) * dv / l.max_accel, std::sqrt(Scalar(6) * dv / l.max_jerk))
                                 : dv / l.max_accel;
    auto slow_both = [&](Scalar g) {
      o.grow_in = o.grow_out = std::max(g, min_grow);
      return o;
    };
    // Rotation-only trouble: slow the side(s) rotating at least half as fast as the faster.
    auto slow_rotation = [&](Scalar g) {
      g = std::min(std::max(g, Scalar(1.001)), Scalar(2));
      const Scalar top = std::max(w1.norm(), w2.norm());
      if (w1.norm() >= top / Scalar(2)) o.grow_in = g;
      if (w2.norm() >= top / Scalar(2)) o.grow_out = g;
      return o;
    };
    auto ratio = [&](const SphericalBlendBound<Scalar>& b) {
      return std::max({b.angular_accel / l.max_angular_accel, b.angular_speed / l.max_angular_speed,
                       b.angular_jerk / l.max_angular_jerk});
    };
    // Every rotational limit holds on the blend.
    auto meets = [&](const SphericalBlendBound<Scalar>& b) {
      return b.angular_accel <= l.max_angular_accel && b.angular_speed <= l.max_angular_speed &&
             b.angular_jerk <= l.max_angular_jerk;
    };
    if (wp.blend_time > 0) {
      // Fixed tb: with tb fixed, slowing both sides by g divides every rate by at least g.
      o.tb = wp.blend_time;
      Scalar g = std::max({Scalar(1), lo_trans / o.tb, o.tb / hi_dev, o.tb / hi_cap});
      if (c2() && dv > 0) g = std::max(g, Scalar(6) * dv / (o.tb * o.tb * l.max_jerk));
      if (ws > 0 && o.tb <= hi_cap) g = std::max(g, ratio(rotation_bound(w1, w2, o.tb)));
      return g > 1 ? slow_both(g) : o;
    }
    const Scalar floor_tb =
        kMinBlendFraction * std::min(j > 0 ? d_[j - 1] : d_[j], j < n - 1 ? d_[j] : d_[j - 1]);
    Scalar tb = std::max(lo_trans, floor_tb);
    if (ws > 0) {
      // The linear part of the bound is exactly K1/tb for the acceleration and constant for
      // the speed: evaluated at a tiny tb it gives a lower limit on tb and the speed overshoot.
      const Scalar ref_tb = Scalar(1e-3) * hi_cap;
      const SphericalBlendBound<Scalar> ref = rotation_bound(w1, w2, ref_tb);
      if (ref.angular_speed > l.max_angular_speed) {
        o.tb = std::min(tb, hi_cap);
        return slow_both(ref.angular_speed / l.max_angular_speed * (Scalar(1) + Scalar(1e-9)));
      }
      tb = std::max({tb, ref.angular_accel * ref_tb / l.max_angular_accel,
                     std::sqrt(ref.angular_jerk / l.max_angular_jerk) * ref_tb});
      // Fixed point tb <- tb * alpha_bound(tb) / alpha_max (exact for bounds K1/tb + K2),
      // forced upward by a step that doubles after a few iterations so that it ends.
      Scalar step = std::max(Scalar(1e-7), Scalar(64) * kEps);
      bool found = false;
      Scalar last = tb;
      for (int it = 0; it < kMaxBlendIterations && tb <= hi_cap; ++it) {
        const SphericalBlendBound<Scalar> b = rotation_bound(w1, w2, tb);
        last = tb;
        if (meets(b)) {
          found = true;
          break;
        }
        if (b.angular_speed > l.max_angular_speed) break;  // grows with tb: no larger tb helps
        tb = std::max({tb * b.angular_accel / l.max_angular_accel,
                       tb * std::sqrt(b.angular_jerk / l.max_angular_jerk), tb * (Scalar(1) + step)});
        if (it >= 8) step *= Scalar(2);
      }
      if (!found) {
        // Slowing both sides and the blend by g keeps c1, c2 and divides alpha by g^2.
        o.tb = std::min(last, hi_cap);
        const Scalar r = ratio(rotation_bound(w1, w2, o.tb));
        return slow_rotation(std::isfinite(r) ? std::sqrt(r) : Scalar(1.1));
      }
    }
    if (tb > hi_dev) {
      // Slowing both sides by g divides the needed tb by g and multiplies hi_dev by g.
      o.tb = hi_dev;
      return slow_both(std::max(std::sqrt(tb / hi_dev), Scalar(1.001)));
    }
    o.tb = tb;
    return o;
  }

  // Writes t and tb. Rounding in t_(k+1) = t_k + duration can make touching blend windows
  // overlap by an ulp in the trajectory's own check, so t_(k+1) is nudged up until it passes.
  Status write_times(std::span<const PoseWaypoint<Scalar>> wps, int n, std::span<Waypoint<Scalar>> out) noexcept {
    const int m = n - 1;
    const Scalar half = Scalar(0.5);
    Scalar t = 0;
    for (int j = 0; j < n; ++j) {
      Waypoint<Scalar>& o = out[static_cast<std::size_t>(j)];
      o.tb = tb_[j];
      o.x = wps[static_cast<std::size_t>(j)].x;
      o.q = q_[j];
      if (j > 0) {
        const Waypoint<Scalar>& p = out[static_cast<std::size_t>(j - 1)];
        const Scalar end_prev = j - 1 == 0 ? p.t + p.tb : p.t + half * p.tb;
        for (int ulp = 0; ulp < 64; ++ulp) {
          const Scalar begin = j == m ? t - o.tb : t - half * o.tb;
          if (end_prev <= begin && t > p.t) break;
          t = std::nextafter(t, std::numeric_limits<Scalar>::infinity());
        }
      }
      o.t = t;
      if (!std::isfinite(o.t) || !std::isfinite(o.tb) || !(o.tb > 0)) return {Error::InfeasibleLimits, j};
      if (j < m) {
        Scalar seg = d_[j];
        if (j == 0) seg += tb_[0] * half;
        if (j == m - 1) seg += tb_[n - 1] * half;
        t += seg;
      }
    }
    return {};
  }

  Status run(std::span<const PoseWaypoint<Scalar>> wps, const MotionLimits<Scalar>* limits, int stride,
             std::span<Waypoint<Scalar>> out) noexcept {
    const std::size_t count = wps.size();
    if (count < 2) return {Error::TooFewWaypoints, -1};
    if (count > static_cast<std::size_t>(Capacity)) return {Error::CapacityExceeded, Capacity};
    if (out.size() < count) return {Error::CapacityExceeded, static_cast<std::int32_t>(out.size())};
    const int n = static_cast<int>(count);
    auto lim = [&](int j) -> const MotionLimits<Scalar>& { return limits[j * stride]; };
    for (int j = 0; j < n; ++j) {
      const PoseWaypoint<Scalar>& w = wps[static_cast<std::size_t>(j)];
      const MotionLimits<Scalar>& l = lim(j);
      if (!w.x.allFinite() || !w.q.coeffs().allFinite() || std::isnan(w.blend_time) ||
          std::isnan(w.max_deviation) || std::isnan(w.max_angular_deviation) || !std::isfinite(w.blend_time)) {
        return {Error::NonFinite, j};
      }
      if (!finite_limits(l)) return {Error::NonFinite, stride ? j : -1};
      if (!positive_limits(l)) return {Error::InfeasibleLimits, stride ? j : -1};
      if (!c2() && (std::isfinite(l.max_jerk) || std::isfinite(l.max_angular_jerk))) {
        return {Error::InvalidArgument, stride ? j : -1};
      }
      if (std::abs(w.q.norm() - Scalar(1)) > kUnitTolerance) return {Error::NotUnitQuaternion, j};
      if (w.blend_time < 0) return {Error::NonPositiveBlend, j};
      if (!(w.max_deviation > 0) || !(w.max_angular_deviation > 0)) return {Error::InfeasibleLimits, j};
      q_[j] = w.q.normalized();
      if (j > 0 && q_[j - 1].dot(q_[j]) < 0) q_[j].coeffs() = -q_[j].coeffs();
    }
    for (int k = 0; k + 1 < n; ++k) {
      const auto& a = wps[static_cast<std::size_t>(k)];
      const auto& b = wps[static_cast<std::size_t>(k + 1)];
      dx_[k] = b.x - a.x;
      rv_[k] = rotation_vector(Eigen::Quaternion<Scalar>(q_[k + 1] * q_[k].conjugate()));
      const Scalar len = dx_[k].norm();
      const Scalar ang = rv_[k].norm();
      const Scalar scale = Scalar(1) + std::max(a.x.norm(), b.x.norm());
      if (len <= Scalar(16) * kEps * scale && ang <= Scalar(16) * kEps) {
        return {Error::ZeroLengthSegment, k + 1};
      }
      if (len <= Scalar(16) * kEps * scale) dx_[k].setZero();
      if (ang <= Scalar(16) * kEps) rv_[k].setZero();
      const MotionLimits<Scalar>& la = lim(k);
      const MotionLimits<Scalar>& lb = lim(k + 1);
      d_[k] = std::max(dx_[k].norm() / std::min(la.max_speed, lb.max_speed),
                       rv_[k].norm() / std::min(la.max_angular_speed, lb.max_angular_speed));
      if (!(d_[k] > 0) || !std::isfinite(d_[k])) return {Error::InfeasibleLimits, k + 1};
    }
    const int m = n - 1;
    for (int pass = 0; pass < kMaxPasses; ++pass) {
      for (int k = 0; k < m; ++k) grow_[k] = 1;
      for (int j = 0; j < n; ++j) {
        const BlendOutcome o = size_blend(j, n, wps[static_cast<std::size_t>(j)], lim(j));
        tb_[j] = o.tb;
        if (j > 0) grow_[j - 1] = std::max(grow_[j - 1], o.grow_in);
        if (j < m) grow_[j] = std::max(grow_[j], o.grow_out);
      }
      bool done = true;
      for (int k = 0; k < m; ++k) {
        const Scalar ratio = (tb_[k] + tb_[k + 1]) / (Scalar(2) * d_[k]);
        if (ratio > Scalar(1) - Scalar(16) * kEps) {
          grow_[k] = std::max(grow_[k], std::max(std::sqrt(ratio), Scalar(1)) * (Scalar(1) + Scalar(1e-6)));
        }
        if (grow_[k] > 1) done = false;
      }
      if (done) {
        passes_ = pass + 1;
        return write_times(wps, n, out);
      }
      for (int k = 0; k < m; ++k) {
        d_[k] *= grow_[k];
        if (!std::isfinite(d_[k])) return {Error::InfeasibleLimits, k + 1};
      }
    }
    return {Error::InfeasibleLimits, -1};
  }

  static constexpr std::size_t kStorage = static_cast<std::size_t>(Capacity);
  Eigen::Quaternion<Scalar> q_[kStorage];
  Vec3 dx_[kStorage];
  Vec3 rv_[kStorage];
  Scalar d_[kStorage] = {};
  Scalar tb_[kStorage] = {};
  Scalar grow_[kStorage] = {};
  int passes_ = 0;
  BlendProfile profile_ = BlendProfile::Parabolic;
};

}  // namespace spb
