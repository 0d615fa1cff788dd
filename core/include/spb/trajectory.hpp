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

/// Spherical parabolic blend trajectory through the waypoints of a buffer it does not own:
/// the whole algorithm, compiled once per Scalar in trajectory.cpp (float and double), for
/// every capacity. Use Trajectory<Capacity, Scalar>, which owns the buffer; take a
/// `const BasicTrajectory<Scalar>&` where any capacity will do (Pigweed's Vector<T> under
/// Vector<T, N>). No heap; generation is O(n), sampling O(1) with a cursor and O(log n)
/// without.
template <class Scalar = double>
class BasicTrajectory {
  static_assert(std::is_same_v<Scalar, float> || std::is_same_v<Scalar, double>, "Scalar must be float or double");

 public:
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  using Quaternion = Eigen::Quaternion<Scalar>;
  using Vector4 = Eigen::Matrix<Scalar, 4, 1>;

  /// Largest accepted | |q| - 1 | of an input quaternion; within it q is normalised, beyond it
  /// generate() fails with NotUnitQuaternion. 1e-6 for double, 1e-5 for float.
  static constexpr Scalar kUnitNormTolerance = std::is_same_v<Scalar, float> ? Scalar(1e-5) : Scalar(1e-6);

  BasicTrajectory(const BasicTrajectory&) = delete;             // the buffer is the owner's:
  BasicTrajectory& operator=(const BasicTrajectory&) = delete;  // copy a Trajectory<Capacity>

  /// Validates and precomputes. Errors (index = offending waypoint): TooFewWaypoints (-1),
  /// CapacityExceeded (index capacity()), NonFinite, NotUnitQuaternion, NonPositiveBlend,
  /// NonIncreasingTime, BlendOverlap (index k of the neighbours k-1, k whose blend windows
  /// overlap: [t0, t0+tb0] for the first waypoint, [tn-tbn, tn] for the last,
  /// [tk - tbk/2, tk + tbk/2] otherwise; exact touch is allowed). Checks run waypoint by
  /// waypoint in that order, so the lowest offending index is reported. Signs of consecutive
  /// quaternions are aligned (q_(k-1).q_k >= 0). The profile shapes every blend window (the
  /// linear regions are the same for both). On error the trajectory is left empty.
  /// O(n), no heap, real-time safe.
  Status generate(std::span<const Waypoint<Scalar>> waypoints,
                  BlendProfile profile = BlendProfile::Parabolic) noexcept;
  /// Largest number of user waypoints (the owner's buffer).
  [[nodiscard]] int capacity() const noexcept { return capacity_; }
  /// Blend profile of the last successful generate() (Parabolic when empty).
  [[nodiscard]] BlendProfile profile() const noexcept { return profile_; }
  /// Number of user waypoints (0 when empty).
  [[nodiscard]] int size() const noexcept { return count_; }
  /// Time of the first waypoint (s); 0 when empty.
  [[nodiscard]] Scalar start_time() const noexcept { return count_ > 0 ? buffers_.waypoints[0].t : Scalar(0); }
  /// Time of the last waypoint (s); 0 when empty.
  [[nodiscard]] Scalar end_time() const noexcept { return count_ > 0 ? buffers_.waypoints[last()].t : Scalar(0); }
  /// The user waypoint i (quaternion sign-aligned and normalised as used). Precondition:
  /// 0 <= i < size().
  [[nodiscard]] const Waypoint<Scalar>& waypoint(int i) const noexcept { return buffers_.waypoints[index(i)]; }
  /// Number of pieces: blends around each of the n waypoints and the n - 1 linear regions
  /// between them (a linear region can have zero length when blends touch).
  [[nodiscard]] int piece_count() const noexcept { return count_ > 0 ? 2 * count_ - 1 : 0; }
  /// Start time of piece p (s): even p = blend around waypoint p/2, odd p = linear region
  /// from waypoint (p-1)/2. Piece p ends where piece p+1 starts; the last ends at end_time().
  [[nodiscard]] Scalar piece_start(int p) const noexcept { return buffers_.piece_start[index(p)]; }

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

