// Kinematic arm: integration of commanded velocities (exact for piecewise-constant commands),
// the first-order lag against its closed-form step response, seeded noise statistics and
// reproducibility, the drive state rules and the non-finite guard, without heap.

#include "spb/port/sim/kinematic_arm.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "alloc_counter.hpp"

namespace {

using spb::port::sim::KinematicArm;
using spb::port::sim::KinematicArmConfig;
using Vector7 = KinematicArm::Vector;
using spb::hal::Nanoseconds;

TEST(KinematicArm, IntegratesPiecewiseConstantCommandsExactly) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Vector7 start;
  for (int i = 0; i < 7; ++i) start(i) = u(rng);
  KinematicArm arm(start);
  ASSERT_TRUE(arm.enable().ok());
  ASSERT_TRUE(arm.update(Nanoseconds(0)).ok());
  Vector7 expected = start;
  long long now = 0;
  spb::test::AllocationCounter allocations;
  for (int k = 0; k < 500; ++k) {
    Vector7 v;
    for (int i = 0; i < 7; ++i) v(i) = u(rng);
    const long long dt = 500'000 + (k % 5) * 250'000;  // 0.5 .. 1.5 ms, uneven on purpose
    ASSERT_TRUE(arm.command_velocity(v).ok());
    now += dt;
    ASSERT_TRUE(arm.update(Nanoseconds(now)).ok());
    expected += v * (static_cast<double>(dt) * 1e-9);
    const auto m = arm.read();
    ASSERT_TRUE(m.valid);
    EXPECT_EQ(m.stamp, Nanoseconds(now));
    EXPECT_LT((m.position - expected).norm(), 1e-12);
    EXPECT_EQ(m.velocity, v);
  }
  EXPECT_EQ(allocations.count(), 0u);
}

TEST(KinematicArm, VelocityLagFollowsTheFirstOrderStepResponse) {
  KinematicArmConfig cfg;
  cfg.velocity_lag = 0.05;
  KinematicArm arm(Vector7::Zero(), cfg);
  ASSERT_TRUE(arm.enable().ok());
  ASSERT_TRUE(arm.update(Nanoseconds(0)).ok());
  Vector7 target;
  target << 1, -2, 0.5, 0, 0.3, -0.1, 2;
  ASSERT_TRUE(arm.command_velocity(target).ok());
  for (int k = 1; k <= 300; ++k) {
    ASSERT_TRUE(arm.update(Nanoseconds(k * 1'000'000LL)).ok());
    const double t = k * 1e-3;
    const double decay = std::exp(-t / cfg.velocity_lag);
    EXPECT_LT((arm.read().velocity - target * (1 - decay)).norm(), 1e-12);
    EXPECT_LT((arm.read().position - target * (t - cfg.velocity_lag * (1 - decay))).norm(), 1e-12);
  }
}

TEST(KinematicArm, NoiseIsSeededAndHasTheConfiguredSpread) {
  KinematicArmConfig cfg;
  cfg.position_noise = 1e-3;
  cfg.velocity_noise = 2e-3;
  cfg.seed = 42;
  KinematicArm a(Vector7::Zero(), cfg);
  KinematicArm b(Vector7::Zero(), cfg);
  cfg.seed = 43;
  KinematicArm c(Vector7::Zero(), cfg);
  double sum = 0.0;
  double sum2 = 0.0;
  double vsum2 = 0.0;
  bool differs = false;
  const int n = 4000;
  for (int k = 0; k < n; ++k) {
    ASSERT_TRUE(a.update(Nanoseconds(k * 1'000'000LL)).ok());
    ASSERT_TRUE(b.update(Nanoseconds(k * 1'000'000LL)).ok());
    ASSERT_TRUE(c.update(Nanoseconds(k * 1'000'000LL)).ok());
    EXPECT_EQ(a.read().position, b.read().position);
    differs = differs || a.read().position != c.read().position;
    EXPECT_EQ(a.true_position(), Vector7::Zero());
    sum += a.read().position.sum();
    sum2 += a.read().position.squaredNorm();
    vsum2 += a.read().velocity.squaredNorm();
  }
  EXPECT_TRUE(differs);
  const double count = 7.0 * n;
  EXPECT_NEAR(sum / count, 0.0, 4.0 * 1e-3 / std::sqrt(count));
  EXPECT_NEAR(std::sqrt(sum2 / count), 1e-3, 0.03e-3);
  EXPECT_NEAR(std::sqrt(vsum2 / count), 2e-3, 0.06e-3);
}

TEST(KinematicArm, StateRulesAndGuards) {
  KinematicArm arm(Vector7::Constant(0.1));
  EXPECT_FALSE(arm.read().valid);
  EXPECT_EQ(arm.status().state, spb::hal::DriveState::Disabled);
  EXPECT_EQ(arm.command_velocity(Vector7::Ones()).error(), spb::Error::InvalidArgument);
  ASSERT_TRUE(arm.enable().ok());
  EXPECT_EQ(arm.status().state, spb::hal::DriveState::Enabled);
  Vector7 bad = Vector7::Ones();
  bad(2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(arm.command_velocity(bad).error(), spb::Error::NonFinite);
  ASSERT_TRUE(arm.update(Nanoseconds(0)).ok());
  ASSERT_TRUE(arm.command_velocity(Vector7::Ones()).ok());
  ASSERT_TRUE(arm.update(Nanoseconds(1'000'000)).ok());
  EXPECT_LT((arm.read().position - Vector7::Constant(0.101)).norm(), 1e-15);
  EXPECT_EQ(arm.update(Nanoseconds(500'000)).error(), spb::Error::InvalidArgument);
  arm.disable();
  ASSERT_TRUE(arm.update(Nanoseconds(2'000'000)).ok());
  EXPECT_LT((arm.read().position - Vector7::Constant(0.101)).norm(), 1e-15);
  EXPECT_EQ(arm.read().velocity, Vector7::Zero());
  ASSERT_TRUE(arm.reset(Vector7::Zero()).ok());
  EXPECT_FALSE(arm.read().valid);
  EXPECT_EQ(arm.reset(bad).error(), spb::Error::NonFinite);
  KinematicArmConfig cfg;
  cfg.velocity_lag = -1.0;
  EXPECT_EQ(arm.configure(cfg).error(), spb::Error::InvalidArgument);
  cfg.velocity_lag = std::numeric_limits<double>::infinity();
  EXPECT_EQ(arm.configure(cfg).error(), spb::Error::NonFinite);
}

}  // namespace
