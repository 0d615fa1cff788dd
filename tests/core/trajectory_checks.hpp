#pragma once
// Checks shared by the trajectory tests: every property of a generated trajectory that holds for
// any valid input (unit norm, continuity, analytic derivatives against finite differences,
// constant axis and straight lines between blends, the paper's blend equations, rest at both
// ends, cursor equals random access). Each check records its worst value in TrajectoryStats so
// the tests can print what they measured.

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <type_traits>
#include <vector>

#include "spb/quaternion.hpp"
#include "spb/trajectory.hpp"

namespace spb::test {

/// Worst values seen over all checked trajectories (absolute, SI units).
struct TrajectoryStats {
  double pose_jump = 0;       ///< |q(tau) - q(tau - step)| at boundaries, step = continuity_step
  double omega_jump = 0;      ///< |omega(tau) - omega(tau - step)|
  double pose_jump_excess = 0;   ///< pose jump beyond |omega| step / 2 (what continuity allows)
  double omega_jump_excess = 0;  ///< omega jump beyond max|alpha| step
  double omega_error = 0;     ///< |omega - d/dt orientation| beyond the floor, relative to 1 + |omega|
  double alpha_error = 0;     ///< |alpha - d/dt omega| beyond the floor, relative to 1 + |alpha|
  double v_error = 0;         ///< |v - dx/dt|, relative to 1 + |v|
  double a_error = 0;         ///< |a - dv/dt|, relative to 1 + |a|
  double angular_jerk_error = 0;  ///< |angular jerk - d/dt alpha| beyond the floor, relative to 1 + |it|
  double jerk_error = 0;      ///< |jerk - da/dt|, relative to 1 + |jerk|
  double alpha_jump_1us = 0;  ///< C2: largest |alpha(tau) - alpha(tau - 1 us)| at a boundary (rad/s^2)
  double a_jump_1us = 0;      ///< C2: largest |a(tau) - a(tau - 1 us)| at a boundary (m/s^2)
  double alpha_jump_100ns = 0;  ///< the same over 0.1 us
  double a_jump_100ns = 0;      ///< the same over 0.1 us
  double accel_jump_excess = 0;  ///< C2: acceleration jumps beyond max|jerk| step (what continuity allows)
  double parabolic_line_error = 0;  ///< C2: |pose - parabolic profile's| in linear regions
  double norm_error = 0;      ///< | |q| - 1 |
  double axis_error = 0;      ///< |omega - rotation vector of q_k q_j* / (t_k - t_j)| in linear regions
  double slerp_error = 0;     ///< |q - slerp(q_j, q_k; u)| in linear, |q - eqs. 14-20, 30| in blends
  double line_error = 0;      ///< |x - straight line| and |v - constant| in linear regions
  double rest_error = 0;      ///< |pose - end waypoint| + |twist| at t0 and tn
  long samples = 0;           ///< number of sample() calls made by the checks

