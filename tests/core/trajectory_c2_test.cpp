// The C2 blend profile (docs/c2-blends.md) on the degenerate inputs: repeated waypoints, 1e-12
// rad steps, half turns, exactly touching windows, tiny blend times, two waypoints; rest with
// zero acceleration at both ends; the closed-form translation peaks the timing relies on; the
// default profile; and the third partials of the slerp weights behind the angular jerk.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "trajectory_checks.hpp"

namespace spb::test {
namespace {

using Traj = Trajectory<kDefaultTrajectoryCapacity, double>;
using Vec3d = Eigen::Vector3d;

Eigen::Quaterniond rot(double angle, const Vec3d& axis) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis.normalized()));
}

Waypoint<double> wp(double t, double tb, const Vec3d& x, const Eigen::Quaterniond& q) {
  Waypoint<double> w;
  w.t = t;
  w.tb = tb;
  w.x = x;
  w.q = q;
  return w;
}

std::vector<Waypoint<double>> four(double tb_end = 0.5, double tb_mid = 0.5) {
  return {wp(0, tb_end, {0, 0, 0}, rot(0, {0, 0, 1})), wp(2, tb_mid, {1, 0, 0}, rot(1.0, {0, 0, 1})),
          wp(4, tb_mid, {1, 1, 0}, rot(2.0, {1, 1, 0})), wp(6, tb_end, {0, 1, 1}, rot(0.5, {1, 0, 0}))};
}

void check_c2(const std::vector<Waypoint<double>>& w, const char* label) {
  Traj tr;
  ASSERT_TRUE(tr.generate(w, BlendProfile::C2).ok()) << label;
  EXPECT_EQ(tr.profile(), BlendProfile::C2);
  std::mt19937 rng(11);
  TrajectoryStats stats;
  check_trajectory(tr, rng, stats, Tolerances<double>{}, 8);
  Traj parabolic;
  ASSERT_TRUE(parabolic.generate(w).ok());
  check_same_linear_regions(tr, parabolic, rng, stats);
  stats.print(label);
}

TEST(TrajectoryC2, DefaultProfileIsParabolic) {
  Traj tr;
  ASSERT_TRUE(tr.generate(four()).ok());
  EXPECT_EQ(tr.profile(), BlendProfile::Parabolic);
  // The parabolic blend keeps its constant acceleration (v_jk - v_ij)/tb.
  const Sample<double> s = tr.sample(1.8);
  EXPECT_EQ(s.region, Region::Blend);
  EXPECT_LT((s.a - Vec3d(-1.0 / 1.75, 1.0 / 2, 0) / 0.5).norm(), 1e-12);
  ASSERT_TRUE(tr.generate(four(), BlendProfile::C2).ok());
  ASSERT_FALSE(tr.generate(std::vector<Waypoint<double>>{}, BlendProfile::C2).ok());
  EXPECT_EQ(tr.profile(), BlendProfile::Parabolic) << "an empty trajectory reports the default";
}

TEST(TrajectoryC2, FourWaypoints) { check_c2(four(), "C2, four waypoints"); }

TEST(TrajectoryC2, TwoWaypoints) {
  check_c2({wp(1, 0.4, {0, 0, 0}, rot(0.3, {1, 2, 3})), wp(3, 0.6, {1, -1, 2}, rot(2.9, {-1, 0, 1}))},
           "C2, two waypoints");
}

TEST(TrajectoryC2, RepeatedAndIdenticalWaypoints) {
  std::vector<Waypoint<double>> w = four();
  w[2].q = w[1].q;
  w[2].x = w[1].x;
  check_c2(w, "C2, repeated middle waypoint");
  const Eigen::Quaterniond q = rot(1.2, {1, 1, 1});
  const std::vector<Waypoint<double>> same = {wp(0, 0.5, {1, 2, 3}, q), wp(1, 0.5, {1, 2, 3}, q),
                                              wp(2, 0.5, {1, 2, 3}, q), wp(3, 0.5, {1, 2, 3}, q)};
  Traj tr;
  ASSERT_TRUE(tr.generate(same, BlendProfile::C2).ok());
  for (double t = -0.5; t <= 3.5; t += 0.01) {
    const Sample<double> s = tr.sample(t);
    EXPECT_LT((s.q.coeffs() - q.coeffs()).norm(), 1e-15) << t;
    // Round-off only: with fused multiply-add (aarch64) q^-1 q leaves ~1e-16 rad, which the
    // derivatives divide by up to t_b^3.
    EXPECT_LE(s.omega.norm() + s.alpha.norm() + s.angular_jerk.norm() + s.v.norm() + s.a.norm() + s.jerk.norm(),
              1e-13)
        << t;
  }
  check_c2(same, "C2, identical waypoints");
}

