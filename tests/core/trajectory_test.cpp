// Trajectory: every validation error with its index, degenerate inputs (repeated waypoints,
// 1e-12 rad steps, 180 degree steps, q / -q neighbours, two waypoints, blends that exactly
// touch), holding outside [t0, tn], cursors, evaluation levels and the float instantiation.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "trajectory_checks.hpp"

namespace spb::test {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

Eigen::Quaterniond rot(double angle, const Eigen::Vector3d& axis) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis.normalized()));
}

Waypoint<double> wp(double t, double tb, const Eigen::Vector3d& x, const Eigen::Quaterniond& q) {
  Waypoint<double> w;
  w.t = t;
  w.tb = tb;
  w.x = x;
  w.q = q;
  return w;
}

// Four waypoints 2 s apart, blends 0.5 s, distinct rotations and positions.
std::vector<Waypoint<double>> four() {
  return {wp(0, 0.5, {0, 0, 0}, rot(0, {0, 0, 1})), wp(2, 0.5, {1, 0, 0}, rot(1.0, {0, 0, 1})),
          wp(4, 0.5, {1, 1, 0}, rot(2.0, {1, 1, 0})), wp(6, 0.5, {0, 1, 1}, rot(0.5, {1, 0, 0}))};
}

using Traj = Trajectory<kDefaultTrajectoryCapacity, double>;

void expect_error(const std::vector<Waypoint<double>>& w, Error error, int index) {
  Traj tr;
  ASSERT_TRUE(tr.generate(four()).ok());
  const Status s = tr.generate(w);
  EXPECT_EQ(s, Status(error, index)) << "got " << to_string(s.error()) << " at " << s.index();
  EXPECT_EQ(tr.size(), 0) << "left non-empty after an error";
  const Sample<double> empty = tr.sample(1.0);
  EXPECT_EQ(empty.region, Region::Hold);
  EXPECT_EQ(empty.index, -1);
  EXPECT_TRUE(empty.q.coeffs().allFinite() && empty.omega.allFinite());
}

void check_all(const Traj& tr, const char* label) {
  std::mt19937 rng(7);
  TrajectoryStats stats;
  check_trajectory(tr, rng, stats, Tolerances<double>{}, 8);
  stats.print(label);
}

TEST(TrajectoryErrors, TooFewWaypoints) {
  expect_error({}, Error::TooFewWaypoints, -1);
  expect_error({four()[0]}, Error::TooFewWaypoints, -1);
}

TEST(TrajectoryErrors, CapacityExceeded) {
  Trajectory<3, double> tr;
  std::vector<Waypoint<double>> w = four();
  EXPECT_EQ(tr.generate(w), Status(Error::CapacityExceeded, 3));
  w.pop_back();
  EXPECT_TRUE(tr.generate(w).ok());
}

TEST(TrajectoryErrors, NonFiniteAtItsIndex) {
  for (int i = 0; i < 4; ++i) {
    for (const double bad : {kNaN, kInf, -kInf}) {
      std::vector<Waypoint<double>> w = four();
      w[std::size_t(i)].t = bad;
      expect_error(w, Error::NonFinite, i);
      w = four();
      w[std::size_t(i)].tb = bad;
      expect_error(w, Error::NonFinite, i);
      w = four();
      w[std::size_t(i)].x.y() = bad;
      expect_error(w, Error::NonFinite, i);
      w = four();
      w[std::size_t(i)].q.z() = bad;
      expect_error(w, Error::NonFinite, i);
    }
  }
}

TEST(TrajectoryErrors, NonFiniteDerivedConstant) {
  // A blend so short that 1 / tb^2 overflows.
  std::vector<Waypoint<double>> w = four();
  w[2].tb = 1e-200;
  expect_error(w, Error::NonFinite, 2);
}

TEST(TrajectoryErrors, NotUnitQuaternionBeyondToleranceOnly) {
  std::vector<Waypoint<double>> w = four();
  w[2].q.coeffs() *= 1.0 + 2e-6;
  expect_error(w, Error::NotUnitQuaternion, 2);
  w[2].q = Eigen::Quaterniond(0, 0, 0, 0);
  expect_error(w, Error::NotUnitQuaternion, 2);
  w = four();
  w[1].q.coeffs() *= 1.0 + 0.9e-6;
  w[3].q.coeffs() *= 1.0 - 0.9e-6;
  Traj tr;
  ASSERT_TRUE(tr.generate(w).ok());
  EXPECT_NEAR(tr.waypoint(1).q.norm(), 1.0, 1e-15);
  EXPECT_NEAR(tr.waypoint(3).q.norm(), 1.0, 1e-15);
  EXPECT_NEAR(tr.sample(5.0).q.norm(), 1.0, 1e-15);
}

