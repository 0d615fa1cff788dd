// Kinematic chain: forward kinematics of the LWA4D against an independent product-of-
// exponentials model built from the joint axes at the zero configuration (as a URDF lists
// them), and the geometric Jacobian against central finite differences of FK.

#include "spb/chain.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <array>
#include <random>

#include "alloc_counter.hpp"
#include "spb/lwa4d.hpp"
#include "spb/quaternion.hpp"

namespace {

using Vector7 = Eigen::Matrix<double, 7, 1>;

Vector7 random_configuration(std::mt19937_64& rng) {
  const auto limits = spb::lwa4d_limits<double>();
  Vector7 phi;
  for (int i = 0; i < 7; ++i) {
    std::uniform_real_distribution<double> d(limits.lower(i), limits.upper(i));
    phi(i) = d(rng);
  }
  return phi;
}

// Product of exponentials: T(phi) = exp([w1, q1] phi1) ... exp([w7, q7] phi7) M, with the
// LWA4D's axes at phi = 0 (arm straight up): z, y, z, y, z, y, z through the points below.
Eigen::Isometry3d poe_forward(const Vector7& phi) {
  const std::array<Eigen::Vector3d, 7> axis{Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY(),
                                            Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY(),
                                            Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY(),
                                            Eigen::Vector3d::UnitZ()};
  const std::array<double, 7> height{0.0, 0.38, 0.38, 0.708, 0.708, 1.031, 1.031};
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 7; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Eigen::Vector3d point(0.0, 0.0, height[k]);
    Eigen::Isometry3d e = Eigen::Isometry3d::Identity();
    e.linear() = Eigen::AngleAxisd(phi(i), axis[k]).toRotationMatrix();
    e.translation() = point - e.linear() * point;
    t = t * e;
  }
  Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
  m.translation() = Eigen::Vector3d(0.0, 0.0, 1.1134);
  return t * m;
}

TEST(Chain, ZeroConfigurationPointsStraightUp) {
  const auto chain = spb::lwa4d_chain<double>();
  const spb::Pose<double> p = chain.forward_kinematics(Vector7::Zero());
  EXPECT_NEAR((p.x - Eigen::Vector3d(0, 0, 1.1134)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(p.q.angularDistance(Eigen::Quaterniond::Identity()), 0.0, 1e-12);
}

TEST(Chain, ForwardKinematicsMatchesProductOfExponentials) {
  const auto chain = spb::lwa4d_chain<double>();
  std::mt19937_64 rng(12345);
  for (int n = 0; n < 500; ++n) {
    const Vector7 phi = random_configuration(rng);
    const spb::Pose<double> p = chain.forward_kinematics(phi);
    const Eigen::Isometry3d ref = poe_forward(phi);
    EXPECT_LT((p.x - ref.translation()).norm(), 1e-12) << "sample " << n;
    EXPECT_LT(p.q.angularDistance(Eigen::Quaterniond(ref.linear())), 1e-12) << "sample " << n;
    EXPECT_NEAR(p.q.norm(), 1.0, 1e-14);
  }
}

TEST(Chain, FloatMatchesDouble) {
  const auto cd = spb::lwa4d_chain<double>();
  const auto cf = spb::lwa4d_chain<float>();
  std::mt19937_64 rng(7);
  for (int n = 0; n < 200; ++n) {
    const Vector7 phi = random_configuration(rng);
    const spb::Pose<double> pd = cd.forward_kinematics(phi);
    const spb::Pose<float> pf = cf.forward_kinematics(phi.cast<float>());
    EXPECT_LT((pf.x.cast<double>() - pd.x).norm(), 5e-6);
    EXPECT_LT(pf.q.cast<double>().angularDistance(pd.q), 5e-6);
  }
}

TEST(Chain, JacobianMatchesFiniteDifferences) {
  const auto chain = spb::lwa4d_chain<double>();
  std::mt19937_64 rng(99);
  const double h = 1e-6;
  for (int n = 0; n < 200; ++n) {
    const Vector7 phi = random_configuration(rng);
    const Eigen::Matrix<double, 6, 7> j = chain.jacobian(phi);
    for (int i = 0; i < 7; ++i) {
      Vector7 plus = phi;
      Vector7 minus = phi;
      plus(i) += h;
      minus(i) -= h;
      const spb::Pose<double> pp = chain.forward_kinematics(plus);
      const spb::Pose<double> pm = chain.forward_kinematics(minus);
      const Eigen::Vector3d v = (pp.x - pm.x) / (2 * h);
      const Eigen::Vector3d w = spb::rotation_vector<double>(pp.q * pm.q.conjugate()) / (2 * h);
      EXPECT_LT((j.block<3, 1>(0, i) - v).norm(), 1e-8) << "sample " << n << " joint " << i;
      EXPECT_LT((j.block<3, 1>(3, i) - w).norm(), 1e-8) << "sample " << n << " joint " << i;
    }
  }
}

TEST(Chain, CombinedKinematicsEqualsSeparateCallsWithoutHeap) {
  const auto chain = spb::lwa4d_chain<double>();
  std::mt19937_64 rng(3);
  for (int n = 0; n < 50; ++n) {
    const Vector7 phi = random_configuration(rng);
    spb::Pose<double> pose;
    Eigen::Matrix<double, 6, 7> j;
    spb::test::AllocationCounter allocations;
    chain.kinematics(phi, pose, j);
    EXPECT_EQ(allocations.count(), 0u);
    EXPECT_EQ(pose.x, chain.forward_kinematics(phi).x);
    EXPECT_EQ(j, chain.jacobian(phi));
  }
}

TEST(Chain, BaseAndToolFramesCompose) {
  spb::Frame<double> base;
  base.rotation = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  base.translation = Eigen::Vector3d(1, 2, 3);
  spb::Frame<double> tool;
  tool.translation = Eigen::Vector3d(0, 0, 0.1);
  const auto plain = spb::lwa4d_chain<double>();
  spb::DhTable<7, double> rows;
  for (int i = 0; i < 7; ++i) rows[static_cast<std::size_t>(i)] = plain.joint(i);
  const spb::Chain<7, double> mounted(rows, base, tool);
  std::mt19937_64 rng(5);
  const Vector7 phi = random_configuration(rng);
  const spb::Pose<double> a = plain.forward_kinematics(phi);
  const spb::Pose<double> b = mounted.forward_kinematics(phi);
  const Eigen::Vector3d expected = base.rotation * (a.x + a.q * tool.translation) + base.translation;
  EXPECT_LT((b.x - expected).norm(), 1e-12);
  EXPECT_LT(b.q.angularDistance(Eigen::Quaterniond(base.rotation) * a.q), 1e-12);
}

}  // namespace
