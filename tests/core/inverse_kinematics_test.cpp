// Position inverse kinematics: seeded random reachable targets converge in double and float
// with the joint limits kept, the redundancy moves toward the nominal configuration, the
// controller-equivalent parameters reproduce the workspace controller's iterates, unreachable
// targets report their residual, and every bad input gets its specific error.

#include "spb/inverse_kinematics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "spb/lwa4d.hpp"
#include "spb/quaternion.hpp"
#include "spb/workspace_controller.hpp"

namespace {

template <class Scalar>
using Vector7 = Eigen::Matrix<Scalar, 7, 1>;

template <class Scalar>
Vector7<Scalar> random_configuration(std::mt19937_64& rng, double spread) {
  std::uniform_real_distribution<double> d(-spread, spread);
  Vector7<Scalar> phi = spb::lwa4d_nominal<Scalar>();
  for (int i = 0; i < 7; ++i) phi(i) += static_cast<Scalar>(d(rng));
  return phi;
}

template <class Scalar>
void random_targets_converge(Scalar tolerance) {
  const auto chain = spb::lwa4d_chain<Scalar>();
  const auto limits = spb::lwa4d_limits<Scalar>();
  const Vector7<Scalar> nominal = spb::lwa4d_nominal<Scalar>();
  std::mt19937_64 rng(15);
  int converged = 0;
  constexpr int kTargets = 100;
  for (int n = 0; n < kTargets; ++n) {
    const Vector7<Scalar> truth = random_configuration<Scalar>(rng, 0.8).cwiseMax(limits.lower).cwiseMin(limits.upper);
    const spb::Pose<Scalar> target = chain.forward_kinematics(truth);
    spb::InverseKinematicsSolution<7, Scalar> out;
    ASSERT_TRUE(spb::inverse_kinematics(chain, target, nominal, nominal, limits, {}, out).ok());
    EXPECT_TRUE((out.phi.array() >= limits.lower.array()).all() && (out.phi.array() <= limits.upper.array()).all());
    if (!out.converged) continue;
    ++converged;
    const spb::Pose<Scalar> reached = chain.forward_kinematics(out.phi);
    EXPECT_LE((reached.x - target.x).norm(), tolerance);
    EXPECT_LE(spb::rotation_vector<Scalar>(reached.q * target.q.conjugate()).norm(), tolerance);
    EXPECT_LE(out.position_error, tolerance);
    EXPECT_LE(out.orientation_error, tolerance);
    EXPECT_LT(out.iterations, 100);
  }
  EXPECT_GE(converged, kTargets * 95 / 100);
}

TEST(InverseKinematics, RandomReachableTargetsConvergeDouble) { random_targets_converge<double>(1e-10); }
TEST(InverseKinematics, RandomReachableTargetsConvergeFloat) { random_targets_converge<float>(2e-6F); }

TEST(InverseKinematics, TheNullSpaceMovesTowardTheNominalConfigurationWithThePoseKept) {
  const auto chain = spb::lwa4d_chain<double>();
  const auto limits = spb::lwa4d_limits<double>();
  const Vector7<double> nominal = spb::lwa4d_nominal<double>();
  std::mt19937_64 rng(16);
  for (int n = 0; n < 20; ++n) {
    // A seed that already reaches the target: only the null-space term moves it.
    const Vector7<double> seed = random_configuration<double>(rng, 0.4);
    const spb::Pose<double> target = chain.forward_kinematics(seed);
    spb::InverseKinematicsConfig<7, double> config;
    config.tolerance = 0.0;  // never converged: run every iteration
    config.max_iterations = 300;
    spb::InverseKinematicsSolution<7, double> out;
    ASSERT_TRUE(spb::inverse_kinematics(chain, target, seed, nominal, limits, config, out).ok());
    EXPECT_FALSE(out.converged);
    EXPECT_EQ(out.iterations, 300);
    EXPECT_LT(out.position_error, 1e-9);
    EXPECT_LT(out.orientation_error, 1e-9);
    EXPECT_LT((out.phi - nominal).norm(), (seed - nominal).norm());
  }
}

TEST(InverseKinematics, ControllerParametersGiveTheWorkspaceControllersIterates) {
  const auto chain = spb::lwa4d_chain<double>();
  const auto limits = spb::lwa4d_limits<double>();
  const Vector7<double> nominal = spb::lwa4d_nominal<double>();
  const spb::WorkspaceControllerConfig<double> cc;
  spb::WorkspaceController<7, double> controller(chain);
  ASSERT_TRUE(controller.configure(cc, limits, nominal).ok());
  spb::InverseKinematicsConfig<7, double> config;
  config.gain = cc.k_x * cc.period;
  config.nullspace_gain = cc.k_phi * cc.period;
  config.s_min = cc.s_min;
  config.max_step = limits.velocity * cc.period;
  std::mt19937_64 rng(17);
  for (int n = 0; n < 5; ++n) {
    const spb::Pose<double> target = chain.forward_kinematics(random_configuration<double>(rng, 0.6));
    const spb::Sample<double> ref = spb::hold_reference(target);
    Vector7<double> phi = nominal;
    spb::WorkspaceController<7, double>::Command cmd;
    for (int k = 0; k < 700; ++k) {
      ASSERT_TRUE(controller.step(ref, phi, cmd).ok());
      phi += cmd.velocity * cc.period;
    }
    config.max_iterations = 700;
    config.tolerance = 0.0;
    spb::InverseKinematicsSolution<7, double> out;
    ASSERT_TRUE(spb::inverse_kinematics(chain, target, nominal, nominal, limits, config, out).ok());
    EXPECT_LT((out.phi - phi).norm(), 1e-12) << n;
  }
}

TEST(InverseKinematics, JointLimitsHoldAndAnUnreachableTargetReportsItsResidual) {
  const auto chain = spb::lwa4d_chain<double>();
  auto limits = spb::lwa4d_limits<double>();
  const Vector7<double> nominal = spb::lwa4d_nominal<double>();
  spb::Pose<double> far;
  far.x = Eigen::Vector3d(2.0, 0.0, 0.5);  // the arm reaches about 1.1 m from its base
  spb::InverseKinematicsSolution<7, double> out;
  ASSERT_TRUE(spb::inverse_kinematics(chain, far, nominal, nominal, limits, {}, out).ok());
  EXPECT_FALSE(out.converged);
  EXPECT_EQ(out.iterations, 500);
  EXPECT_GT(out.position_error, 0.8);
  EXPECT_NEAR(out.position_error, (chain.forward_kinematics(out.phi).x - far.x).norm(), 1e-12);
  // A pose that needs joint 4 beyond a narrowed limit: the solution stays inside it.
  Vector7<double> bent = nominal;
  bent(3) = 1.8;
  const spb::Pose<double> target = chain.forward_kinematics(bent);
  limits.upper(3) = 1.5;
  ASSERT_TRUE(spb::inverse_kinematics(chain, target, nominal, nominal, limits, {}, out).ok());
  EXPECT_LE(out.phi(3), 1.5);
  EXPECT_FALSE(out.converged);
}

TEST(InverseKinematics, BadInputGetsItsSpecificError) {
  const auto chain = spb::lwa4d_chain<double>();
  const auto limits = spb::lwa4d_limits<double>();
  const Vector7<double> nominal = spb::lwa4d_nominal<double>();
  const spb::Pose<double> target = chain.forward_kinematics(nominal);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  spb::InverseKinematicsSolution<7, double> out;
  auto solve = [&](const spb::Pose<double>& t, const Vector7<double>& seed, const Vector7<double>& nom,
                   const spb::JointLimits<7, double>& l, const spb::InverseKinematicsConfig<7, double>& c) {
    return spb::inverse_kinematics(chain, t, seed, nom, l, c, out);
  };
  spb::Pose<double> bad = target;
  bad.x(1) = nan;
  EXPECT_EQ(solve(bad, nominal, nominal, limits, {}), spb::Status(spb::Error::NonFinite));
  bad = target;
  bad.q.coeffs() *= 1.1;
  EXPECT_EQ(solve(bad, nominal, nominal, limits, {}), spb::Status(spb::Error::NotUnitQuaternion));
  Vector7<double> v = nominal;
  v(2) = nan;
  EXPECT_EQ(solve(target, v, nominal, limits, {}), spb::Status(spb::Error::NonFinite));
  EXPECT_TRUE(std::isnan(out.phi(2))) << "the seed is returned on error";
  EXPECT_EQ(solve(target, nominal, v, limits, {}), spb::Status(spb::Error::NonFinite));
  v = nominal;
  v(5) = limits.upper(5) + 0.01;
  EXPECT_EQ(solve(target, v, nominal, limits, {}), spb::Status(spb::Error::JointLimit, 5));
  auto l = limits;
  l.lower(4) = l.upper(4);
  EXPECT_EQ(solve(target, nominal, nominal, l, {}), spb::Status(spb::Error::InfeasibleLimits, 4));
  l = limits;
  l.upper(0) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(solve(target, nominal, nominal, l, {}), spb::Status(spb::Error::NonFinite));
  auto expect_invalid = [&](auto edit) {
    spb::InverseKinematicsConfig<7, double> c;
    edit(c);
    EXPECT_EQ(solve(target, nominal, nominal, limits, c), spb::Status(spb::Error::InvalidArgument));
  };
  expect_invalid([](auto& c) { c.gain = 0.0; });
  expect_invalid([](auto& c) { c.gain = 1.5; });
  expect_invalid([](auto& c) { c.nullspace_gain = -0.1; });
  expect_invalid([](auto& c) { c.s_min = 0.0; });
  expect_invalid([](auto& c) { c.tolerance = -1.0; });
  expect_invalid([](auto& c) { c.max_iterations = -1; });
  expect_invalid([](auto& c) { c.max_step(6) = 0.0; });
  spb::InverseKinematicsConfig<7, double> c;
  c.gain = nan;
  EXPECT_EQ(solve(target, nominal, nominal, limits, c), spb::Status(spb::Error::NonFinite));
}

}  // namespace