TEST(TrajectoryErrors, NonPositiveBlend) {
  for (int i = 0; i < 4; ++i) {
    for (const double tb : {0.0, -0.5, -0.0}) {
      std::vector<Waypoint<double>> w = four();
      w[std::size_t(i)].tb = tb;
      expect_error(w, Error::NonPositiveBlend, i);
    }
  }
}

TEST(TrajectoryErrors, NonIncreasingTime) {
  std::vector<Waypoint<double>> w = four();
  w[2].t = w[1].t;
  expect_error(w, Error::NonIncreasingTime, 2);
  w = four();
  w[3].t = 1.0;
  expect_error(w, Error::NonIncreasingTime, 3);
  w = four();
  w[1].t = -1.0;
  expect_error(w, Error::NonIncreasingTime, 1);
}

TEST(TrajectoryErrors, FirstErrorByIndexWins) {
  std::vector<Waypoint<double>> w = four();
  w[3].tb = 0;
  w[1].q.coeffs() *= 2.0;
  expect_error(w, Error::NotUnitQuaternion, 1);
}

// NOTES 7: t_j + tb_j/2 <= t_k - tb_k/2 over the virtual waypoints at t0 + tb0/2 and
// tn - tbn/2, i.e. first window [t0, t0 + tb0], last [tn - tbn, tn]. Exact touch is allowed.
TEST(TrajectoryErrors, BlendOverlapInteriorAndTouch) {
  std::vector<Waypoint<double>> w = four();  // interior 1 and 2 at 2 s and 4 s
  w[1].tb = 2.0;
  w[2].tb = 2.0;  // 2 + 1 == 4 - 1: touch
  Traj tr;
  ASSERT_TRUE(tr.generate(w).ok());
  EXPECT_EQ(tr.piece_start(3), tr.piece_start(4)) << "touching blends leave a zero-length linear region";
  check_all(tr, "touching interior blends");
  w[2].tb = 2.0 + 1e-9;
  expect_error(w, Error::BlendOverlap, 2);
}

TEST(TrajectoryErrors, BlendOverlapFirstAndLast) {
  std::vector<Waypoint<double>> w = four();
  w[0].tb = 1.5;
  w[1].tb = 1.0;  // t1 - t0 = 2 = tb0 + tb1 / 2: touch
  w[3].tb = 1.5;
  w[2].tb = 1.0;  // t3 - t2 = 2 = tb3 + tb2 / 2: touch
  Traj tr;
  ASSERT_TRUE(tr.generate(w).ok());
  check_all(tr, "touching first and last blends");
  std::vector<Waypoint<double>> bad = w;
  bad[0].tb = 1.5 + 1e-9;
  expect_error(bad, Error::BlendOverlap, 1);
  bad = w;
  bad[3].tb = 1.5 + 1e-9;
  expect_error(bad, Error::BlendOverlap, 3);
}

TEST(TrajectoryErrors, BlendOverlapTwoWaypoints) {
  std::vector<Waypoint<double>> w = {four()[0], four()[1]};
  w[0].tb = 1.25;
  w[1].tb = 0.75;  // t1 - t0 = 2 = tb0 + tb1: touch
  Traj tr;
  ASSERT_TRUE(tr.generate(w).ok());
  EXPECT_EQ(tr.piece_count(), 3);
  check_all(tr, "two waypoints, touching blends");
  w[1].tb = 0.75 + 1e-9;
  expect_error(w, Error::BlendOverlap, 1);
}

