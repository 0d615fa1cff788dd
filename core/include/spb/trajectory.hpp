#pragma once
// Spherical parabolic blend trajectory (the paper's Sect. IV-V, with the corrections of
// NOTES.md). Rotation: constant-axis slerp between waypoints, and around each waypoint j the
// paper's blend q = slerp(q_ij, q_jk; u_j) with u_ij ramping down to 1, u_jk ramping up from 0
// and u_j of constant second derivative (eqs. 10-20, 29-30). Translation: straight lines with
// the classic parabolic blend over the same windows (NOTES 5). Virtual end waypoints (NOTES 6):
// q0 repeated at t0 + tb0/2 and qn at tn - tbn/2, so the first blend spans [t0, t0 + tb0], the
// last [tn - tbn, tn], and the motion starts and ends at rest. Outside [t0, tn] the end pose is
// held at rest (NOTES 8). BlendProfile::C2 replaces the parameter ramps inside each window
// (cubic velocity ramps for u_ij, u_jk and the translation, a quintic u_j; docs/c2-blends.md)
// so that acceleration is continuous too; the linear regions are the same.
//
// Angular velocity, acceleration and jerk are analytic and exact. In a blend q = a q1 + b q2 with
// a, b the slerp weights (quaternion.hpp) written as functions of u_j and
// lambda = 1 - q1.q2 = |q1 - q2|^2 / 2, whose time derivatives are polynomial in q1, q2 and
// their derivatives; this stays exact at theta -> 0 where the paper's eq. 31 divides by zero.
// Conventions as in quaternion.hpp: Hamilton, world frame, SI units.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <span>
#include <type_traits>

#include "spb/quaternion.hpp"
#include "spb/result.hpp"

namespace spb {

/// Waypoint capacity of the precompiled instantiations Trajectory<64, double> and <64, float>.
inline constexpr int kDefaultTrajectoryCapacity = 64;

/// One user waypoint: time t (s), blend time tb (s, > 0), position x (m, world), orientation q
/// (unit Hamilton quaternion, tool in world).
template <class Scalar>
struct Waypoint {
  Scalar t{};
  Scalar tb{};
  Eigen::Matrix<Scalar, 3, 1> x = Eigen::Matrix<Scalar, 3, 1>::Zero();
  Eigen::Quaternion<Scalar> q = Eigen::Quaternion<Scalar>::Identity();
};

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

/// Remembers the current piece so that time marching forward costs O(1) per sample.
struct TrajectoryCursor {
  std::int32_t piece = 0;
};

/// Spherical parabolic blend trajectory through at most Capacity user waypoints. No heap;
/// generation is O(n), sampling O(1) with a cursor and O(log n) without.
template <int Capacity, class Scalar = double>
class Trajectory {
  static_assert(Capacity >= 2, "a trajectory needs room for at least two waypoints");
  static_assert(std::is_floating_point_v<Scalar>, "Scalar must be float or double");

 public:
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  using Quaternion = Eigen::Quaternion<Scalar>;
  using Vector4 = Eigen::Matrix<Scalar, 4, 1>;

  /// Largest accepted | |q| - 1 | of an input quaternion; within it q is normalised, beyond it
  /// generate() fails with NotUnitQuaternion. 1e-6 for double, 1e-5 for float.
  static constexpr Scalar kUnitNormTolerance = std::is_same_v<Scalar, float> ? Scalar(1e-5) : Scalar(1e-6);
  /// Number of pieces (blends and linear regions) at full capacity.
  static constexpr int kMaxPieces = 2 * Capacity - 1;