  void print(const char* label) const {
    std::printf(
        "[%s] over %ld samples: continuity (step %s) max pose jump %.3e, max omega jump %.3e rad/s, "
        "beyond first-order bound: pose %.3e, omega %.3e; derivative errors (relative): omega %.3e, "
        "alpha %.3e, v %.3e, a %.3e; |q|-1 %.3e; linear axis %.3e rad/s; eqs. 1/14-20 %.3e; "
        "straight line %.3e; rest at ends %.3e\n",
        label, samples, step_label, pose_jump, omega_jump, pose_jump_excess, omega_jump_excess, omega_error,
        alpha_error, v_error, a_error, norm_error, axis_error, slerp_error, line_error, rest_error);
    std::printf(
        "[%s] jerk vs numeric (relative): angular %.3e, linear %.3e; C2 acceleration jumps at boundaries: "
        "alpha %.3e (1 us) %.3e (0.1 us) rad/s^2, a %.3e (1 us) %.3e (0.1 us) m/s^2, beyond max|jerk| step "
        "%.3e; linear regions vs parabolic profile %.3e\n",
        label, angular_jerk_error, jerk_error, alpha_jump_1us, alpha_jump_100ns, a_jump_1us, a_jump_100ns,
        accel_jump_excess, parabolic_line_error);
  }
  const char* step_label = "1e-9 s";
};

/// Tolerances of the checks; double values are a few hundred times the measured round-off.
template <class Scalar>
struct Tolerances {
  static constexpr bool kFloat = std::is_same_v<Scalar, float>;
  double continuity_step = kFloat ? 2.5e-4 : 1e-9;  ///< s; float time resolution at t ~ 100 s is 8e-6
  double jump_slack = kFloat ? 2e-5 : 1e-12;      ///< allowed jump beyond the first-order bound
  double derivative = kFloat ? 2e-2 : 1e-7;       ///< relative error of analytic vs numeric
  /// Relative error of the jerks against a numeric derivative of the accelerations (one more
  /// level of round-off amplification than the others; in float that leaves only a coarse
  /// check, and trajectory_c2_test compares the float jerks with the double ones instead).
  /// In double the worst of ~10^6 samples is 1e-5 without fused multiply-add and 7e-5 with it
  /// (aarch64, x86 -mfma): the limit of the numeric derivative; a wrong formula shows at O(1).
  double jerk_derivative = kFloat ? 5e-1 : 2e-4;
  double fd_step = kFloat ? 2e-3 : 1e-4;          ///< s, largest finite-difference step
  /// Round-off floor of omega (rad) and alpha (rad s) errors: divided by the shortest blend
  /// tb_min (omega) or tb_min^2 (alpha), because rounding of q (~eps) becomes eps/tb in omega
  /// and eps/tb^2 in alpha, and numeric differentiation over h ~ tb/16 amplifies it further.
  double floor = kFloat ? 1e-4 : 1e-13;
  double norm = kFloat ? 1e-6 : 1e-14;            ///< | |q| - 1 |
  double exact = kFloat ? 2e-5 : 1e-12;           ///< agreement with the independent formulas
  double accel_step_short = kFloat ? 2.5e-4 : 1e-7;  ///< s, the shorter C2 acceleration-continuity step
  double accel_step_long = kFloat ? 1e-3 : 1e-6;     ///< s, the longer one (1 us for double)
};

template <class Scalar>
using Vec3 = Eigen::Matrix<Scalar, 3, 1>;

inline Eigen::Vector3d to_double(const Vec3<float>& v) { return v.cast<double>(); }
inline Eigen::Vector3d to_double(const Vec3<double>& v) { return v; }
inline Eigen::Quaterniond to_double(const Eigen::Quaternionf& q) { return q.cast<double>(); }
inline Eigen::Quaterniond to_double(const Eigen::Quaterniond& q) { return q; }

/// Knot times of the trajectory built from the user waypoints, the virtual ones included.
template <int C, class Scalar>
std::vector<double> knot_times(const Trajectory<C, Scalar>& tr) {
  const int n = tr.size();
  std::vector<double> t;
  t.push_back(double(tr.waypoint(0).t));
  t.push_back(double(tr.waypoint(0).t) + 0.5 * double(tr.waypoint(0).tb));
  for (int i = 1; i + 1 < n; ++i) t.push_back(double(tr.waypoint(i).t));
  t.push_back(double(tr.waypoint(n - 1).t) - 0.5 * double(tr.waypoint(n - 1).tb));
  t.push_back(double(tr.waypoint(n - 1).t));
  return t;
}

/// User waypoint behind knot j (0, 0, 1, ..., n-2, n-1, n-1).
template <int C, class Scalar>
const Waypoint<Scalar>& knot_waypoint(const Trajectory<C, Scalar>& tr, int j) {
  return tr.waypoint(std::clamp(j - 1, 0, tr.size() - 1));
}

/// Numeric derivative at t from values at t - h, t + h, t - h/2, t + h/2: Richardson
/// extrapolation of two central differences (error O(h^4)).
inline Eigen::Vector3d richardson(const Eigen::Vector3d& minus_h, const Eigen::Vector3d& plus_h,
                                  const Eigen::Vector3d& minus_half, const Eigen::Vector3d& plus_half, double h) {
  const Eigen::Vector3d d1 = (plus_h - minus_h) / (2 * h);
  const Eigen::Vector3d d2 = (plus_half - minus_half) / h;
  return (4 * d2 - d1) / 3;
}

/// Runs every check on tr; records worst values in stats; EXPECTs against tol.
template <int C, class Scalar>
void check_trajectory(const Trajectory<C, Scalar>& tr, std::mt19937& rng, TrajectoryStats& stats,
                      const Tolerances<Scalar>& tol = {}, int points_per_piece = 1) {
  const int n = tr.size();
  ASSERT_GE(n, 2);
  const int pieces = tr.piece_count();
  ASSERT_EQ(pieces, 2 * n - 1);
  const double t0 = double(tr.start_time());
  const double tn = double(tr.end_time());
  const std::vector<double> knot_t = knot_times(tr);
  double tb_min = double(tr.waypoint(0).tb);
  for (int i = 1; i < n; ++i) tb_min = std::min(tb_min, double(tr.waypoint(i).tb));
  const double floor_omega = tol.floor / tb_min;
  const double floor_alpha = tol.floor / (tb_min * tb_min);
  const double floor_jerk = tol.floor / (tb_min * tb_min * tb_min);
  const bool c2 = tr.profile() == BlendProfile::C2;
  const auto at = [&](double t) {
    ++stats.samples;
    return tr.sample(Scalar(t));
  };
  const auto piece_end = [&](int p) { return p + 1 < pieces ? double(tr.piece_start(p + 1)) : tn; };

  for (int i = 1; i < n; ++i) {
    EXPECT_GE(tr.waypoint(i).q.coeffs().dot(tr.waypoint(i - 1).q.coeffs()), Scalar(0)) << "signs not aligned at " << i;
  }

  // Rest at both ends, and hold outside [t0, tn].
  for (const bool at_end : {false, true}) {
    const Waypoint<Scalar>& w = tr.waypoint(at_end ? n - 1 : 0);
    const Sample<Scalar> s = at(at_end ? tn : t0);
    const double err = (to_double(s.x) - to_double(w.x)).norm() +
                       (to_double(s.q).coeffs() - to_double(w.q).coeffs()).norm() + to_double(s.v).norm() +
                       to_double(s.omega).norm() +
                       (c2 ? to_double(s.a).norm() + to_double(s.alpha).norm() * tb_min : 0.0);
    stats.rest_error = std::max(stats.rest_error, err);
    EXPECT_LE(err, tol.exact) << "not at rest at " << (at_end ? "tn" : "t0");
    for (const double outside : {at_end ? tn + 1.0 : t0 - 1.0, at_end ? tn + 1e6 : t0 - 1e6}) {
      const Sample<Scalar> h = at(outside);
      EXPECT_EQ(h.region, Region::Hold);
      EXPECT_EQ(h.index, at_end ? n - 1 : 0);
      EXPECT_EQ(h.q.coeffs(), w.q.coeffs());
      EXPECT_EQ(h.x, w.x);
      EXPECT_EQ(h.v.norm() + h.omega.norm() + h.a.norm() + h.alpha.norm() + h.jerk.norm() + h.angular_jerk.norm(),
                Scalar(0));
    }
  }

  // Continuity of pose, position, omega and v across every region boundary and blend middle.
  std::vector<double> boundaries;
  for (int p = 1; p < pieces; ++p) boundaries.push_back(double(tr.piece_start(p)));
  for (int p = 0; p < pieces; p += 2) boundaries.push_back(0.5 * (double(tr.piece_start(p)) + piece_end(p)));
  for (const double boundary : boundaries) {
    // Scalar-representable times; step is the exact distance between them.
    const double tau = double(Scalar(boundary));
    const double step = tau - double(Scalar(tau - tol.continuity_step));
    if (tau - 2 * step < t0 || tau > tn || !(step > 0)) continue;
    const Sample<Scalar> before = at(tau - step);
    const Sample<Scalar> after = at(tau);
    // Second-order allowance: max|d2q/dt2| <= |alpha|/2 + |omega|^2/4, and for float (whose
    // step is not tiny) the jerk estimated from the two samples before the boundary.
    double jerk = 0;
    if constexpr (std::is_same_v<Scalar, float>) {
      jerk = (to_double(before.alpha) - to_double(at(tau - 2 * step).alpha)).norm() / step;
    }
    const double dq = (to_double(after.q).coeffs() - to_double(before.q).coeffs()).norm();
    const double dw = (to_double(after.omega) - to_double(before.omega)).norm();
    const double dx = (to_double(after.x) - to_double(before.x)).norm();
    const double dv = (to_double(after.v) - to_double(before.v)).norm();
    const double w_max = std::max(to_double(after.omega).norm(), to_double(before.omega).norm());
    const double alpha_max = std::max(to_double(after.alpha).norm(), to_double(before.alpha).norm());
    const double v_max = std::max(to_double(after.v).norm(), to_double(before.v).norm());
    const double a_max = std::max(to_double(after.a).norm(), to_double(before.a).norm());
    const double q_excess = dq - 0.5 * w_max * step * 1.001 - step * step * (alpha_max / 2 + w_max * w_max / 4);
    const double w_excess = dw - alpha_max * step * 1.001 - step * step * jerk * 1.5;
    stats.pose_jump = std::max(stats.pose_jump, dq);
    stats.omega_jump = std::max(stats.omega_jump, dw);
    stats.pose_jump_excess = std::max(stats.pose_jump_excess, q_excess);
    stats.omega_jump_excess = std::max(stats.omega_jump_excess, w_excess);
    EXPECT_LE(q_excess, tol.jump_slack) << "orientation jumps at t = " << tau;
    EXPECT_LE(w_excess, tol.jump_slack * (1 + w_max + alpha_max) + floor_omega) << "omega jumps at t = " << tau;
    EXPECT_LE(dx - v_max * step * 1.001, tol.jump_slack * (1 + v_max)) << "position jumps at t = " << tau;
    EXPECT_LE(dv - a_max * step * 1.001, tol.jump_slack * (1 + v_max + a_max)) << "v jumps at t = " << tau;
    if (!c2) continue;
    // C2: alpha and a change by at most the step times the largest jerk over it (1 us and
    // 0.1 us for double), estimated by the larger end value plus the change across the step
    // (the jerk steps at window ends and is smooth elsewhere); steps above tb_min / 64 are
    // left out, as the jerk would no longer be near-linear over them.
    for (const double wanted : {tol.accel_step_long, tol.accel_step_short}) {
      const double h = tau - double(Scalar(tau - wanted));
      if (tau - h < t0 || !(h > 0) || h > tb_min / 64) continue;
      const Sample<Scalar> early = at(tau - h);
      const double dalpha = (to_double(after.alpha) - to_double(early.alpha)).norm();
      const double da = (to_double(after.a) - to_double(early.a)).norm();
      const double zeta_max = std::max(to_double(after.angular_jerk).norm(), to_double(early.angular_jerk).norm());
      const double j_max = std::max(to_double(after.jerk).norm(), to_double(early.jerk).norm());
      // Second-order allowance from the jerk change across the boundary (finite snap).
      const double dzeta = (to_double(after.angular_jerk) - to_double(early.angular_jerk)).norm();
      const double alpha_excess = dalpha - zeta_max * h * 1.001 - dzeta * h;
      const double dj = (to_double(after.jerk) - to_double(early.jerk)).norm();
      const double a_excess = da - j_max * h * 1.001 - dj * h;
      const bool long_step = wanted == tol.accel_step_long;
      (long_step ? stats.alpha_jump_1us : stats.alpha_jump_100ns) =
          std::max(long_step ? stats.alpha_jump_1us : stats.alpha_jump_100ns, dalpha);
      (long_step ? stats.a_jump_1us : stats.a_jump_100ns) =
          std::max(long_step ? stats.a_jump_1us : stats.a_jump_100ns, da);
      stats.accel_jump_excess = std::max({stats.accel_jump_excess, alpha_excess, a_excess});
      EXPECT_LE(alpha_excess, tol.jump_slack * (1 + zeta_max) + floor_alpha) << "alpha jumps at t = " << tau;
      EXPECT_LE(a_excess, tol.jump_slack * (1 + j_max)) << "a jumps at t = " << tau;
    }
  }

  // Per piece: derivatives against finite differences at random interior points, the paper's
  // formulas, constant axis and straight lines in linear regions.
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int p = 0; p < pieces; ++p) {
    const double begin = double(tr.piece_start(p));
    const double end = piece_end(p);
    const bool blend = p % 2 == 0;
    const double middle = 0.5 * (begin + end);
    // Keep clear of the second-derivative jumps at both ends and at the blend middle.
    const double room = blend ? 0.5 * (end - begin) : end - begin;
    // Power-of-two step and Scalar-representable times keep t +- h, t +- h/2 exact.
    // The C2 profile's polynomials are of degree 5 in time: in double a finer step keeps the
    // O(h^4) truncation of the differences near the tolerance in short blends (which is then
    // 5x wider: truncation and rounding meet at a few 1e-7).
    constexpr bool kDouble = std::is_same_v<Scalar, double>;
    const double divisor = c2 && kDouble ? 256 : 8;
    const double derivative_tol = c2 && kDouble ? 5 * tol.derivative : tol.derivative;
    const double h = std::exp2(std::floor(std::log2(std::min(tol.fd_step, room / divisor))));
    if (!(room > 4 * h) || h < (kDouble ? (c2 ? 1e-8 : 1e-7) : 1e-4)) continue;
    for (int k = 0; k < points_per_piece; ++k) {
      double t = begin + 2 * h + (room - 4 * h) * unit(rng);
      if (blend && unit(rng) < 0.5) t += 0.5 * (end - begin);
      t = double(Scalar(t));
      if (std::abs(t - middle) < 2 * h) continue;
      const Sample<Scalar> s = at(t);
      EXPECT_EQ(s.region, blend ? Region::Blend : Region::Linear);
      EXPECT_EQ(s.index, blend ? p / 2 : (p - 1) / 2);
      const double norm_err = std::abs(double(s.q.norm()) - 1.0);
      stats.norm_error = std::max(stats.norm_error, norm_err);
      EXPECT_LE(norm_err, tol.norm);

      const Eigen::Quaterniond q0 = to_double(s.q);
      // Rounding of t in Scalar moves the orientation by about |omega| eps |t|.
      const double time_slack =
          4 * double(std::numeric_limits<Scalar>::epsilon()) * (1 + std::abs(t)) * (1 + to_double(s.omega).norm());
      // One set of four samples serves all four numeric derivatives.
      const Sample<Scalar> around[4] = {at(t - h), at(t + h), at(t - h / 2), at(t + h / 2)};
      const auto numeric = [&](auto&& value) -> Eigen::Vector3d {
        return richardson(value(around[0]), value(around[1]), value(around[2]), value(around[3]), h);
      };
      const Eigen::Vector3d omega_fd =
          numeric([&](const Sample<Scalar>& x) -> Eigen::Vector3d { return rotation_vector<double>(to_double(x.q) * q0.conjugate()); });
      const Eigen::Vector3d alpha_fd = numeric([](const Sample<Scalar>& x) { return to_double(x.omega); });
      const Eigen::Vector3d v_fd = numeric([](const Sample<Scalar>& x) { return to_double(x.x); });
      const Eigen::Vector3d a_fd = numeric([](const Sample<Scalar>& x) { return to_double(x.v); });
      const Eigen::Vector3d zeta_fd = numeric([](const Sample<Scalar>& x) { return to_double(x.alpha); });
      const Eigen::Vector3d j_fd = numeric([](const Sample<Scalar>& x) { return to_double(x.a); });
      // Rounding of alpha (relative eps of its largest terms, |alpha| + |omega|^2) over h.
      const double zeta_rounding = 16 * double(std::numeric_limits<Scalar>::epsilon()) *
                                   (to_double(s.alpha).norm() + to_double(s.omega).squaredNorm()) / h;
      const double ez = std::max(0.0, (zeta_fd - to_double(s.angular_jerk)).norm() - floor_jerk - zeta_rounding) /
                        (1 + to_double(s.angular_jerk).norm());
      const double ej = (j_fd - to_double(s.jerk)).norm() / (1 + to_double(s.jerk).norm());
      stats.angular_jerk_error = std::max(stats.angular_jerk_error, ez);
      stats.jerk_error = std::max(stats.jerk_error, ej);
      EXPECT_LE(ez, tol.jerk_derivative) << "angular jerk vs alpha at t = " << t << " piece " << p;
      EXPECT_LE(ej, tol.jerk_derivative) << "jerk vs a at t = " << t << " piece " << p;
      const double ew = std::max(0.0, (omega_fd - to_double(s.omega)).norm() - floor_omega) / (1 + to_double(s.omega).norm());
      const double ea = std::max(0.0, (alpha_fd - to_double(s.alpha)).norm() - floor_alpha) / (1 + to_double(s.alpha).norm());
      const double ev = (v_fd - to_double(s.v)).norm() / (1 + to_double(s.v).norm());
      const double eacc = (a_fd - to_double(s.a)).norm() / (1 + to_double(s.a).norm());
      stats.omega_error = std::max(stats.omega_error, ew);
      stats.alpha_error = std::max(stats.alpha_error, ea);
      stats.v_error = std::max(stats.v_error, ev);
      stats.a_error = std::max(stats.a_error, eacc);
      EXPECT_LE(ew, derivative_tol) << "omega vs orientation at t = " << t << " piece " << p;
      EXPECT_LE(ea, derivative_tol) << "alpha vs omega at t = " << t << " piece " << p;
      EXPECT_LE(ev, derivative_tol) << "v vs x at t = " << t << " piece " << p;
      EXPECT_LE(eacc, derivative_tol) << "a vs v at t = " << t << " piece " << p;

      if (blend) {
        // Eqs. 10-20 and 29-30 evaluated independently with the free slerp.
        const int j = p / 2 + 1;
        const double tb = double(knot_waypoint(tr, j).tb);
        const double t_ij = knot_t[std::size_t(j)] - knot_t[std::size_t(j - 1)];
        const double t_jk = knot_t[std::size_t(j + 1)] - knot_t[std::size_t(j)];
        const double dt = t - begin;
        double u_ij = (t_ij - tb / 2) / t_ij + dt / t_ij - dt * dt / (2 * t_ij * tb);
        double u_jk = dt * dt / (2 * tb * t_jk);
        double u_j = dt <= tb / 2 ? 2 * dt * dt / (tb * tb) : 1 - 2 * (tb - dt) * (tb - dt) / (tb * tb);
        if (c2) {
          // docs/c2-blends.md: u_ij = 1 - (tb/t_ij) G(1 - sigma), u_jk = (tb/t_jk) G(sigma),
          // G(y) = y^3 - y^4/2, u_j = 6 sigma^5 - 15 sigma^4 + 10 sigma^3.
          const double sigma = dt / tb;
          const auto G = [](double y) { return y * y * y - 0.5 * y * y * y * y; };
          u_ij = 1 - tb / t_ij * G(1 - sigma);
          u_jk = tb / t_jk * G(sigma);
          u_j = sigma * sigma * sigma * (10 - 15 * sigma + 6 * sigma * sigma);
        }
        const Eigen::Quaterniond qi = to_double(knot_waypoint(tr, j - 1).q);
        const Eigen::Quaterniond qj = to_double(knot_waypoint(tr, j).q);
        const Eigen::Quaterniond qk = to_double(knot_waypoint(tr, j + 1).q);
        const Eigen::Quaterniond expected = slerp(slerp(qi, qj, u_ij), slerp(qj, qk, u_jk), u_j);
        const double err = (expected.coeffs() - q0.coeffs()).norm();
        stats.slerp_error = std::max(stats.slerp_error, err);
        EXPECT_LE(err, tol.exact + time_slack) << "blend differs from eqs. 14-20, 30 at t = " << t;
      } else {
        const int j = (p + 1) / 2;
        const double tj = knot_t[std::size_t(j)];
        const double dt = knot_t[std::size_t(j + 1)] - tj;
        const Eigen::Quaterniond qj = to_double(knot_waypoint(tr, j).q);
        const Eigen::Quaterniond qk = to_double(knot_waypoint(tr, j + 1).q);
        const double u = (t - tj) / dt;
        const double slerp_err = (slerp(qj, qk, u).coeffs() - q0.coeffs()).norm();
        // Signs are aligned, so the slerp follows 2 log(q_k q_j*) (not its shortest flip at 180 degrees).
        const Eigen::Vector3d axis = 2 * quat_log<double>(qk * qj.conjugate()) / dt;
        const double axis_err = (axis - to_double(s.omega)).norm();
        const Eigen::Vector3d xj = to_double(knot_waypoint(tr, j).x);
        const Eigen::Vector3d vel = (to_double(knot_waypoint(tr, j + 1).x) - xj) / dt;
        const double line_err = (xj + (t - tj) * vel - to_double(s.x)).norm() + (vel - to_double(s.v)).norm();
        stats.slerp_error = std::max(stats.slerp_error, slerp_err);
        stats.axis_error = std::max(stats.axis_error, axis_err);
        stats.line_error = std::max(stats.line_error, line_err);
        EXPECT_LE(slerp_err, tol.exact + time_slack) << "linear region differs from eq. 1 at t = " << t;
        EXPECT_LE(axis_err, tol.exact * (1 + axis.norm())) << "axis not that of q_k q_j* at t = " << t;
        EXPECT_LE(line_err, tol.exact * (1 + vel.norm() * (1 + std::abs(t)))) << "not straight at t = " << t;
        EXPECT_EQ(s.alpha.norm() + s.a.norm() + s.jerk.norm() + s.angular_jerk.norm(), Scalar(0))
            << "acceleration or jerk in a linear region";
      }
    }
  }