TEST(TrajectoryDegenerate, TwoWaypoints) {
  Traj tr;
  const std::vector<Waypoint<double>> w = {wp(1, 0.4, {0, 0, 0}, rot(0.3, {1, 2, 3})),
                                           wp(3, 0.6, {1, -1, 2}, rot(2.9, {-1, 0, 1}))};
  ASSERT_TRUE(tr.generate(w).ok());
  check_all(tr, "two waypoints");
  // The linear region rotates about the axis of q1 q0* at the constant rate.
  const Sample<double> s = tr.sample(2.0);
  EXPECT_EQ(s.region, Region::Linear);
  const Eigen::Vector3d expected =
      rotation_vector<double>(w[1].q * w[0].q.conjugate()) / ((3.0 - 0.3) - (1.0 + 0.2));
  EXPECT_LT((s.omega - expected).norm(), 1e-14);
}

TEST(TrajectoryDegenerate, AllWaypointsIdentical) {
  const Eigen::Quaterniond q = rot(1.2, {1, 1, 1});
  const std::vector<Waypoint<double>> w = {wp(0, 0.5, {1, 2, 3}, q), wp(1, 0.5, {1, 2, 3}, q),
                                           wp(2, 0.5, {1, 2, 3}, q), wp(3, 0.5, {1, 2, 3}, q)};
  Traj tr;
  ASSERT_TRUE(tr.generate(w).ok());
  for (double t = -0.5; t <= 3.5; t += 0.01) {
    const Sample<double> s = tr.sample(t);
    EXPECT_LT((s.q.coeffs() - q.coeffs()).norm(), 1e-15) << t;
    EXPECT_EQ(s.x, w[0].x) << t;
    // Exactly 0 without fused multiply-add (x86-64 baseline); targets that contract a*b+c
    // (aarch64, Cortex-M) leave round-off of the order of 1e-17.
    EXPECT_LE(s.omega.norm() + s.alpha.norm() + s.v.norm() + s.a.norm(), 1e-15) << t;
  }
  check_all(tr, "identical waypoints");
}

TEST(TrajectoryDegenerate, RepeatedWaypointInTheMiddle) {
  std::vector<Waypoint<double>> w = four();
  w[2].q = w[1].q;
  w[2].x = w[1].x;
  Traj tr;
  ASSERT_TRUE(tr.generate(w).ok());
  check_all(tr, "repeated middle waypoint");
  EXPECT_EQ(tr.sample(3.0).omega.norm(), 0.0) << "no rotation between identical waypoints";
}

TEST(TrajectoryDegenerate, NeighboursTenToTheMinusTwelveRadApart) {
  std::vector<Waypoint<double>> w = four();
  w[1].q = rot(1e-12, {0.3, -0.2, 1}) * w[0].q;
  w[2].q = rot(1e-12, {1, 0, 0}) * w[1].q;
  w[3].q = rot(1e-12, {0, 1, 0}) * w[2].q;
  Traj tr;
  ASSERT_TRUE(tr.generate(w).ok());
  check_all(tr, "waypoints 1e-12 rad apart");
  for (double t = 0; t <= 6; t += 0.001) {
    const Sample<double> s = tr.sample(t);
    ASSERT_TRUE(s.q.coeffs().allFinite() && s.omega.allFinite() && s.alpha.allFinite()) << t;
    EXPECT_LT(s.omega.norm(), 1e-11) << t;
    EXPECT_LT(s.alpha.norm(), 1e-10) << t;
  }
}

TEST(TrajectoryDegenerate, ExactlyHalfTurnApart) {
  // Rotation angle pi between neighbours: the 4-D angle is pi/2, q0 . q1 = 0.
  const std::vector<Waypoint<double>> w = {
      wp(0, 0.5, {0, 0, 0}, Eigen::Quaterniond(1, 0, 0, 0)), wp(2, 0.5, {0, 0, 0}, Eigen::Quaterniond(0, 1, 0, 0)),
      wp(4, 0.5, {0, 0, 0}, Eigen::Quaterniond(0, 0, 1, 0)), wp(6, 0.5, {0, 0, 0}, Eigen::Quaterniond(0, 0, 0, 1))};
  Traj tr;
  ASSERT_TRUE(tr.generate(w).ok());
  check_all(tr, "180 degree steps");
  const Sample<double> s = tr.sample(1.0);
  EXPECT_EQ(s.region, Region::Linear);
  EXPECT_NEAR(s.omega.x(), kPi / (2.0 - 0.25), 1e-14);
  EXPECT_NEAR(s.omega.y(), 0.0, 1e-14);
  EXPECT_NEAR(s.omega.z(), 0.0, 1e-14);
}

