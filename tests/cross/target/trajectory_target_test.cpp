// Trajectory properties on the target's FPU, in the image's scalar (float on the M4F, double
// on the M7), over seeded random waypoint sets: unit norm, continuity across every piece
// boundary, angular velocity equal to the derivative of the orientation, constant axis between
// blends, rest at both ends, and the validation errors.
#include <cmath>
#include <random>
#include <span>
#include <type_traits>

#include "spb/quaternion.hpp"
#include "spb/trajectory.hpp"
#include "target_test.hpp"

namespace {

using Scalar = SPB_SCALAR;
using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
using Traj = spb::Trajectory<8, Scalar>;
constexpr bool kFloat = std::is_same_v<Scalar, float>;
constexpr int kWaypoints = 5;

struct Tolerance {
  double norm = kFloat ? 2e-6 : 1e-13;     // | |q| - 1 |
  double jump = kFloat ? 5e-4 : 1e-7;      // pose/omega jump across a boundary, per unit rate
  double omega = kFloat ? 5e-2 : 1e-6;     // |omega - numeric derivative| / (1 + |omega|)
  double axis = kFloat ? 2e-3 : 1e-9;      // |omega x omega'| / |omega|^2 in a linear region
  double rest = kFloat ? 1e-5 : 1e-12;     // pose error and twist at t0 and tn
  double step = kFloat ? 1e-3 : 1e-6;      // s, continuity and finite-difference step
};

Scalar uniform(std::mt19937& rng, double lo, double hi) {
  std::uniform_real_distribution<double> d(lo, hi);
  return static_cast<Scalar>(d(rng));
}

// Waypoints 0.4-1 s apart with 0.05-0.2 s blends (never overlapping) and turns of up to 1.2 rad.
void random_waypoints(std::mt19937& rng, spb::Waypoint<Scalar> (&w)[kWaypoints]) {
  Eigen::Quaternion<Scalar> q = Eigen::Quaternion<Scalar>::Identity();
  Scalar t = uniform(rng, -1.0, 1.0);
  for (int i = 0; i < kWaypoints; ++i) {
    w[i].t = t;
    w[i].tb = uniform(rng, 0.05, 0.2);
    w[i].x = Vector3(uniform(rng, -0.5, 0.5), uniform(rng, -0.5, 0.5), uniform(rng, 0.0, 0.8));
    const Vector3 turn(uniform(rng, -0.7, 0.7), uniform(rng, -0.7, 0.7), uniform(rng, -0.7, 0.7));
    q = (spb::from_rotation_vector<Scalar>(turn) * q).normalized();
    w[i].q = q;
    t += uniform(rng, 0.4, 1.0);
  }
}

Vector3 numeric_omega(const Traj& tr, Scalar t, Scalar h) {
  const Eigen::Quaternion<Scalar> a = tr.sample(t - h).q;
  Eigen::Quaternion<Scalar> b = tr.sample(t + h).q;
  if (a.coeffs().dot(b.coeffs()) < Scalar(0)) b.coeffs() = -b.coeffs();
  const Eigen::Quaternion<Scalar> q = tr.sample(t).q;
  const Eigen::Quaternion<Scalar> dq(Eigen::Matrix<Scalar, 4, 1>((b.coeffs() - a.coeffs()) / (Scalar(2) * h)));
  return Scalar(2) * (dq * q.conjugate()).vec();
}

}  // namespace

