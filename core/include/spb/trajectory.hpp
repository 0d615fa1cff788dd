#pragma once
// API CONTRACT (helper "trajectory" implements; others may code against these declarations).
// Spherical parabolic blend trajectory (the paper's Sect. IV-V, with NOTES.md corrections).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <span>

#include "spb/result.hpp"

namespace spb {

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
  Region region;
  std::int32_t index;  ///< user waypoint index (0..n-1) the region belongs to
};

/// Remembers the current piece so that time marching forward costs O(1) per sample.
struct TrajectoryCursor {
  std::int32_t piece = 0;
};

/// Spherical parabolic blend trajectory through at most Capacity user waypoints. No heap;
/// generation is O(n), sampling O(1) with a cursor and O(log n) without.
template <int Capacity, class Scalar = double>
class Trajectory {
 public:
  /// Validates and precomputes. Errors (index = offending waypoint): TooFewWaypoints,
  /// CapacityExceeded, NonFinite, NotUnitQuaternion, NonIncreasingTime, NonPositiveBlend,
  /// BlendOverlap. On error the trajectory is left empty.
  Status generate(std::span<const Waypoint<Scalar>> waypoints) noexcept;
  /// Number of user waypoints (0 when empty).
  [[nodiscard]] int size() const noexcept;
  [[nodiscard]] Scalar start_time() const noexcept;
  [[nodiscard]] Scalar end_time() const noexcept;
  /// The user waypoint i (quaternion sign-aligned and normalised as used).
  [[nodiscard]] const Waypoint<Scalar>& waypoint(int i) const noexcept;
  /// Random access, O(log n). Real-time safe. Precondition: size() >= 2.
  [[nodiscard]] Sample<Scalar> sample(Scalar t) const noexcept;
  /// Forward marching, O(1) amortised. Real-time safe.
  [[nodiscard]] Sample<Scalar> sample(Scalar t, TrajectoryCursor& cursor) const noexcept;
};

}  // namespace spb