TEST(TrajectoryDegenerate, AntipodalNeighboursAreTheSameRotation) {
  std::vector<Waypoint<double>> w = four();
  w[1].q.coeffs() = -w[0].q.coeffs();
  w[3].q.coeffs() = -w[3].q.coeffs();
  Traj tr;
  ASSERT_TRUE(tr.generate(w).ok());
  EXPECT_EQ(tr.waypoint(1).q.coeffs(), w[0].q.coeffs()) << "sign not aligned";
  EXPECT_GE(tr.waypoint(3).q.coeffs().dot(tr.waypoint(2).q.coeffs()), 0.0);
  EXPECT_EQ(tr.sample(1.0).omega.norm(), 0.0) << "q and -q must not rotate";
  check_all(tr, "q and -q neighbours");
  std::vector<Waypoint<double>> same_signs = four();
  same_signs[1].q = same_signs[0].q;
  Traj reference;
  ASSERT_TRUE(reference.generate(same_signs).ok());
  for (double t = -0.5; t <= 6.5; t += 0.05) {
    const Sample<double> a = tr.sample(t);
    const Sample<double> b = reference.sample(t);
    EXPECT_LT(std::min((a.q.coeffs() - b.q.coeffs()).norm(), (a.q.coeffs() + b.q.coeffs()).norm()), 1e-12)
        << "flipping quaternion signs changed the motion at " << t;
  }
}

TEST(TrajectoryDegenerate, PaperFigure5) {
  // XZY Euler angles of the caption, R = Rx(a) Rz(b) Ry(c).
  const double e[5][3] = {{-kPi / 2, 0, kPi},
                          {-kPi / 2, kPi / 10, kPi},
                          {-kPi / 2, -kPi / 10, -kPi},
                          {kPi, -kPi / 10, -kPi},
                          {kPi, 0, kPi}};
  std::vector<Waypoint<double>> w;
  for (int i = 0; i < 5; ++i) {
    const Eigen::Quaterniond q = rot(e[i][0], Eigen::Vector3d::UnitX()) * rot(e[i][1], Eigen::Vector3d::UnitZ()) *
                                 rot(e[i][2], Eigen::Vector3d::UnitY());
    w.push_back(wp(2.0 * i, 0.5, {0.1 * i, 0, 0}, q));
  }
  Traj tr;
  ASSERT_TRUE(tr.generate(w).ok());
  check_all(tr, "paper Fig. 5");
}

TEST(TrajectorySampling, HoldOutsideAndAtNaN) {
  Traj tr;
  ASSERT_TRUE(tr.generate(four()).ok());
  const Sample<double> before = tr.sample(-3.0);
  EXPECT_EQ(before.region, Region::Hold);
  EXPECT_EQ(before.index, 0);
  EXPECT_EQ(before.q.coeffs(), tr.waypoint(0).q.coeffs());
  const Sample<double> after = tr.sample(kInf);
  EXPECT_EQ(after.region, Region::Hold);
  EXPECT_EQ(after.index, 3);
  EXPECT_EQ(after.x, tr.waypoint(3).x);
  const Sample<double> nan = tr.sample(kNaN);
  EXPECT_EQ(nan.region, Region::Hold);
  EXPECT_EQ(nan.index, 0);
  EXPECT_EQ(tr.sample(0.0).region, Region::Blend);
  EXPECT_EQ(tr.sample(6.0).region, Region::Blend);
  EXPECT_EQ(tr.sample(6.0).index, 3);
}

TEST(TrajectorySampling, RegionsAndIndices) {
  Traj tr;
  ASSERT_TRUE(tr.generate(four()).ok());
  // Blends [0, 0.5], [1.75, 2.25], [3.75, 4.25], [5.5, 6]; linear between.
  const struct {
    double t;
    Region region;
    int index;
  } expected[] = {{0.2, Region::Blend, 0},  {0.5, Region::Linear, 0}, {1.0, Region::Linear, 0},
                  {1.75, Region::Blend, 1}, {2.0, Region::Blend, 1},  {3.0, Region::Linear, 1},
                  {4.1, Region::Blend, 2},  {5.0, Region::Linear, 2}, {5.9, Region::Blend, 3}};
  for (const auto& e : expected) {
    const Sample<double> s = tr.sample(e.t);
    EXPECT_EQ(s.region, e.region) << e.t;
    EXPECT_EQ(s.index, e.index) << e.t;
  }
}