  /// Validates and precomputes. Errors (index = offending waypoint): TooFewWaypoints (-1),
  /// CapacityExceeded (index Capacity), NonFinite, NotUnitQuaternion, NonPositiveBlend,
  /// NonIncreasingTime, BlendOverlap (index k of the neighbours k-1, k whose blend windows
  /// overlap: [t0, t0+tb0] for the first waypoint, [tn-tbn, tn] for the last,
  /// [tk - tbk/2, tk + tbk/2] otherwise; exact touch is allowed). Checks run waypoint by
  /// waypoint in that order, so the lowest offending index is reported. Signs of consecutive
  /// quaternions are aligned (q_(k-1).q_k >= 0). The profile shapes every blend window (the
  /// linear regions are the same for both). On error the trajectory is left empty.
  /// O(n), no heap, real-time safe.
  Status generate(std::span<const Waypoint<Scalar>> waypoints,
                  BlendProfile profile = BlendProfile::Parabolic) noexcept;
  /// Blend profile of the last successful generate() (Parabolic when empty).
  [[nodiscard]] BlendProfile profile() const noexcept { return profile_; }
  /// Number of user waypoints (0 when empty).
  [[nodiscard]] int size() const noexcept { return count_; }
  /// Time of the first waypoint (s); 0 when empty.
  [[nodiscard]] Scalar start_time() const noexcept { return count_ > 0 ? waypoints_[0].t : Scalar(0); }
  /// Time of the last waypoint (s); 0 when empty.
  [[nodiscard]] Scalar end_time() const noexcept { return count_ > 0 ? waypoints_[last()].t : Scalar(0); }
  /// The user waypoint i (quaternion sign-aligned and normalised as used). Precondition:
  /// 0 <= i < size().
  [[nodiscard]] const Waypoint<Scalar>& waypoint(int i) const noexcept { return waypoints_[index(i)]; }
  /// Number of pieces: blends around each of the n waypoints and the n - 1 linear regions
  /// between them (a linear region can have zero length when blends touch).
  [[nodiscard]] int piece_count() const noexcept { return count_ > 0 ? 2 * count_ - 1 : 0; }
  /// Start time of piece p (s): even p = blend around waypoint p/2, odd p = linear region
  /// from waypoint (p-1)/2. Piece p ends where piece p+1 starts; the last ends at end_time().
  [[nodiscard]] Scalar piece_start(int p) const noexcept { return piece_start_[index(p)]; }

  /// Random access, O(log n), every field (Eval::Jerk). Real-time safe. Precondition:
  /// size() >= 2 (otherwise the identity at rest, Region::Hold, index -1). t before t0, after
  /// tn or NaN: held end pose. Jerk is the one-sided value where acceleration steps.
  [[nodiscard]] Sample<Scalar> sample(Scalar t) const noexcept;
  /// Forward marching, O(1) amortised; going back in time falls back to a binary search.
  /// Real-time safe.
  [[nodiscard]] Sample<Scalar> sample(Scalar t, TrajectoryCursor& cursor) const noexcept;
  /// sample() restricted to a level of derivatives (cheaper for Pose and Velocity); fields
  /// beyond the level are zero. Real-time safe.
  template <Eval kLevel>
  [[nodiscard]] Sample<Scalar> evaluate(Scalar t, TrajectoryCursor& cursor) const noexcept;

 private:
  static constexpr std::size_t kCapacity = static_cast<std::size_t>(Capacity);
  static constexpr std::size_t kMaxKnots = kCapacity + 2;

  // Constant-axis slerp from knot j to knot j + 1: q = cos(phi) q_j + sin(phi) n (x) q_j with n
  // the unit world axis of q_(j+1) q_j* (zero when the angle is 0) and phi from 0 to theta.
  struct Segment {
    Vector4 turn_start;      // n (x) q_j (quaternion coefficients x, y, z, w)
    Vector4 turn_end;        // n (x) q_(j+1)
    Vector3 omega;           // 2 theta n / (t_(j+1) - t_j), rad/s
    Vector3 velocity;        // (x_(j+1) - x_j) / (t_(j+1) - t_j), m/s
    Scalar theta{};          // 4-D angle between q_j and q_(j+1), rad
    Scalar theta_sq{};       // theta^2
    Scalar theta_rate{};     // theta / (t_(j+1) - t_j), rad/s
  };
  struct Blend {              // blend around knot j (between segments j-1 and j)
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
  struct Ramp {
    Scalar f{};
    Scalar d{};
    Scalar dd{};
    Scalar ddd{};
  };

  [[nodiscard]] static std::size_t index(int i) noexcept { return static_cast<std::size_t>(i); }
  [[nodiscard]] std::size_t last() const noexcept { return index(count_ - 1); }
  [[nodiscard]] int find_piece(Scalar t) const noexcept;
  template <Eval kLevel>
  [[nodiscard]] Sample<Scalar> evaluate_piece(Scalar t, int piece) const noexcept;
  template <Eval kLevel>
  void evaluate_linear(Scalar t, int segment, Sample<Scalar>& s) const noexcept;
  template <Eval kLevel>
  void evaluate_blend(Scalar t, int knot, Sample<Scalar>& s) const noexcept;
  [[nodiscard]] Sample<Scalar> hold(std::size_t i) const noexcept;
  void clear() noexcept {
    count_ = 0;
    profile_ = BlendProfile::Parabolic;
  }