TEST(TrajectoryC2, NeighboursTenToTheMinusTwelveRadApart) {
  std::vector<Waypoint<double>> w = four();
  w[1].q = rot(1e-12, {0.3, -0.2, 1}) * w[0].q;
  w[2].q = rot(1e-12, {1, 0, 0}) * w[1].q;
  w[3].q = rot(1e-12, {0, 1, 0}) * w[2].q;
  check_c2(w, "C2, waypoints 1e-12 rad apart");
  Traj tr;
  ASSERT_TRUE(tr.generate(w, BlendProfile::C2).ok());
  for (double t = 0; t <= 6; t += 0.001) {
    const Sample<double> s = tr.sample(t);
    ASSERT_TRUE(s.angular_jerk.allFinite()) << t;
    EXPECT_LT(s.angular_jerk.norm(), 1e-9) << t;
  }
}

TEST(TrajectoryC2, HalfTurns) {
  check_c2({wp(0, 0.5, {0, 0, 0}, Eigen::Quaterniond(1, 0, 0, 0)), wp(2, 0.5, {0, 0, 0}, Eigen::Quaterniond(0, 1, 0, 0)),
            wp(4, 0.5, {0, 0, 0}, Eigen::Quaterniond(0, 0, 1, 0)), wp(6, 0.5, {0, 0, 0}, Eigen::Quaterniond(0, 0, 0, 1))},
           "C2, 180 degree steps");
}

TEST(TrajectoryC2, ExactlyTouchingWindows) {
  // t1 - t0 = tb0 + tb1/2, t2 - t1 = (tb1 + tb2)/2, t3 - t2 = tb3 + tb2/2: no linear region.
  const std::vector<Waypoint<double>> w = four(1.0, 2.0);
  Traj tr;
  ASSERT_TRUE(tr.generate(w, BlendProfile::C2).ok());
  for (int p = 1; p < tr.piece_count(); p += 2) {
    EXPECT_EQ(tr.piece_start(p), tr.piece_start(p + 1)) << "linear region " << p << " has a length";
  }
  check_c2(w, "C2, touching windows");
}

TEST(TrajectoryC2, TinyBlendTimes) {
  check_c2(four(1e-6, 1e-6), "C2, blends of 1 us");
  check_c2(four(1e-3, 2e-5), "C2, blends of 1 ms and 20 us");
}

TEST(TrajectoryC2, RestAtBothEndsWithZeroAcceleration) {
  Traj tr;
  const std::vector<Waypoint<double>> w = four();
  ASSERT_TRUE(tr.generate(w, BlendProfile::C2).ok());
  for (const double t : {0.0, 6.0}) {
    const Sample<double> s = tr.sample(t);
    const Waypoint<double>& end = t == 0.0 ? w[0] : w[3];
    EXPECT_EQ(s.x, end.x) << t;
    EXPECT_LE((s.q.coeffs() - end.q.coeffs()).norm(), 4e-16) << t;
    EXPECT_EQ(s.v.norm() + s.omega.norm() + s.a.norm() + s.alpha.norm(), 0.0) << t;
  }
  // Unlike the parabolic profile, whose first blend starts with a = v_01 / tb0.
  Traj parabolic;
  ASSERT_TRUE(parabolic.generate(w).ok());
  EXPECT_GT(parabolic.sample(0.0).a.norm(), 0.5);
}

TEST(TrajectoryC2, TranslationPeaksAreTheClosedForms) {
  // Inside blend j: a = (v_jk - v_ij) 6 sigma (1 - sigma) / tb, peak 1.5 |dv| / tb at the
  // middle; jerk peak 6 |dv| / tb^2 at the ends; speed between |v_ij| and |v_jk|;
  // deviation from x_j at t_j = 3 |dv| tb / 32.
  Traj tr;
  const std::vector<Waypoint<double>> w = four();
  ASSERT_TRUE(tr.generate(w, BlendProfile::C2).ok());
  const Vec3d v_in = (w[1].x - w[0].x) / (2.0 - 0.25);
  const Vec3d v_out = (w[2].x - w[1].x) / 2.0;
  const double dv = (v_out - v_in).norm();
  const Sample<double> middle = tr.sample(2.0);
  EXPECT_NEAR(middle.a.norm(), 1.5 * dv / 0.5, 1e-12);
  EXPECT_NEAR((middle.x - w[1].x).norm(), 3.0 * dv * 0.5 / 32.0, 1e-12);
  EXPECT_NEAR(tr.sample(1.75).jerk.norm(), 6.0 * dv / 0.25, 1e-9);
  EXPECT_NEAR(tr.sample(std::nextafter(2.25, 0.0)).jerk.norm(), 6.0 * dv / 0.25, 1e-9);
  for (double t = 1.75; t <= 2.25; t += 1e-3) {
    EXPECT_LE(tr.sample(t).v.norm(), std::max(v_in.norm(), v_out.norm()) + 1e-12) << t;
  }
}

