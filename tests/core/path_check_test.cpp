// PathCheck: the joint velocity and acceleration a path asks for are recovered exactly from a
// workspace motion made from known joint rates (in J's row space, where J+ J is the identity),
// the first problem names the joint, its time and waypoint, margins and the singular value are
// tracked, the speed factor needed follows from the needs, bad input gets its error, and an
// observation allocates nothing.

#include "spb/path_check.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "alloc_counter.hpp"
#include "spb/lwa4d.hpp"

namespace {

using Vector7 = Eigen::Matrix<double, 7, 1>;
using Check = spb::PathCheck<7, double>;

struct Motion {
  Vector7 phi;
  Vector7 velocity;      // joint rates (rad/s), in J's row space
  Vector7 acceleration;  // joint accelerations (rad/s^2), in J's row space
  Eigen::Matrix<double, 7, 6> j_plus;
  spb::Sample<double> path;
};

// The workspace path sample that joint motion (phi, velocity, acceleration) produces: v = J dphi,
// a = J ddphi + J' dphi (J' by a fine central difference).
Motion motion(const Vector7& phi, const Eigen::Matrix<double, 6, 1>& y, const Eigen::Matrix<double, 6, 1>& z) {
  const auto chain = spb::lwa4d_chain<double>();
  Motion m;
  m.phi = phi;
  const Eigen::Matrix<double, 6, 7> j = chain.jacobian(phi);
  m.velocity = j.transpose() * y;
  m.acceleration = j.transpose() * z;
  m.j_plus = j.transpose() * (j * j.transpose()).inverse();
  const double h = 1e-6;
  const Eigen::Matrix<double, 6, 7> dj =
      (chain.jacobian(phi + h * m.velocity) - chain.jacobian(phi - h * m.velocity)) / (2 * h);
  const Eigen::Matrix<double, 6, 1> twist = j * m.velocity;
  const Eigen::Matrix<double, 6, 1> accel = j * m.acceleration + dj * m.velocity;
  m.path = spb::detail::rest_sample<double>(chain.forward_kinematics(phi).x, chain.forward_kinematics(phi).q,
                                            spb::Region::Linear, 2);
  m.path.v = twist.head<3>();
  m.path.omega = twist.tail<3>();
  m.path.a = accel.head<3>();
  m.path.alpha = accel.tail<3>();
  return m;
}

spb::PathObservation<7, double> observation(const Motion& m, double tau) {
  spb::PathObservation<7, double> o;
  o.tau = tau;
  o.path = m.path;
  o.phi = m.phi;
  o.pseudo_inverse = &m.j_plus;
  o.min_singular_value = 0.2;
  o.velocity = m.velocity;
  o.acceleration = m.acceleration;
  return o;
}

TEST(PathCheck, RecoversTheJointVelocityAndAccelerationThePathAsksFor) {
  const auto chain = spb::lwa4d_chain<double>();
  Check check(chain);
  ASSERT_TRUE(check.reset(spb::lwa4d_limits<double>()).ok());
  Eigen::Matrix<double, 6, 1> y, z;
  y << 0.05, -0.1, 0.08, 0.1, 0.05, -0.07;
  z << 0.3, 0.2, -0.4, 0.5, -0.2, 0.1;
  const Motion m = motion(spb::lwa4d_nominal<double>(), y, z);
  ASSERT_TRUE(check.observe(observation(m, 1.5)).ok());
  for (int i = 0; i < 7; ++i) {
    EXPECT_NEAR(check.need_velocity(i).value, std::abs(m.velocity(i)), 1e-12) << i;
    EXPECT_NEAR(check.need_acceleration(i).value, std::abs(m.acceleration(i)), 1e-5) << i;
    EXPECT_EQ(check.need_velocity(i).tau, 1.5);
    EXPECT_EQ(check.need_velocity(i).index, 2);
    EXPECT_NEAR(check.command_velocity(i).value, std::abs(m.velocity(i)), 1e-15);
    EXPECT_NEAR(check.last_velocity_need()(i), m.velocity(i), 1e-12) << i;
    EXPECT_NEAR(check.last_acceleration_need()(i), m.acceleration(i), 1e-5) << i;
  }
  ASSERT_LT(check.need().value, 1.0) << "the example must be within the limits";
  EXPECT_EQ(check.first_problem().problem, spb::PathProblem::None);
  EXPECT_EQ(check.speed_factor_needed(), 1.0);
  EXPECT_EQ(check.min_singular_value().value, 0.2);
  const auto limits = spb::lwa4d_limits<double>();
  EXPECT_NEAR(check.margin(3).value, limits.upper(3) - spb::lwa4d_nominal<double>()(3), 1e-15);
}

TEST(PathCheck, TheFirstProblemNamesTheJointTimeAndWaypointAndTheSpeedFactorFollows) {
  const auto chain = spb::lwa4d_chain<double>();
  Check check(chain);
  ASSERT_TRUE(check.reset(spb::lwa4d_limits<double>()).ok());
  Eigen::Matrix<double, 6, 1> y = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 1> z = Eigen::Matrix<double, 6, 1>::Zero();
  y(5) = 0.05;
  Motion slow = motion(spb::lwa4d_nominal<double>(), y, z);
  ASSERT_TRUE(check.observe(observation(slow, 0.0)).ok());
  EXPECT_EQ(check.first_problem().problem, spb::PathProblem::None);
  // Ten times faster: some joint passes its velocity limit.
  Motion fast = motion(spb::lwa4d_nominal<double>(), 10 * y, z);
  fast.path.index = 3;
  fast.path.region = spb::Region::Blend;
  ASSERT_TRUE(check.observe(observation(fast, 0.25)).ok());
  const auto limits = spb::lwa4d_limits<double>();
  int worst = 0;
  double share = 0;
  for (int i = 0; i < 7; ++i) {
    if (std::abs(fast.velocity(i)) / limits.velocity(i) > share) {
      share = std::abs(fast.velocity(i)) / limits.velocity(i);
      worst = i;
    }
  }
  ASSERT_GT(share, 1.0);
  const auto& p = check.first_problem();
  EXPECT_EQ(p.problem, spb::PathProblem::Velocity);
  EXPECT_GT(std::abs(fast.velocity(p.joint)), limits.velocity(p.joint));
  EXPECT_EQ(p.tau, 0.25);
  EXPECT_EQ(p.index, 3);
  EXPECT_EQ(p.region, spb::Region::Blend);
  EXPECT_NEAR(check.speed_factor_needed(), 1.0 / share, 1e-9) << "joint " << worst;
  // A later problem does not replace the first.
  Motion edge = slow;
  edge.phi(1) = limits.upper(1);
  ASSERT_TRUE(check.observe(observation(edge, 0.5)).ok());
  EXPECT_EQ(check.first_problem().tau, 0.25);
  EXPECT_EQ(check.margin(1).value, 0.0);
  EXPECT_EQ(check.margin(1).tau, 0.5);
}

TEST(PathCheck, PositionLimitAndSingularityAreProblems) {
  const auto chain = spb::lwa4d_chain<double>();
  Check check(chain);
  spb::PathCheckConfig<double> config;
  config.min_singular_value = 0.3;
  ASSERT_TRUE(check.reset(spb::lwa4d_limits<double>(), config).ok());
  const Motion m = motion(spb::lwa4d_nominal<double>(), Eigen::Matrix<double, 6, 1>::Zero(),
                          Eigen::Matrix<double, 6, 1>::Zero());
  ASSERT_TRUE(check.observe(observation(m, 2.0)).ok());
  EXPECT_EQ(check.first_problem().problem, spb::PathProblem::Singular);
  EXPECT_EQ(check.first_problem().value, 0.2);
  ASSERT_TRUE(check.reset(spb::lwa4d_limits<double>()).ok());
  Motion edge = m;
  edge.phi(6) = spb::lwa4d_limits<double>().lower(6) - 0.01;
  ASSERT_TRUE(check.observe(observation(edge, 3.0)).ok());
  EXPECT_EQ(check.first_problem().problem, spb::PathProblem::PositionLimit);
  EXPECT_EQ(check.first_problem().joint, 6);
  EXPECT_NEAR(check.margin(6).value, -0.01, 1e-12);
}

TEST(PathCheck, BadInputGetsItsErrorAndLeavesTheCheckUnchanged) {
  const auto chain = spb::lwa4d_chain<double>();
  Check check(chain);
  auto limits = spb::lwa4d_limits<double>();
  limits.velocity(2) = 0.0;
  EXPECT_EQ(check.reset(limits), spb::Status(spb::Error::InfeasibleLimits, 2));
  spb::PathCheckConfig<double> config;
  config.jacobian_step = 0.0;
  EXPECT_EQ(check.reset(spb::lwa4d_limits<double>(), config), spb::Status(spb::Error::InvalidArgument));
  config.jacobian_step = std::nan("");
  EXPECT_EQ(check.reset(spb::lwa4d_limits<double>(), config), spb::Status(spb::Error::NonFinite));
  ASSERT_TRUE(check.reset(spb::lwa4d_limits<double>()).ok());
  const Motion m = motion(spb::lwa4d_nominal<double>(), Eigen::Matrix<double, 6, 1>::Ones() * 0.01,
                          Eigen::Matrix<double, 6, 1>::Zero());
  auto o = observation(m, 0.0);
  o.pseudo_inverse = nullptr;
  EXPECT_EQ(check.observe(o), spb::Status(spb::Error::InvalidArgument));
  o = observation(m, 0.0);
  o.phi(4) = std::nan("");
  EXPECT_EQ(check.observe(o), spb::Status(spb::Error::NonFinite));
  o = observation(m, 0.0);
  o.path.v(0) = INFINITY;
  EXPECT_EQ(check.observe(o), spb::Status(spb::Error::NonFinite));
  EXPECT_EQ(check.observations(), 0);
  EXPECT_EQ(check.first_problem().problem, spb::PathProblem::None);
}

TEST(PathCheck, AnObservationAllocatesNothing) {
  const auto chain = spb::lwa4d_chain<double>();
  static Check check(chain);
  ASSERT_TRUE(check.reset(spb::lwa4d_limits<double>()).ok());
  const Motion m = motion(spb::lwa4d_nominal<double>(), Eigen::Matrix<double, 6, 1>::Ones() * 0.01,
                          Eigen::Matrix<double, 6, 1>::Ones() * 0.1);
  const auto o = observation(m, 0.0);
  spb::test::AllocationCounter allocations;
  Eigen::internal::set_is_malloc_allowed(false);
  bool ok = true;
  for (int k = 0; k < 1000; ++k) ok = ok && check.observe(o).ok();
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(allocations.count(), 0u);
  EXPECT_TRUE(ok);
}

TEST(PathCheck, FloatCompilesAndAgrees) {
  const auto chain = spb::lwa4d_chain<float>();
  spb::PathCheck<7, float> check(chain);
  ASSERT_TRUE(check.reset(spb::lwa4d_limits<float>()).ok());
  EXPECT_EQ(check.speed_factor_needed(), 1.0f);
}

}  // namespace