  int count_ = 0;
  BlendProfile profile_ = BlendProfile::Parabolic;
  std::array<Waypoint<Scalar>, kCapacity> waypoints_{};
  std::array<Scalar, kMaxKnots> knot_time_{};
  std::array<Quaternion, kMaxKnots> knot_q_{};
  std::array<Vector3, kMaxKnots> knot_x_{};
  std::array<Segment, kMaxKnots - 1> segments_{};
  std::array<Blend, kCapacity> blends_{};
  std::array<Scalar, 2 * kCapacity - 1> piece_start_{};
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
[[nodiscard]] inline bool all_finite(const Waypoint<Scalar>& w) noexcept {
  return all_finite<Scalar>(w.t, w.tb, w.x, w.q.coeffs());
}

template <class Scalar>
[[nodiscard]] inline Sample<Scalar> rest_sample(const Eigen::Matrix<Scalar, 3, 1>& x,
                                                const Eigen::Quaternion<Scalar>& q, Region region,
                                                std::int32_t index) noexcept {
  const Eigen::Matrix<Scalar, 3, 1> zero = Eigen::Matrix<Scalar, 3, 1>::Zero();
  return Sample<Scalar>{x, q, zero, zero, zero, zero, zero, zero, region, index};
}

}  // namespace detail

template <int Capacity, class Scalar>
Status Trajectory<Capacity, Scalar>::generate(std::span<const Waypoint<Scalar>> input,
                                              BlendProfile profile) noexcept {
  clear();
  if (input.size() < 2) return Status(Error::TooFewWaypoints, -1);
  if (input.size() > static_cast<std::size_t>(Capacity)) return Status(Error::CapacityExceeded, Capacity);
  const int n = static_cast<int>(input.size());
  const Scalar half = Scalar(0.5);
  // Blend windows: [t0, t0 + tb0] first, [tn - tbn, tn] last, [t - tb/2, t + tb/2] otherwise.
  const auto blend_begin = [&](int i) {
    const Waypoint<Scalar>& w = input[index(i)];
    if (i == 0) return w.t;
    return i == n - 1 ? w.t - w.tb : w.t - half * w.tb;
  };
  const auto blend_end = [&](int i) {
    const Waypoint<Scalar>& w = input[index(i)];
    if (i == n - 1) return w.t;
    return i == 0 ? w.t + w.tb : w.t + half * w.tb;
  };
  for (int i = 0; i < n; ++i) {
    const Waypoint<Scalar>& w = input[index(i)];
    if (!detail::all_finite(w)) return Status(Error::NonFinite, i);
    const Scalar norm = w.q.norm();
    if (!(std::abs(norm - Scalar(1)) <= kUnitNormTolerance)) return Status(Error::NotUnitQuaternion, i);
    if (!(w.tb > Scalar(0))) return Status(Error::NonPositiveBlend, i);
    if (i > 0 && !(w.t > input[index(i - 1)].t)) return Status(Error::NonIncreasingTime, i);
    if (i > 0 && !(blend_end(i - 1) <= blend_begin(i))) return Status(Error::BlendOverlap, i);
  }

  for (int i = 0; i < n; ++i) {
    Waypoint<Scalar> w = input[index(i)];
    w.q.coeffs() /= w.q.norm();
    if (i > 0 && w.q.coeffs().dot(waypoints_[index(i - 1)].q.coeffs()) < Scalar(0)) w.q.coeffs() = -w.q.coeffs();
    waypoints_[index(i)] = w;
  }

  // Knots: user waypoint 0, virtual copy of it, user waypoints 1..n-2, virtual copy of n-1,
  // user waypoint n-1. Knot j (1 <= j <= n) carries the blend of user waypoint j-1.
  const int knots = n + 2;
  for (int j = 0; j < knots; ++j) {
    const int user = std::clamp(j - 1, 0, n - 1);
    const Waypoint<Scalar>& w = waypoints_[index(user)];
    knot_q_[index(j)] = w.q;
    knot_x_[index(j)] = w.x;
    knot_time_[index(j)] = w.t;
  }
  knot_time_[1] = waypoints_[0].t + half * waypoints_[0].tb;
  knot_time_[index(n)] = waypoints_[index(n - 1)].t - half * waypoints_[index(n - 1)].tb;

  for (int j = 0; j + 1 < knots; ++j) {
    Segment& s = segments_[index(j)];
    const Quaternion& qa = knot_q_[index(j)];
    const Quaternion& qb = knot_q_[index(j + 1)];
    const Scalar dt = knot_time_[index(j + 1)] - knot_time_[index(j)];
    const Scalar inv_dt = Scalar(1) / dt;
    const Vector3 rel = vec_multiply_conjugate(qb, qa);
    const Scalar rel_norm = rel.norm();
    // quat_angle(qa, qb) = 2 atan2(|qa - qb|, |qa + qb|), as 2 atan(|qa - qb| / |qa + qb|) where
    // the ratio is below 1 (always, after the hemisphere flip above: |qa + qb| >= sqrt 2):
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
    s.velocity = inv_dt * (knot_x_[index(j + 1)] - knot_x_[index(j)]);
    const bool finite = detail::all_finite<Scalar>(inv_dt, s.theta_rate, s.omega, s.velocity, axis);
    if (!finite) {
      clear();
      return Status(Error::NonFinite, std::clamp(j, 0, n - 1));
    }
  }

  for (int j = 1; j <= n; ++j) {
    Blend& b = blends_[index(j - 1)];
    const Waypoint<Scalar>& w = waypoints_[index(j - 1)];
    const Segment& in = segments_[index(j - 1)];
    const Segment& out = segments_[index(j)];
    const Scalar t_in = knot_time_[index(j)] - knot_time_[index(j - 1)];
    const Scalar t_out = knot_time_[index(j + 1)] - knot_time_[index(j)];
    b.tb = w.tb;
    b.half_tb = half * w.tb;
    b.start = blend_begin(j - 1);
    b.c_in = Scalar(1) / (Scalar(2) * w.tb * t_in);
    b.c_out = Scalar(1) / (Scalar(2) * w.tb * t_out);
    b.u_accel = Scalar(4) / (w.tb * w.tb);
    b.inv_tb = Scalar(1) / w.tb;
    b.rate_in = Scalar(1) / t_in;
    b.rate_out = Scalar(1) / t_out;
    b.accel = (out.velocity - in.velocity) / w.tb;
    b.end = blend_end(j - 1);
    b.x_start = knot_x_[index(j)] - b.half_tb * in.velocity;
    b.x_end = knot_x_[index(j)] + b.half_tb * out.velocity;
    const bool finite = detail::all_finite<Scalar>(b.c_in, b.c_out, b.u_accel, b.inv_tb, b.rate_in, b.rate_out,
                                                   b.accel, b.x_start, b.x_end);
    if (!finite) {
      clear();
      return Status(Error::NonFinite, j - 1);
    }
    piece_start_[index(2 * (j - 1))] = b.start;
    if (j < n) piece_start_[index(2 * j - 1)] = b.end;
  }
  count_ = n;
  profile_ = profile;
  return Status();
}

template <int Capacity, class Scalar>
int Trajectory<Capacity, Scalar>::find_piece(Scalar t) const noexcept {
  const int pieces = piece_count();
  const Scalar* begin = piece_start_.data();
  const Scalar* found = std::upper_bound(begin, begin + pieces, t);
  return std::clamp(static_cast<int>(found - begin) - 1, 0, pieces - 1);
}

template <int Capacity, class Scalar>
Sample<Scalar> Trajectory<Capacity, Scalar>::hold(std::size_t i) const noexcept {
  return detail::rest_sample(waypoints_[i].x, waypoints_[i].q, Region::Hold, static_cast<std::int32_t>(i));
}

template <int Capacity, class Scalar>
Sample<Scalar> Trajectory<Capacity, Scalar>::sample(Scalar t) const noexcept {
  if (count_ < 2) return detail::rest_sample(Vector3::Zero().eval(), Quaternion::Identity(), Region::Hold, -1);
  if (!(t >= start_time())) return hold(0);
  if (t > end_time()) return hold(last());
  return evaluate_piece<Eval::Jerk>(t, find_piece(t));
}

template <int Capacity, class Scalar>
Sample<Scalar> Trajectory<Capacity, Scalar>::sample(Scalar t, TrajectoryCursor& cursor) const noexcept {
  return evaluate<Eval::Jerk>(t, cursor);
}

template <int Capacity, class Scalar>
template <Eval kLevel>
Sample<Scalar> Trajectory<Capacity, Scalar>::evaluate(Scalar t, TrajectoryCursor& cursor) const noexcept {
  if (count_ < 2) return detail::rest_sample(Vector3::Zero().eval(), Quaternion::Identity(), Region::Hold, -1);
  const int pieces = piece_count();
  if (!(t >= start_time())) {
    cursor.piece = 0;
    return hold(0);
  }
  if (t > end_time()) {
    cursor.piece = pieces - 1;
    return hold(last());
  }
  int p = cursor.piece;
  if (p < 0 || p >= pieces || t < piece_start_[index(p)]) {
    p = find_piece(t);
  } else {
    for (int steps = 0; p + 1 < pieces && t >= piece_start_[index(p + 1)]; ++steps) {
      if (steps == 2) {
        p = find_piece(t);
        break;
      }
      ++p;
    }
  }
  cursor.piece = p;
  return evaluate_piece<kLevel>(t, p);
}

template <int Capacity, class Scalar>
template <Eval kLevel>
Sample<Scalar> Trajectory<Capacity, Scalar>::evaluate_piece(Scalar t, int piece) const noexcept {
  Sample<Scalar> s = detail::rest_sample(Vector3::Zero().eval(), Quaternion::Identity(), Region::Blend, 0);
  if (piece % 2 == 0) {
    s.index = piece / 2;
    evaluate_blend<kLevel>(t, piece / 2 + 1, s);
  } else {
    s.region = Region::Linear;
    s.index = (piece - 1) / 2;
    evaluate_linear<kLevel>(t, (piece + 1) / 2, s);
  }
  return s;
}

template <int Capacity, class Scalar>
template <Eval kLevel>
void Trajectory<Capacity, Scalar>::evaluate_linear(Scalar t, int segment, Sample<Scalar>& s) const noexcept {
  const Segment& g = segments_[index(segment)];
  const Scalar tau = t - knot_time_[index(segment)];
  const SinCos<Scalar> phi = sin_cos(tau * g.theta_rate);
  s.q.coeffs() = phi.cos * knot_q_[index(segment)].coeffs() + phi.sin * g.turn_start;
  s.x = knot_x_[index(segment)] + tau * g.velocity;
  if constexpr (kLevel != Eval::Pose) {
    s.v = g.velocity;
    s.omega = g.omega;
  }
}

template <int Capacity, class Scalar>
template <Eval kLevel>
void Trajectory<Capacity, Scalar>::evaluate_blend(Scalar t, int knot, Sample<Scalar>& s) const noexcept {
  constexpr int kOrder = kLevel == Eval::Pose ? 0 : (kLevel == Eval::Velocity ? 1 : (kLevel == Eval::Acceleration ? 2 : 3));
  const Blend& b = blends_[index(knot - 1)];
  const Segment& in = segments_[index(knot - 1)];
  const Segment& out = segments_[index(knot)];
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
  if (profile_ == BlendProfile::Parabolic) {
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
  const Vector4& qj = knot_q_[index(knot)].coeffs();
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

extern template class Trajectory<kDefaultTrajectoryCapacity, double>;
extern template class Trajectory<kDefaultTrajectoryCapacity, float>;
extern template Sample<double> Trajectory<kDefaultTrajectoryCapacity, double>::evaluate<Eval::Pose>(
    double, TrajectoryCursor&) const noexcept;
extern template Sample<double> Trajectory<kDefaultTrajectoryCapacity, double>::evaluate<Eval::Velocity>(
    double, TrajectoryCursor&) const noexcept;
extern template Sample<double> Trajectory<kDefaultTrajectoryCapacity, double>::evaluate<Eval::Acceleration>(
    double, TrajectoryCursor&) const noexcept;
extern template Sample<double> Trajectory<kDefaultTrajectoryCapacity, double>::evaluate<Eval::Jerk>(
    double, TrajectoryCursor&) const noexcept;
extern template Sample<float> Trajectory<kDefaultTrajectoryCapacity, float>::evaluate<Eval::Pose>(
    float, TrajectoryCursor&) const noexcept;
extern template Sample<float> Trajectory<kDefaultTrajectoryCapacity, float>::evaluate<Eval::Velocity>(
    float, TrajectoryCursor&) const noexcept;
extern template Sample<float> Trajectory<kDefaultTrajectoryCapacity, float>::evaluate<Eval::Acceleration>(
    float, TrajectoryCursor&) const noexcept;
extern template Sample<float> Trajectory<kDefaultTrajectoryCapacity, float>::evaluate<Eval::Jerk>(
    float, TrajectoryCursor&) const noexcept;

}  // namespace spb