TEST(TrajectoryOnTarget, RandomTrajectoriesKeepTheirProperties) {
  const Tolerance tol;
  std::mt19937 rng(20260514U);
  for (int c = 0; c < spb::target_test::kPropertyCases; ++c) {
    spb::Waypoint<Scalar> w[kWaypoints];
    random_waypoints(rng, w);
    Traj tr;
    ASSERT_TRUE(tr.generate(std::span<const spb::Waypoint<Scalar>>(w)).ok()) << "case " << c;
    ASSERT_EQ(tr.piece_count(), 2 * kWaypoints - 1);

    for (const bool at_end : {false, true}) {
      const int i = at_end ? kWaypoints - 1 : 0;
      const spb::Sample<Scalar> s = tr.sample(at_end ? tr.end_time() : tr.start_time());
      const double err = static_cast<double>((s.x - w[i].x).norm() + s.v.norm() + s.omega.norm() +
                                             spb::quat_angle(s.q, tr.waypoint(i).q));
      EXPECT_LE(err, tol.rest) << "case " << c << (at_end ? " not at rest at tn" : " not at rest at t0");
    }

    const auto h = static_cast<Scalar>(tol.step);
    for (int p = 1; p < tr.piece_count(); ++p) {
      const Scalar tau = tr.piece_start(p);
      const spb::Sample<Scalar> before = tr.sample(tau - h);
      const spb::Sample<Scalar> after = tr.sample(tau + h);
      // First-order bound: over 2h nothing moves faster than the larger rate on either side.
      const auto rates = [](const spb::Sample<Scalar>& s) {
        return static_cast<double>(s.omega.norm() + s.v.norm() + s.alpha.norm() + s.a.norm());
      };
      const double rate = 1.0 + (rates(before) > rates(after) ? rates(before) : rates(after));
      const double pose_jump = static_cast<double>((after.x - before.x).norm() +
                                                   spb::quat_angle(after.q, before.q));
      const double twist_jump = static_cast<double>((after.omega - before.omega).norm() +
                                                    (after.v - before.v).norm());
      EXPECT_LE(pose_jump, 2.0 * static_cast<double>(h) * rate + tol.jump) << "case " << c << " piece " << p;
      EXPECT_LE(twist_jump, 2.0 * static_cast<double>(h) * rate + tol.jump) << "case " << c << " piece " << p;
    }

    for (int k = 0; k < 40; ++k) {
      const Scalar t = uniform(rng, static_cast<double>(tr.start_time()), static_cast<double>(tr.end_time()));
      const spb::Sample<Scalar> s = tr.sample(t);
      EXPECT_NEAR(s.q.norm(), 1.0, tol.norm) << "case " << c << " t " << t;
      const Vector3 fd = numeric_omega(tr, t, h);
      const double err = static_cast<double>((s.omega - fd).norm()) / (1.0 + static_cast<double>(s.omega.norm()));
      // Skip samples whose finite-difference window crosses a piece boundary.
      const bool crosses = [&] {
        for (int p = 1; p < tr.piece_count(); ++p) {
          if (std::abs(static_cast<double>(tr.piece_start(p) - t)) < 2.0 * static_cast<double>(h)) return true;
        }
        return false;
      }();
      if (!crosses) {
        EXPECT_LE(err, tol.omega) << "case " << c << " t " << t;
      }
      if (s.region == spb::Region::Linear && s.omega.norm() > Scalar(1e-3)) {
        const spb::Sample<Scalar> later = tr.sample(t + h);
        if (later.region == spb::Region::Linear && later.index == s.index) {
          const double axis = static_cast<double>(s.omega.cross(later.omega).norm() / s.omega.squaredNorm());
          EXPECT_LE(axis, tol.axis) << "case " << c << " t " << t;
        }
      }
    }
  }
}

TEST(TrajectoryOnTarget, CursorMarchingMatchesRandomAccess) {
  std::mt19937 rng(7U);
  spb::Waypoint<Scalar> w[kWaypoints];
  random_waypoints(rng, w);
  Traj tr;
  ASSERT_TRUE(tr.generate(std::span<const spb::Waypoint<Scalar>>(w)).ok());
  spb::TrajectoryCursor cursor;
  const Scalar dt = Scalar(0.001);
  for (Scalar t = tr.start_time(); t < tr.end_time(); t += dt) {
    const spb::Sample<Scalar> a = tr.sample(t, cursor);
    const spb::Sample<Scalar> b = tr.sample(t);
    ASSERT_TRUE((a.q.coeffs() - b.q.coeffs()).norm() == Scalar(0) && (a.x - b.x).norm() == Scalar(0))
        << "t " << t;
  }
}

TEST(TrajectoryOnTarget, RejectsInvalidWaypoints) {
  std::mt19937 rng(11U);
  spb::Waypoint<Scalar> w[kWaypoints];
  random_waypoints(rng, w);
  Traj tr;
  const auto span = std::span<const spb::Waypoint<Scalar>>(w);

  spb::Waypoint<Scalar> bad[kWaypoints];
  for (int i = 0; i < kWaypoints; ++i) bad[i] = w[i];
  bad[2].t = bad[1].t;
  spb::Status s = tr.generate(std::span<const spb::Waypoint<Scalar>>(bad));
  EXPECT_EQ(s.error(), spb::Error::NonIncreasingTime);
  EXPECT_EQ(s.index(), 2);
  EXPECT_EQ(tr.size(), 0);

  for (int i = 0; i < kWaypoints; ++i) bad[i] = w[i];
  bad[3].x(1) = std::numeric_limits<Scalar>::quiet_NaN();
  EXPECT_EQ(tr.generate(std::span<const spb::Waypoint<Scalar>>(bad)).error(), spb::Error::NonFinite);

  for (int i = 0; i < kWaypoints; ++i) bad[i] = w[i];
  bad[1].tb = Scalar(0);
  EXPECT_EQ(tr.generate(std::span<const spb::Waypoint<Scalar>>(bad)).error(), spb::Error::NonPositiveBlend);

  for (int i = 0; i < kWaypoints; ++i) bad[i] = w[i];
  bad[1].tb = (bad[2].t - bad[1].t) * Scalar(3);
  EXPECT_EQ(tr.generate(std::span<const spb::Waypoint<Scalar>>(bad)).error(), spb::Error::BlendOverlap);

  for (int i = 0; i < kWaypoints; ++i) bad[i] = w[i];
  bad[4].q.coeffs() *= Scalar(1.1);
  EXPECT_EQ(tr.generate(std::span<const spb::Waypoint<Scalar>>(bad)).error(), spb::Error::NotUnitQuaternion);

  EXPECT_EQ(tr.generate(span.first(1)).error(), spb::Error::TooFewWaypoints);
  EXPECT_TRUE(tr.generate(span).ok());
}