  // A cursor marching forward, then backward, gives exactly the random-access samples.
  TrajectoryCursor cursor;
  const double span = tn - t0;
  for (const double dir : {1.0, -1.0}) {
    for (int k = 0; k <= 12; ++k) {
      const double frac = dir > 0 ? k / 12.0 : 1.0 - k / 12.0;
      const Scalar t = Scalar(t0 + (frac * 1.2 - 0.1) * span);
      const Sample<Scalar> a = tr.sample(t, cursor);
      const Sample<Scalar> b = tr.sample(t);
      stats.samples += 2;
      EXPECT_EQ(a.q.coeffs(), b.q.coeffs());
      EXPECT_EQ(a.omega, b.omega);
      EXPECT_EQ(a.alpha, b.alpha);
      EXPECT_EQ(a.angular_jerk, b.angular_jerk);
      EXPECT_EQ(a.jerk, b.jerk);
      EXPECT_EQ(a.x, b.x);
      EXPECT_EQ(a.region, b.region);
      EXPECT_EQ(a.index, b.index);
    }
  }
}

/// The linear regions of two trajectories from the same waypoints (one per profile) are the
/// same motion: one random point per linear region, pose and twist compared.
template <int C, class Scalar>
void check_same_linear_regions(const Trajectory<C, Scalar>& tr, const Trajectory<C, Scalar>& other,
                               std::mt19937& rng, TrajectoryStats& stats, const Tolerances<Scalar>& tol = {}) {
  ASSERT_EQ(tr.piece_count(), other.piece_count());
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int p = 1; p < tr.piece_count(); p += 2) {
    ASSERT_EQ(tr.piece_start(p), other.piece_start(p));
    const double begin = double(tr.piece_start(p));
    const double end = double(tr.piece_start(p + 1));
    const Scalar t = Scalar(begin + (end - begin) * unit(rng));
    if (!(t >= tr.piece_start(p) && t < tr.piece_start(p + 1))) continue;
    const Sample<Scalar> a = tr.sample(t);
    const Sample<Scalar> b = other.sample(t);
    stats.samples += 2;
    const double err = (to_double(a.q).coeffs() - to_double(b.q).coeffs()).norm() +
                       (to_double(a.x) - to_double(b.x)).norm() + (to_double(a.omega) - to_double(b.omega)).norm() +
                       (to_double(a.v) - to_double(b.v)).norm();
    stats.parabolic_line_error = std::max(stats.parabolic_line_error, err);
    EXPECT_EQ(a.region, Region::Linear);
    EXPECT_LE(err, tol.exact) << "linear region " << p << " differs from the parabolic profile's at t = " << t;
  }
}

}  // namespace spb::test
