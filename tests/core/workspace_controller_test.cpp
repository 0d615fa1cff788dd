// Workspace controller (eqs. 33-34 with NOTES 1 and 11): pose error convention, equal decay
// of translation and rotation error under one gain, null-space convergence toward phi0 with
// the pose held, velocity scaling, position limits, non-finite guard, configuration errors, and
// the hold reference.

#include "spb/workspace_controller.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "spb/lwa4d.hpp"
#include "spb/quaternion.hpp"

namespace {

using Vector7 = Eigen::Matrix<double, 7, 1>;
using Controller = spb::WorkspaceController<7, double>;

Vector7 random_configuration(std::mt19937_64& rng, double spread) {
  std::uniform_real_distribution<double> d(-spread, spread);
  Vector7 phi = spb::lwa4d_nominal<double>();
  for (int i = 0; i < 7; ++i) phi(i) += d(rng);
  return phi;
}

spb::JointLimits<7, double> wide_limits() {
  spb::JointLimits<7, double> l;
  l.lower.setConstant(-10.0);
  l.upper.setConstant(10.0);
  l.velocity.setConstant(1e3);
  return l;
}

TEST(WorkspaceController, HoldReferenceIsThePoseAtRest) {
  spb::Pose<float> p;
  p.x = Eigen::Vector3f(0.4F, -0.1F, 0.6F);
  p.q = Eigen::Quaternionf(Eigen::AngleAxisf(0.7F, Eigen::Vector3f::UnitY()));
  const spb::Sample<float> s = spb::hold_reference(p);
  EXPECT_EQ(s.x, p.x);
  EXPECT_EQ(s.q.coeffs(), p.q.coeffs());
  EXPECT_TRUE(s.v.isZero(0.0F) && s.omega.isZero(0.0F) && s.a.isZero(0.0F) && s.alpha.isZero(0.0F));
  EXPECT_EQ(s.region, spb::Region::Hold);
  EXPECT_EQ(s.index, 0);
}

TEST(WorkspaceController, ErrorIsPositionAndFullRotationVector) {
  const auto chain = spb::lwa4d_chain<double>();
  Controller c(chain);
  std::mt19937_64 rng(1);
  for (int n = 0; n < 50; ++n) {
    const Vector7 phi = random_configuration(rng, 0.5);
    const spb::Pose<double> p = chain.forward_kinematics(phi);
    const Eigen::Vector3d r(0.02 * n / 50.0, -0.3, 0.1 * n / 50.0);
    spb::Pose<double> ref = p;
    ref.x += Eigen::Vector3d(0.01, -0.02, 0.03);
    ref.q = spb::from_rotation_vector<double>(-r) * p.q;  // q (x) q_r* = exp(r)
    Controller::Command out;
    ASSERT_TRUE(c.step(spb::hold_reference(ref), phi, out).ok());
    EXPECT_LT((out.error.head<3>() - Eigen::Vector3d(-0.01, 0.02, -0.03)).norm(), 1e-12);
    EXPECT_LT((out.error.tail<3>() - r).norm(), 1e-12);
    EXPECT_NEAR(out.orientation_error, r.norm(), 1e-12);
  }
}

// Integrates the closed loop with an ideal arm for `seconds` at the controller's period.
Vector7 integrate(Controller& c, const spb::Sample<double>& ref, Vector7 phi, double seconds,
                  Controller::Command& out) {
  const int steps = static_cast<int>(std::lround(seconds / c.config().period));
  for (int k = 0; k < steps; ++k) {
    EXPECT_TRUE(c.step(ref, phi, out).ok());
    phi += out.velocity * c.config().period;
  }
  EXPECT_TRUE(c.step(ref, phi, out).ok());
  return phi;
}

TEST(WorkspaceController, OneGainGivesTranslationAndRotationTheSameTimeConstant) {
  const auto chain = spb::lwa4d_chain<double>();
  Controller c(chain);
  spb::WorkspaceControllerConfig<double> cfg;
  cfg.k_x = 10.0;
  cfg.k_phi = 0.0;
  cfg.period = 2.5e-4;
  ASSERT_TRUE(c.configure(cfg, wide_limits(), spb::lwa4d_nominal<double>()).ok());
  std::mt19937_64 rng(2);
  for (int n = 0; n < 3; ++n) {
    const Vector7 phi = random_configuration(rng, 0.4);
    spb::Pose<double> ref = chain.forward_kinematics(phi);
    ref.x += Eigen::Vector3d(0.003, -0.002, 0.001);
    ref.q = spb::from_rotation_vector<double>(Eigen::Vector3d(0.004, 0.002, -0.003)) * ref.q;
    Controller::Command start;
    ASSERT_TRUE(c.step(spb::hold_reference(ref), phi, start).ok());
    Controller::Command end;
    integrate(c, spb::hold_reference(ref), phi, 0.1, end);
    const double expected = std::exp(-cfg.k_x * 0.1);
    EXPECT_NEAR(end.position_error / start.position_error, expected, 0.02 * expected);
    EXPECT_NEAR(end.orientation_error / start.orientation_error, expected, 0.02 * expected);
  }
}

// Moves `distance` rad along the self-motion manifold from phi (pose unchanged to first order).
Vector7 self_motion(const spb::Chain<7, double>& chain, Vector7 phi, const Vector7& direction, double distance) {
  spb::DampedPseudoInverse<7, double> pinv;
  const double step = 5e-4;
  for (double moved = 0.0; moved < distance; moved += step) {
    const Eigen::Matrix<double, 6, 7> j = chain.jacobian(phi);
    EXPECT_TRUE(pinv.compute(j, 1e-6).ok());
    const Vector7 n = direction - pinv.matrix() * (j * direction);
    phi += step * n.normalized();
  }
  return phi;
}

TEST(WorkspaceController, NullSpaceTermPullsTowardNominalWhilePoseHolds) {
  const auto chain = spb::lwa4d_chain<double>();
  Controller c(chain);
  spb::WorkspaceControllerConfig<double> cfg;
  cfg.k_x = 100.0;  // stiff pose loop and a short period: the second-order drift of the
  cfg.k_phi = 1.0;  // null-space motion stays well below the 1e-6 bound
  cfg.period = 2.5e-4;
  const Vector7 nominal = spb::lwa4d_nominal<double>();
  ASSERT_TRUE(c.configure(cfg, wide_limits(), nominal).ok());
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g;
  for (int n = 0; n < 2; ++n) {
    Vector7 direction;
    for (int i = 0; i < 7; ++i) direction(i) = g(rng);
    Vector7 phi = self_motion(chain, nominal, direction, 0.4 + 0.2 * n);
    const spb::Sample<double> ref = spb::hold_reference(chain.forward_kinematics(phi));
    double distance = (phi - nominal).norm();
    const double initial = distance;
    Controller::Command out;
    for (int k = 0; k < 15; ++k) {
      phi = integrate(c, ref, phi, 0.1, out);
      const double now = (phi - nominal).norm();
      EXPECT_LT(now, distance) << "after " << (k + 1) * 0.1 << " s";
      EXPECT_LT(out.position_error, 1e-6);
      EXPECT_LT(out.orientation_error, 1e-6);
      distance = now;
    }
    EXPECT_LT(distance, 0.35 * initial) << "from " << initial << " rad";
  }
}

TEST(WorkspaceController, VelocityLimitScalesTheWholeVector) {
  const auto chain = spb::lwa4d_chain<double>();
  Controller limited(chain);
  Controller unlimited(chain);
  spb::WorkspaceControllerConfig<double> cfg;
  const auto limits = spb::lwa4d_limits<double>();
  spb::JointLimits<7, double> no_velocity_limit = limits;
  no_velocity_limit.velocity.setConstant(1e9);
  ASSERT_TRUE(limited.configure(cfg, limits, spb::lwa4d_nominal<double>()).ok());
  ASSERT_TRUE(unlimited.configure(cfg, no_velocity_limit, spb::lwa4d_nominal<double>()).ok());
  std::mt19937_64 rng(4);
  std::normal_distribution<double> g;
  int scaled = 0;
  for (int n = 0; n < 200; ++n) {
    const Vector7 phi = random_configuration(rng, 0.5);
    spb::Sample<double> ref = spb::hold_reference(chain.forward_kinematics(phi));
    const double speed = 0.05 * n / 20.0;
    ref.v = speed * Eigen::Vector3d(g(rng), g(rng), g(rng));
    ref.omega = speed * Eigen::Vector3d(g(rng), g(rng), g(rng));
    Controller::Command a;
    Controller::Command b;
    ASSERT_TRUE(limited.step(ref, phi, a).ok());
    ASSERT_TRUE(unlimited.step(ref, phi, b).ok());
    const double ratio = (b.velocity.cwiseAbs().array() / limits.velocity.array()).maxCoeff();
    if (ratio > 1.0) {
      ++scaled;
      EXPECT_TRUE(a.velocity_scaled);
      EXPECT_NEAR(a.velocity_scale, 1.0 / ratio, 1e-12);
      EXPECT_LT((a.velocity - b.velocity / ratio).norm(), 1e-12 * b.velocity.norm());
      EXPECT_NEAR((a.velocity.cwiseAbs().array() / limits.velocity.array()).maxCoeff(), 1.0, 1e-12);
    } else {
      EXPECT_FALSE(a.velocity_scaled);
      EXPECT_EQ(a.velocity_scale, 1.0);
      EXPECT_EQ(a.velocity, b.velocity);
    }
  }
  EXPECT_GT(scaled, 20);
  EXPECT_LT(scaled, 180);
}

TEST(WorkspaceController, NeverCommandsDeeperPastAPositionLimit) {
  const auto chain = spb::lwa4d_chain<double>();
  Controller c(chain);
  spb::WorkspaceControllerConfig<double> cfg;
  const auto limits = spb::lwa4d_limits<double>();
  ASSERT_TRUE(c.configure(cfg, limits, spb::lwa4d_nominal<double>()).ok());
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int limited = 0;
  for (int n = 0; n < 2000; ++n) {
    Vector7 phi;
    for (int i = 0; i < 7; ++i) phi(i) = limits.upper(i) * 1.05 * u(rng);
    spb::Sample<double> ref = spb::hold_reference(chain.forward_kinematics(random_configuration(rng, 1.0)));
    ref.v = Eigen::Vector3d(u(rng), u(rng), u(rng));
    ref.omega = Eigen::Vector3d(u(rng), u(rng), u(rng));
    Controller::Command out;
    ASSERT_TRUE(c.step(ref, phi, out).ok());
    for (int i = 0; i < 7; ++i) {
      const double next = phi(i) + out.velocity(i) * cfg.period;
      if (phi(i) >= limits.upper(i)) {
        EXPECT_LE(out.velocity(i), 0.0);
      } else {
        EXPECT_LE(next, limits.upper(i) + 1e-12);
      }
      if (phi(i) <= limits.lower(i)) {
        EXPECT_GE(out.velocity(i), 0.0);
      } else {
        EXPECT_GE(next, limits.lower(i) - 1e-12);
      }
      EXPECT_LE(std::abs(out.velocity(i)), limits.velocity(i) * (1 + 1e-12));
      if (((out.limited_joints >> i) & 1u) != 0u) {
        EXPECT_TRUE(out.position_limited);
      }
    }
    if (out.position_limited) ++limited;
  }
  EXPECT_GT(limited, 100);
}

TEST(WorkspaceController, NonFiniteInputGivesErrorAndZeroCommand) {
  const auto chain = spb::lwa4d_chain<double>();
  Controller c(chain);
  const Vector7 phi = spb::lwa4d_nominal<double>();
  const spb::Sample<double> good = spb::hold_reference(chain.forward_kinematics(phi));
  for (const double bad : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    for (int field = 0; field < 5; ++field) {
      spb::Sample<double> ref = good;
      Vector7 p = phi;
      switch (field) {
        case 0: p(3) = bad; break;
        case 1: ref.x(1) = bad; break;
        case 2: ref.q.coeffs()(2) = bad; break;
        case 3: ref.v(0) = bad; break;
        default: ref.omega(2) = bad; break;
      }
      Controller::Command out;
      out.velocity.setConstant(1.0);
      EXPECT_EQ(c.step(ref, p, out).error(), spb::Error::NonFinite) << "field " << field;
      EXPECT_TRUE(out.velocity.isZero(0.0));
    }
  }
  spb::Sample<double> ref = good;
  ref.q.coeffs() *= 2.0;
  Controller::Command out;
  EXPECT_EQ(c.step(ref, phi, out).error(), spb::Error::NotUnitQuaternion);
  EXPECT_TRUE(out.velocity.isZero(0.0));
}

TEST(WorkspaceController, RejectsInvalidConfigurationAndKeepsThePrevious) {
  const auto chain = spb::lwa4d_chain<double>();
  Controller c(chain);
  const auto limits = spb::lwa4d_limits<double>();
  const Vector7 nominal = spb::lwa4d_nominal<double>();
  ASSERT_TRUE(c.configure({}, limits, nominal).ok());
  spb::WorkspaceControllerConfig<double> cfg;
  cfg.s_min = 0.0;
  EXPECT_EQ(c.configure(cfg, limits, nominal).error(), spb::Error::InvalidArgument);
  cfg = {};
  cfg.k_x = -1.0;
  EXPECT_EQ(c.configure(cfg, limits, nominal).error(), spb::Error::InvalidArgument);
  cfg = {};
  cfg.period = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(c.configure(cfg, limits, nominal).error(), spb::Error::NonFinite);
  auto bad = limits;
  bad.lower(4) = bad.upper(4);
  const spb::Status s = c.configure({}, bad, nominal);
  EXPECT_EQ(s.error(), spb::Error::InfeasibleLimits);
  EXPECT_EQ(s.index(), 4);
  bad = limits;
  bad.velocity(6) = 0.0;
  EXPECT_EQ(c.configure({}, bad, nominal).index(), 6);
  EXPECT_EQ(c.limits().lower, limits.lower);
  EXPECT_EQ(c.config().s_min, 0.01);
}

TEST(WorkspaceController, FloatTracksAStationaryTarget) {
  const auto chain = spb::lwa4d_chain<float>();
  spb::WorkspaceController<7, float> c(chain);
  ASSERT_TRUE(c.configure({}, spb::lwa4d_limits<float>(), spb::lwa4d_nominal<float>()).ok());
  Eigen::Matrix<float, 7, 1> phi = spb::lwa4d_nominal<float>();
  spb::Pose<float> target = chain.forward_kinematics(phi);
  target.x += Eigen::Vector3f(0.02f, -0.01f, 0.015f);
  spb::WorkspaceController<7, float>::Command out;
  for (int k = 0; k < 1000; ++k) {
    ASSERT_TRUE(c.step(spb::hold_reference(target), phi, out).ok());
    phi += out.velocity * 0.001f;
  }
  EXPECT_LT(out.position_error, 1e-5f);
  EXPECT_LT(out.orientation_error, 1e-4f);
}

}  // namespace