TEST(TrajectoryC2, FloatMatchesDouble) {
  Trajectory<kDefaultTrajectoryCapacity, float> tf;
  std::vector<Waypoint<float>> wf;
  for (const Waypoint<double>& w : four()) {
    Waypoint<float> f;
    f.t = float(w.t);
    f.tb = float(w.tb);
    f.x = w.x.cast<float>();
    f.q = w.q.cast<float>();
    wf.push_back(f);
  }
  ASSERT_TRUE(tf.generate(wf, BlendProfile::C2).ok());
  Traj td;
  ASSERT_TRUE(td.generate(four(), BlendProfile::C2).ok());
  for (double t = 0; t <= 6; t += 0.01) {
    const Sample<float> a = tf.sample(float(t));
    const Sample<double> b = td.sample(double(float(t)));
    EXPECT_LT((a.alpha.cast<double>() - b.alpha).norm(), 1e-4 * (1 + b.alpha.norm())) << t;
    EXPECT_LT((a.angular_jerk.cast<double>() - b.angular_jerk).norm(), 1e-3 * (1 + b.angular_jerk.norm())) << t;
    EXPECT_LT((a.jerk.cast<double>() - b.jerk).norm(), 1e-4 * (1 + b.jerk.norm())) << t;
  }
  std::mt19937 rng(3);
  TrajectoryStats stats;
  stats.step_label = "2.5e-4 s";
  check_trajectory(tf, rng, stats, Tolerances<float>{}, 8);
  stats.print("C2, float, four waypoints");
}

TEST(SlerpWeights, ThirdPartialsMatchNumericSecondPartials) {
  // Central differences of the second partials, on both sides of the series / closed-form
  // switch (away from it the closed form's second lambda partial has too few digits for a
  // difference quotient) and towards pi/2 (lambda = 1), for both weights.
  double worst = 0;
  for (const double lambda : {1e-6, 5e-4, 9.9e-4, 0.1, 0.3, 0.9}) {
    for (const double u : {0.0, 0.2, 0.5, 0.9, 1.0}) {
      const SlerpWeights<double> w = slerp_weights<3>(u, lambda);
      const double h = 1e-4 * std::min(lambda, 1e-2);
      const double hu = 1e-5;
      const SlerpWeights<double> lp = slerp_weights<2>(u, lambda + h), lm = slerp_weights<2>(u, lambda - h);
      const SlerpWeights<double> up = slerp_weights<2>(u + hu, lambda), um = slerp_weights<2>(u - hu, lambda);
      for (const auto member : {&SlerpWeights<double>::a, &SlerpWeights<double>::b}) {
        const SlerpWeight<double>& f = w.*member;
        const double f_uuu = ((up.*member).f_uu - (um.*member).f_uu) / (2 * hu);
        const double f_uul = ((up.*member).f_ul - (um.*member).f_ul) / (2 * hu);
        const double f_ull = ((lp.*member).f_ul - (lm.*member).f_ul) / (2 * h);
        const double f_lll = ((lp.*member).f_ll - (lm.*member).f_ll) / (2 * h);
        for (const auto& [exact, numeric] : {std::pair{f.f_uuu, f_uuu}, std::pair{f.f_uul, f_uul},
                                              std::pair{f.f_ull, f_ull}, std::pair{f.f_lll, f_lll}}) {
          const double err = std::abs(exact - numeric) / (1 + std::abs(exact));
          worst = std::max(worst, err);
          EXPECT_LT(err, 1e-5) << "u " << u << " lambda " << lambda << " exact " << exact << " numeric " << numeric;
        }
      }
    }
  }
  std::printf("[slerp weights] third partials vs numeric second partials: worst relative %.3e\n", worst);
}

TEST(SlerpWeights, ThirdPartialsOfSeriesAndClosedFormAgree) {
  // Where both are accurate (lambda from the switch at 1e-3 to 4e-2, the series' range).
  double worst = 0;
  for (const double lambda : {1.0001e-3, 3e-3, 1e-2, 4e-2}) {
    for (const double u : {0.0, 0.3, 0.5, 0.8, 1.0}) {
      const SlerpWeights<double> s = slerp_weights_series<3>(u, lambda);
      const SlerpWeights<double> d = slerp_weights_direct<3>(u, lambda);
      for (const auto member : {&SlerpWeights<double>::a, &SlerpWeights<double>::b}) {
        const SlerpWeight<double>& x = s.*member;
        const SlerpWeight<double>& y = d.*member;
        for (const auto& [p, q] : {std::pair{x.f_uuu, y.f_uuu}, std::pair{x.f_uul, y.f_uul},
                                    std::pair{x.f_ull, y.f_ull}, std::pair{x.f_lll, y.f_lll}}) {
          const double err = std::abs(p - q) / (1 + std::abs(p));
          worst = std::max(worst, err);
          EXPECT_LT(err, 1e-6) << "u " << u << " lambda " << lambda << " series " << p << " closed form " << q;
        }
      }
    }
  }
  std::printf("[slerp weights] third partials, series vs closed form: worst relative %.3e\n", worst);
}

}  // namespace
}  // namespace spb::test