 protected:
  using Segment = detail::BlendSegment<Scalar>;
  using Blend = detail::BlendWindow<Scalar>;
  /// The owner's arrays, for `capacity` waypoints: waypoints [capacity]; knot_time, knot_q and
  /// knot_x [capacity + 2]; segments [capacity + 1]; blends [capacity]; piece_start
  /// [2 capacity - 1].
  struct Buffers {
    Waypoint<Scalar>* waypoints;
    Scalar* knot_time;
    Quaternion* knot_q;
    Vector3* knot_x;
    Segment* segments;
    Blend* blends;
    Scalar* piece_start;
  };
  BasicTrajectory(int capacity, const Buffers& buffers) noexcept : capacity_(capacity), buffers_(buffers) {}
  ~BasicTrajectory() = default;
  /// What a copy of the owner takes besides its arrays.
  void copy_state(const BasicTrajectory& other) noexcept {
    count_ = other.count_;
    profile_ = other.profile_;
  }

 private:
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

  int capacity_;
  Buffers buffers_;
  int count_ = 0;
  BlendProfile profile_ = BlendProfile::Parabolic;
};

/// A spherical parabolic blend trajectory through at most Capacity user waypoints, with its
/// buffer (BasicTrajectory has the interface). Copies are deep and independent.
template <int Capacity, class Scalar = double>
class Trajectory final : public BasicTrajectory<Scalar> {
  static_assert(Capacity >= 2, "a trajectory needs room for at least two waypoints");
  using Base = BasicTrajectory<Scalar>;

 public:
  Trajectory() noexcept : Base(Capacity, buffers()) {}
  Trajectory(const Trajectory& other) noexcept : Base(Capacity, buffers()), storage_(other.storage_) {
    this->copy_state(other);
  }
  Trajectory& operator=(const Trajectory& other) noexcept {
    storage_ = other.storage_;
    this->copy_state(other);
    return *this;
  }
  ~Trajectory() = default;

 private:
  static constexpr std::size_t kCapacity = static_cast<std::size_t>(Capacity);
  struct Storage {
    std::array<Waypoint<Scalar>, kCapacity> waypoints{};
    std::array<Scalar, kCapacity + 2> knot_time{};
    std::array<typename Base::Quaternion, kCapacity + 2> knot_q{};
    std::array<typename Base::Vector3, kCapacity + 2> knot_x{};
    std::array<typename Base::Segment, kCapacity + 1> segments{};
    std::array<typename Base::Blend, kCapacity> blends{};
    std::array<Scalar, 2 * kCapacity - 1> piece_start{};
  };
  typename Base::Buffers buffers() noexcept {
    return {storage_.waypoints.data(), storage_.knot_time.data(), storage_.knot_q.data(), storage_.knot_x.data(),
            storage_.segments.data(),  storage_.blends.data(),    storage_.piece_start.data()};
  }

  Storage storage_;
};

namespace detail {

template <class Scalar>
[[nodiscard]] inline bool all_finite(const Waypoint<Scalar>& w) noexcept {
  return all_finite<Scalar>(w.t, w.tb, w.x, w.q.coeffs());
}

}  // namespace detail

extern template class BasicTrajectory<double>;
extern template class BasicTrajectory<float>;
extern template Sample<double> BasicTrajectory<double>::evaluate<Eval::Pose>(double, TrajectoryCursor&) const noexcept;
extern template Sample<double> BasicTrajectory<double>::evaluate<Eval::Velocity>(double,
                                                                                 TrajectoryCursor&) const noexcept;
extern template Sample<double> BasicTrajectory<double>::evaluate<Eval::Acceleration>(double,
                                                                                     TrajectoryCursor&) const noexcept;
extern template Sample<double> BasicTrajectory<double>::evaluate<Eval::Jerk>(double, TrajectoryCursor&) const noexcept;
extern template Sample<float> BasicTrajectory<float>::evaluate<Eval::Pose>(float, TrajectoryCursor&) const noexcept;
extern template Sample<float> BasicTrajectory<float>::evaluate<Eval::Velocity>(float, TrajectoryCursor&) const noexcept;
extern template Sample<float> BasicTrajectory<float>::evaluate<Eval::Acceleration>(float,
                                                                                   TrajectoryCursor&) const noexcept;
extern template Sample<float> BasicTrajectory<float>::evaluate<Eval::Jerk>(float, TrajectoryCursor&) const noexcept;

}  // namespace spb
