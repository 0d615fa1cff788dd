#pragma once
// Time parameterization: waypoint times t and blend times tb for the spherical parabolic blend
// trajectory (trajectory.hpp) computed from speed and acceleration limits, so that the
// trajectory respects every limit at every instant.
//
// The model, the certified rotational bound, the C2 profile's dense-sample bound and the
// search are derived in docs/time-parameterization.md (the names f1, f2, c1, c2, W1, W2 below
// are that page's).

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

/// Largest c1 + c2 (rad) of a rotational blend (docs/time-parameterization.md); keeps |r| < pi.
template <class Scalar>
inline constexpr Scalar kMaxBlendHalfAngle = Scalar(2);

namespace detail {

template <class Scalar>
using Vec3 = Eigen::Matrix<Scalar, 3, 1>;

/// Pieces per half blend for the piecewise bounds; more is tighter and slower.
inline constexpr int kBoundPieces = 12;

/// f1 and f2 of docs/time-parameterization.md and their derivatives 0..4 at sigma, on half `second`.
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
/// docs/time-parameterization.md. Same domain as spherical_blend_bound (infinities outside
/// it). No heap; fixed work (one small trajectory, 65 samples).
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

/// Computes waypoint and blend times from limits, in its owner's work arrays: the algorithm
/// (time_parameterization.cpp, the derivation in docs/time-parameterization.md) is compiled once
/// per Scalar, and TimeParameterization<Capacity, Scalar> below owns the arrays for at most
/// Capacity waypoints (allocate it statically or as a member); no heap. Not real-time safe in
/// the sense of a fixed per-cycle budget: O(n) work per pass, at most kMaxPasses passes.
template <class Scalar>
class BasicTimeParameterization {
 public:
  using Vec3 = detail::Vec3<Scalar>;
  static constexpr int kMaxPasses = 400;
  /// Iterations of the per-blend search for the rotational blend time.
  static constexpr int kMaxBlendIterations = 60;
  /// Smallest blend time as a fraction of the shorter adjacent segment (blends that need no
  /// acceleration at all still need tb > 0).
  static constexpr Scalar kMinBlendFraction = Scalar(1e-3);

  /// Times the waypoints with one set of limits. Writes out[0..n) with t (t0 = 0) and tb.
  /// Errors (index = offending waypoint, or -1): TooFewWaypoints, CapacityExceeded (more than
  /// capacity() waypoints or out too small), NonFinite, NotUnitQuaternion, NonPositiveBlend
  /// (negative blend_time), InfeasibleLimits (a limit or deviation <= 0, or no timing found),
  /// ZeroLengthSegment (waypoint equal to the previous one in position and orientation),
  /// InvalidArgument (a finite jerk limit with the parabolic profile, whose jerk is unbounded).
  /// The times are for the given profile: generate the trajectory with the same one.
  Status compute(std::span<const PoseWaypoint<Scalar>> waypoints, const MotionLimits<Scalar>& limits,
                 std::span<Waypoint<Scalar>> out, BlendProfile profile = BlendProfile::Parabolic) noexcept;

  /// As above with limits per waypoint (limits.size() == waypoints.size(), else
  /// InvalidArgument): waypoint j's limits hold on its blend and on both adjacent segments.
  Status compute(std::span<const PoseWaypoint<Scalar>> waypoints, std::span<const MotionLimits<Scalar>> limits,
                 std::span<Waypoint<Scalar>> out, BlendProfile profile = BlendProfile::Parabolic) noexcept;

  /// Passes the last successful compute() needed.
  [[nodiscard]] int passes() const noexcept { return passes_; }
  /// Most waypoints a compute() takes.
  [[nodiscard]] int capacity() const noexcept { return capacity_; }