TEST(TrajectorySampling, CursorForwardBackwardAndGarbage) {
  Traj tr;
  ASSERT_TRUE(tr.generate(four()).ok());
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> time(-1.0, 7.0);
  TrajectoryCursor cursor;
  for (int k = 0; k < 2000; ++k) {
    if (k % 100 == 0) cursor.piece = (k % 200 == 0) ? 1000 : -7;
    const double t = time(rng);
    const Sample<double> a = tr.sample(t, cursor);
    const Sample<double> b = tr.sample(t);
    ASSERT_EQ(a.q.coeffs(), b.q.coeffs()) << t;
    ASSERT_EQ(a.alpha, b.alpha) << t;
    ASSERT_EQ(a.region, b.region) << t;
    ASSERT_EQ(a.index, b.index) << t;
  }
  cursor = {};
  for (double t = 0.0; t <= 6.0; t += 0.001) {
    const Sample<double> a = tr.sample(t, cursor);
    ASSERT_EQ(a.omega, tr.sample(t).omega) << t;
  }
}

TEST(TrajectorySampling, EvaluationLevelsAgreeWithFullSample) {
  Traj tr;
  ASSERT_TRUE(tr.generate(four()).ok());
  TrajectoryCursor c1;
  TrajectoryCursor c2;
  TrajectoryCursor c3;
  for (double t = -0.5; t <= 6.5; t += 0.01) {
    const Sample<double> full = tr.sample(t);
    const Sample<double> pose = tr.evaluate<Eval::Pose>(t, c1);
    const Sample<double> vel = tr.evaluate<Eval::Velocity>(t, c2);
    const Sample<double> acc = tr.evaluate<Eval::Acceleration>(t, c3);
    EXPECT_EQ(pose.q.coeffs(), full.q.coeffs()) << t;
    EXPECT_EQ(pose.x, full.x) << t;
    EXPECT_EQ(vel.q.coeffs(), full.q.coeffs()) << t;
    EXPECT_EQ(vel.omega, full.omega) << t;
    EXPECT_EQ(vel.v, full.v) << t;
    EXPECT_EQ(acc.alpha, full.alpha) << t;
    EXPECT_EQ(acc.a, full.a) << t;
    if (full.region != Region::Hold) {
      EXPECT_EQ(pose.omega.norm() + pose.v.norm() + vel.alpha.norm() + vel.a.norm(), 0.0) << t;
    }
  }
}

TEST(TrajectoryFloat, MatchesDouble) {
  Trajectory<kDefaultTrajectoryCapacity, float> tf;
  std::vector<Waypoint<float>> wf;
  std::vector<Waypoint<double>> wd;
  for (const Waypoint<double>& w : four()) {
    Waypoint<float> f;
    f.t = float(w.t);
    f.tb = float(w.tb);
    f.x = w.x.cast<float>();
    f.q = w.q.cast<float>();
    wf.push_back(f);
    wd.push_back(wp(double(f.t), double(f.tb), f.x.cast<double>(), f.q.cast<double>()));
  }
  Traj td;
  ASSERT_TRUE(tf.generate(wf).ok());
  ASSERT_TRUE(td.generate(wd).ok());
  // Float tolerances: orientation 1e-6, omega 1e-5 rad/s, alpha 1e-4 rad/s^2 (blends 0.5 s).
  for (double t = -0.25; t <= 6.25; t += 0.0625) {
    const Sample<float> f = tf.sample(float(t));
    const Sample<double> d = td.sample(t);
    EXPECT_LT((f.q.coeffs().cast<double>() - d.q.coeffs()).norm(), 1e-6) << t;
    EXPECT_LT((f.omega.cast<double>() - d.omega).norm(), 1e-5) << t;
    EXPECT_LT((f.alpha.cast<double>() - d.alpha).norm(), 1e-4) << t;
    EXPECT_LT((f.x.cast<double>() - d.x).norm(), 1e-6) << t;
    EXPECT_EQ(f.region, d.region) << t;
  }
}

}  // namespace
}  // namespace spb::test
