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

#include "spb/blend_piece.hpp"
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

  using Segment = detail::BlendSegment<Scalar>;
  using Blend = detail::BlendWindow<Scalar>;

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

template <class Scalar>
[[nodiscard]] inline bool all_finite(const Waypoint<Scalar>& w) noexcept {
  return all_finite<Scalar>(w.t, w.tb, w.x, w.q.coeffs());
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
    const bool finite = detail::make_segment(qa, qb, knot_x_[index(j)], knot_x_[index(j + 1)], dt, s);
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
    const bool finite = detail::make_blend(knot_x_[index(j)], in, out, t_in, t_out, w.tb, blend_begin(j - 1),
                                           blend_end(j - 1), b);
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
  detail::evaluate_linear<kLevel>(t, knot_time_[index(segment)], knot_q_[index(segment)], knot_x_[index(segment)],
                                  segments_[index(segment)], s);
}

template <int Capacity, class Scalar>
template <Eval kLevel>
void Trajectory<Capacity, Scalar>::evaluate_blend(Scalar t, int knot, Sample<Scalar>& s) const noexcept {
  detail::evaluate_blend<kLevel>(t, profile_, knot_q_[index(knot)], blends_[index(knot - 1)],
                                 segments_[index(knot - 1)], segments_[index(knot)], s);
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
