// Synchronised jerk-limited joint move of the LWA4D, double and float: from seeded random
// configurations and from next to the position limits, every sample (1 ms) within the
// velocity, acceleration and jerk bounds (jerk and velocity also by finite differences), every
// joint monotone and moving until the common end, the exact target at the end, the slowest
// joint on one of its bounds and the duration equal to the closed-form minimum time, and every
// bad input refused with its error and joint.

#include "spb/joint_move.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "spb/lwa4d.hpp"

namespace {

template <class Scalar>
using Vector7 = Eigen::Matrix<Scalar, 7, 1>;

template <class Scalar>
struct Bounds {
  spb::JointLimits<7, Scalar> limits = spb::lwa4d_limits<Scalar>();
  Vector7<Scalar> acceleration = spb::lwa4d_move_acceleration_limits<Scalar>();
  Vector7<Scalar> jerk = spb::lwa4d_move_jerk_limits<Scalar>();
};

// Samples the whole move every dt and checks bounds, monotony, synchronisation and the end;
// returns the largest share of a bound the slowest joint uses (velocity or acceleration).
template <class Scalar>
double check_move(const spb::JointMove<7, Scalar>& move, const Bounds<Scalar>& b, double rel) {
  const double dt = 1e-3;
  const double end = static_cast<double>(move.duration());
  const Vector7<Scalar> start = move.start();
  const Vector7<Scalar> target = move.target();
  auto at = [&](double t) { return move.sample(static_cast<Scalar>(t)); };
  auto previous = at(0.0);
  EXPECT_EQ(previous.position, start);
  EXPECT_TRUE(previous.velocity.isZero(0) && previous.acceleration.isZero(0));
  double slowest_share = 0.0;
  const int slow = move.slowest_joint();
  const int steps = static_cast<int>(std::ceil(end / dt));
  for (int k = 1; k <= steps; ++k) {
    const double t = std::min(end, k * dt);
    const double h = t - (k - 1) * dt;
    const auto s = at(t);
    for (int i = 0; i < 7; ++i) {
      const double v = static_cast<double>(s.velocity(i));
      const double a = static_cast<double>(s.acceleration(i));
      const double vmax = static_cast<double>(b.limits.velocity(i));
      const double amax = static_cast<double>(b.acceleration(i));
      const double jmax = static_cast<double>(b.jerk(i));
      EXPECT_LE(std::abs(v), vmax * (1 + rel)) << "joint " << i << " t " << t;
      EXPECT_LE(std::abs(a), amax * (1 + rel)) << "joint " << i << " t " << t;
      if (h > 1e-6) {
        const double fd_v = static_cast<double>(s.position(i) - previous.position(i)) / h;
        const double fd_j = (a - static_cast<double>(previous.acceleration(i))) / h;
        // Rounding of the sample times and values in Scalar, divided by the step.
        const double eps = 8 * std::numeric_limits<Scalar>::epsilon();
        const double round_t = 2 * eps * (1 + t) / h;
        const double round_x = eps * (1 + std::abs(static_cast<double>(s.position(i))));
        EXPECT_LE(std::abs(fd_v), vmax * (1 + rel + round_t) + round_x / h) << "joint " << i << " t " << t;
        EXPECT_LE(std::abs(fd_j), jmax * (1 + rel + round_t) + eps * amax / h) << "joint " << i << " t " << t;
      }
      const double dir = static_cast<double>(target(i) - start(i));
      EXPECT_GE(v * dir, 0.0) << "monotone, joint " << i;
      const double lo = static_cast<double>(std::min(start(i), target(i)));
      const double hi = static_cast<double>(std::max(start(i), target(i)));
      EXPECT_GE(static_cast<double>(s.position(i)), lo - rel * (1 + std::abs(lo)));
      EXPECT_LE(static_cast<double>(s.position(i)), hi + rel * (1 + std::abs(hi)));
      if (i == slow) slowest_share = std::max({slowest_share, std::abs(v) / vmax, std::abs(a) / amax});
    }
    previous = s;
  }
  // Synchronised: every moving joint still moves just before the end, and arrives exactly.
  const auto late = at(end * 0.999);
  for (int i = 0; i < 7; ++i) {
    if (std::abs(static_cast<double>(target(i) - start(i))) > 1e-4) {
      EXPECT_GT(std::abs(static_cast<double>(late.velocity(i))), 0.0) << "joint " << i << " stopped early";
    }
  }
  const auto last = at(end);
  EXPECT_EQ(last.position, target);
  EXPECT_TRUE(last.velocity.isZero(0) && last.acceleration.isZero(0));
  const auto just_before = at(end * (1 - 1e-7));
  EXPECT_LT((just_before.position - target).template cast<double>().norm(), 1e3 * rel);
  return slowest_share;
}

template <class Scalar>
Vector7<Scalar> random_inside(std::mt19937_64& rng, const spb::JointLimits<7, Scalar>& l) {
  Vector7<Scalar> phi;
  for (int i = 0; i < 7; ++i) {
    std::uniform_real_distribution<double> d(static_cast<double>(l.lower(i)), static_cast<double>(l.upper(i)));
    phi(i) = static_cast<Scalar>(d(rng));
  }
  return phi;
}

template <class Scalar>
void random_moves_keep_every_bound(double rel) {
  const Bounds<Scalar> b;
  std::mt19937_64 rng(1516);
  for (int n = 0; n < 12; ++n) {
    const Vector7<Scalar> start = random_inside(rng, b.limits);
    Vector7<Scalar> target = random_inside(rng, b.limits);
    if (n % 3 == 1) target = start + (target - start) * Scalar(0.01);  // short: no bound but jerk reached
    spb::JointMove<7, Scalar> move;
    ASSERT_TRUE(move.plan(start, target, b.limits, b.acceleration, b.jerk).ok());
    ASSERT_GE(move.slowest_joint(), 0);
    const double share = check_move(move, b, rel);
    if (n % 3 != 1) {
      EXPECT_GT(share, 1 - 1e-3) << "the slowest joint reaches its velocity bound";
    }
  }
}

TEST(JointMove, RandomMovesKeepEveryBoundDouble) { random_moves_keep_every_bound<double>(1e-9); }
TEST(JointMove, RandomMovesKeepEveryBoundFloat) { random_moves_keep_every_bound<float>(2e-4); }

TEST(JointMove, NearThePositionLimitsTheMoveStaysInside) {
  const Bounds<double> b;
  Vector7<double> start = b.limits.lower + Vector7<double>::Constant(1e-3);
  Vector7<double> target = b.limits.upper - Vector7<double>::Constant(1e-3);
  target(3) = b.limits.upper(3);  // exactly on a limit is allowed
  start(6) = b.limits.lower(6) - 0.01;  // a start just outside: moves back inside
  spb::JointMove<7, double> move;
  ASSERT_TRUE(move.plan(start, target, b.limits, b.acceleration, b.jerk).ok());
  EXPECT_GT(check_move(move, b, 1e-9), 1 - 1e-9);
  for (double t = 0; t <= move.duration(); t += 1e-3) {
    const auto s = move.sample(t);
    for (int i = 0; i < 6; ++i) {
      EXPECT_GE(s.position(i), b.limits.lower(i));
      EXPECT_LE(s.position(i), b.limits.upper(i));
    }
  }
  // Small moves next to a limit: no overshoot past it.
  Vector7<double> near = b.limits.upper - Vector7<double>::Constant(0.02);
  ASSERT_TRUE(move.plan(near, b.limits.upper, b.limits, b.acceleration, b.jerk).ok());
  check_move(move, b, 1e-9);
  for (double t = 0; t <= move.duration(); t += 1e-4) {
    EXPECT_TRUE((move.sample(t).position.array() <= b.limits.upper.array()).all());
  }
}

TEST(JointMove, TheDurationIsTheClosedFormMinimumTimeOfTheSlowestJoint) {
  const Bounds<double> b;
  const Vector7<double> start = Vector7<double>::Zero();
  // Joint 2 alone, a long move: the velocity bound is reached; with V J >= A^2 (the LWA4D's
  // defaults) the acceleration bound too, T = D/V + V/A + A/J, else T = D/V + 2 sqrt(V/J).
  Vector7<double> target = Vector7<double>::Zero();
  target(2) = 2.0;
  spb::JointMove<7, double> move;
  ASSERT_TRUE(move.plan(start, target, b.limits, b.acceleration, b.jerk).ok());
  const double v = b.limits.velocity(2);
  const double j = b.jerk(2);
  const double a2 = b.acceleration(2);
  const double expected = v * j >= a2 * a2 ? 2.0 / v + v / a2 + a2 / j : 2.0 / v + 2.0 * std::sqrt(v / j);
  EXPECT_NEAR(move.duration(), expected, 1e-12);
  // The other regime, with a low jerk bound: V J < A^2, T = D/V + 2 sqrt(V/J).
  Bounds<double> soft = b;
  soft.jerk(2) = 0.5 * a2 * a2 / v;
  ASSERT_TRUE(move.plan(start, target, soft.limits, soft.acceleration, soft.jerk).ok());
  EXPECT_NEAR(move.duration(), 2.0 / v + 2.0 * std::sqrt(v / soft.jerk(2)), 1e-12);
  ASSERT_TRUE(move.plan(start, target, b.limits, b.acceleration, b.jerk).ok());
  EXPECT_EQ(move.slowest_joint(), 2);
  // With a high velocity bound the acceleration bound is reached: T = D/V + V/A + A/J.
  Bounds<double> fast = b;
  fast.limits.velocity(2) = 2.0;
  const double a = fast.acceleration(2);
  target(2) = 3.0;
  ASSERT_TRUE(move.plan(start, target, fast.limits, fast.acceleration, fast.jerk).ok());
  EXPECT_NEAR(move.duration(), 3.0 / 2.0 + 2.0 / a + a / j, 1e-12);
  EXPECT_GT(check_move(move, fast, 1e-9), 1 - 1e-9);
  // Velocity not reached, acceleration reached: T = 2 Ta with Ta = Tj/2 + sqrt(Tj^2/4 + D/A).
  target(2) = 0.5;
  ASSERT_TRUE(move.plan(start, target, fast.limits, fast.acceleration, fast.jerk).ok());
  const double tj = a / j;
  EXPECT_NEAR(move.duration(), 2.0 * (tj / 2 + std::sqrt(tj * tj / 4 + 0.5 / a)), 1e-12);
  // Neither reached: T = 4 (D / 2J)^(1/3), and the jerk bound is used.
  target(2) = 0.01;
  ASSERT_TRUE(move.plan(start, target, b.limits, b.acceleration, b.jerk).ok());
  EXPECT_NEAR(move.duration(), 4.0 * std::cbrt(0.01 / (2.0 * j)), 1e-12);
  const auto s = move.sample(move.duration() / 8);  // end of the first jerk phase
  EXPECT_NEAR(s.acceleration(2), j * move.duration() / 8, 1e-9);
}

TEST(JointMove, TheOtherJointsAreStretchedToTheSameDuration) {
  const Bounds<double> b;
  Vector7<double> start = spb::lwa4d_nominal<double>();
  Vector7<double> target = start;
  target(0) += 1.5;  // slowest
  target(5) -= 0.3;  // fast wrist, short move
  spb::JointMove<7, double> move;
  ASSERT_TRUE(move.plan(start, target, b.limits, b.acceleration, b.jerk).ok());
  EXPECT_EQ(move.slowest_joint(), 0);
  check_move(move, b, 1e-9);
  // Stretched in time: joint 5 follows its own minimum-time profile slowed by k = T / T_5.
  Vector7<double> alone = start;
  alone(5) = target(5);
  spb::JointMove<7, double> own;
  ASSERT_TRUE(own.plan(start, alone, b.limits, b.acceleration, b.jerk).ok());
  EXPECT_EQ(own.slowest_joint(), 5);
  const double k = move.duration() / own.duration();
  EXPECT_GT(k, 2.0);
  for (double t = 0.0; t < move.duration(); t += 0.01) {
    const auto s = move.sample(t);
    const auto o = own.sample(t / k);
    EXPECT_NEAR(s.position(5), o.position(5), 1e-12);
    EXPECT_NEAR(s.velocity(5), o.velocity(5) / k, 1e-12);
    EXPECT_NEAR(s.acceleration(5), o.acceleration(5) / (k * k), 1e-12);
  }
}

TEST(JointMove, ANullMoveLastsNothing) {
  const Bounds<float> b;
  const Vector7<float> phi = spb::lwa4d_nominal<float>();
  spb::JointMove<7, float> move;
  ASSERT_TRUE(move.plan(phi, phi, b.limits, b.acceleration, b.jerk).ok());
  EXPECT_EQ(move.duration(), 0.0F);
  EXPECT_EQ(move.slowest_joint(), -1);
  EXPECT_EQ(move.sample(0.5F).position, phi);
  EXPECT_EQ(move.sample(std::numeric_limits<float>::quiet_NaN()).position, phi);
}

TEST(JointMove, BadInputIsRefusedWithItsErrorAndJoint) {
  const Bounds<double> b;
  const Vector7<double> start = spb::lwa4d_nominal<double>();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  spb::JointMove<7, double> move;
  auto plan = [&](const Vector7<double>& s, const Vector7<double>& t, const Bounds<double>& bb) {
    return move.plan(s, t, bb.limits, bb.acceleration, bb.jerk);
  };
  Vector7<double> target = start;
  target(4) = b.limits.upper(4) + 1e-6;
  EXPECT_EQ(plan(start, target, b), spb::Status(spb::Error::JointLimit, 4));
  target(4) = start(4);
  target(1) = b.limits.lower(1) - 0.5;
  EXPECT_EQ(plan(start, target, b), spb::Status(spb::Error::JointLimit, 1));
  EXPECT_EQ(move.duration(), 0.0);
  target = start;
  target(3) = nan;
  EXPECT_EQ(plan(start, target, b), spb::Status(spb::Error::NonFinite, 3));
  Vector7<double> s = start;
  s(6) = inf;
  EXPECT_EQ(plan(s, start, b), spb::Status(spb::Error::NonFinite, 6));
  Bounds<double> bad = b;
  bad.jerk(2) = 0.0;
  EXPECT_EQ(plan(start, start, bad), spb::Status(spb::Error::InfeasibleLimits, 2));
  bad = b;
  bad.acceleration(5) = -1.0;
  EXPECT_EQ(plan(start, start, bad), spb::Status(spb::Error::InfeasibleLimits, 5));
  bad = b;
  bad.limits.velocity(0) = nan;
  EXPECT_EQ(plan(start, start, bad), spb::Status(spb::Error::NonFinite, 0));
  bad = b;
  bad.limits.lower(6) = bad.limits.upper(6);
  EXPECT_EQ(plan(start, start, bad), spb::Status(spb::Error::InfeasibleLimits, 6));
}

}  // namespace