 protected:
  /// The owner's work arrays, each of capacity elements.
  struct Buffers {
    Eigen::Quaternion<Scalar>* q;
    Vec3* dx;
    Vec3* rv;
    Scalar* d;
    Scalar* tb;
    Scalar* grow;
  };
  BasicTimeParameterization(int capacity, const Buffers& b) noexcept
      : capacity_(capacity), q_(b.q), dx_(b.dx), rv_(b.rv), d_(b.d), tb_(b.tb), grow_(b.grow) {}
  BasicTimeParameterization(const BasicTimeParameterization&) = delete;
  BasicTimeParameterization& operator=(const BasicTimeParameterization&) = delete;
  ~BasicTimeParameterization() = default;
  void copy_state(const BasicTimeParameterization& other) noexcept {
    passes_ = other.passes_;
    profile_ = other.profile_;
  }

 private:
  static constexpr Scalar kEps = std::numeric_limits<Scalar>::epsilon();
  // Same tolerance as Trajectory::kUnitNormTolerance.
  static constexpr Scalar kUnitTolerance = std::is_same_v<Scalar, float> ? Scalar(1e-5) : Scalar(1e-6);

  static bool finite_limits(const MotionLimits<Scalar>& l) noexcept;
  static bool positive_limits(const MotionLimits<Scalar>& l) noexcept;
  bool c2() const noexcept { return profile_ == BlendProfile::C2; }
  SphericalBlendBound<Scalar> rotation_bound(const Vec3& w1, const Vec3& w2, Scalar tb) const noexcept;

  struct BlendOutcome {
    Scalar tb = 0;
    Scalar grow_in = 1;   // > 1: segment j-1 must become this much slower
    Scalar grow_out = 1;  // > 1: segment j must become this much slower
  };

  // Smallest feasible blend for waypoint j with the current segment durations, or the factors
  // by which its adjacent segments must slow down before one exists.
  BlendOutcome size_blend(int j, int n, const PoseWaypoint<Scalar>& wp, const MotionLimits<Scalar>& l) const noexcept;
  // Writes t and tb (see the source).
  Status write_times(std::span<const PoseWaypoint<Scalar>> wps, int n, std::span<Waypoint<Scalar>> out) noexcept;
  Status run(std::span<const PoseWaypoint<Scalar>> wps, const MotionLimits<Scalar>* limits, int stride,
             std::span<Waypoint<Scalar>> out) noexcept;

  int capacity_;
  Eigen::Quaternion<Scalar>* q_;
  Vec3* dx_;
  Vec3* rv_;
  Scalar* d_;
  Scalar* tb_;
  Scalar* grow_;
  int passes_ = 0;
  BlendProfile profile_ = BlendProfile::Parabolic;
};

/// A BasicTimeParameterization with its work arrays for at most Capacity waypoints. Copies
/// are independent.
template <int Capacity, class Scalar = double>
class TimeParameterization final : public BasicTimeParameterization<Scalar> {
  static_assert(Capacity >= 2, "a trajectory needs at least two waypoints");
  using Base = BasicTimeParameterization<Scalar>;

 public:
  TimeParameterization() noexcept : Base(Capacity, buffers()) {}
  TimeParameterization(const TimeParameterization& other) noexcept
      : Base(Capacity, buffers()), storage_(other.storage_) {
    this->copy_state(other);
  }
  TimeParameterization& operator=(const TimeParameterization& other) noexcept {
    storage_ = other.storage_;
    this->copy_state(other);
    return *this;
  }
  ~TimeParameterization() = default;

 private:
  static constexpr std::size_t kStorage = static_cast<std::size_t>(Capacity);
  struct Storage {
    std::array<Eigen::Quaternion<Scalar>, kStorage> q{};
    std::array<typename Base::Vec3, kStorage> dx{};
    std::array<typename Base::Vec3, kStorage> rv{};
    std::array<Scalar, kStorage> d{};
    std::array<Scalar, kStorage> tb{};
    std::array<Scalar, kStorage> grow{};
  };
  typename Base::Buffers buffers() noexcept {
    return {storage_.q.data(), storage_.dx.data(), storage_.rv.data(),
            storage_.d.data(), storage_.tb.data(), storage_.grow.data()};
  }

  Storage storage_;
};

extern template class BasicTimeParameterization<double>;
extern template class BasicTimeParameterization<float>;

}  // namespace spb
