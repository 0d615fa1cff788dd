// Quaternion algebra: products, exp/log and rotation vectors, the 4-D angle, slerp (eq. 1), its
// u-derivative (eq. 3), the slerp weights with their partials (series and closed forms agree,
// match finite differences, exact at zero angle) and world-frame angular velocity.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <tuple>
#include <utility>

#include "spb/quaternion.hpp"

namespace spb {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3d random_unit(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
}

Eigen::Quaterniond random_q(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized();
}

TEST(Quaternion, SinCosMatchesLibmWithinTwoUlp) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> angle(-7.0, 7.0);
  double worst_ulp = 0;
  for (int n = 0; n < 200000; ++n) {
    const double x = n < 100 ? (n - 50) * 0.25 * kPi / 2 : (n % 3 == 0 ? angle(rng) * 1e-6 : angle(rng));
    const SinCos<double> sc = sin_cos(x);
    const double ulp = std::numeric_limits<double>::epsilon();
    const double es = std::abs(sc.sin - std::sin(x)) / (ulp * std::max(std::abs(std::sin(x)), 1e-300));
    const double ec = std::abs(sc.cos - std::cos(x)) / (ulp * std::max(std::abs(std::cos(x)), 1e-300));
    // Relative to the value, except next to zeros of sin or cos, where absolute 1 ulp of 1 counts.
    const double e = std::min(std::max(es, ec), std::max(std::abs(sc.sin - std::sin(x)), std::abs(sc.cos - std::cos(x))) / ulp);
    worst_ulp = std::max(worst_ulp, e);
    EXPECT_LE(e, 2.0) << x;
  }
  const SinCos<double> far = sin_cos(1e7);
  EXPECT_EQ(far.sin, std::sin(1e7));
  EXPECT_EQ(sin_cos(0.0).sin, 0.0);
  EXPECT_EQ(sin_cos(0.0).cos, 1.0);
  std::printf("sin_cos: worst error against libm %.2f ulp\n", worst_ulp);
}

TEST(Quaternion, AdaptiveSeriesMatchesFullSeries) {
  std::mt19937 rng(10);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int n = 0; n < 5000; ++n) {
    const double u = unit(rng);
    const double lambda = kSlerpSeriesLambda<double> * unit(rng) * (n % 2 == 0 ? 1.0 : 0.1);
    const SlerpWeights<double> a = slerp_weights<2>(u, lambda);
    const SlerpWeights<double> f = slerp_weights_series<2>(u, lambda);
    for (const auto& [x, y] : {std::pair{a.a, f.a}, std::pair{a.b, f.b}}) {
      EXPECT_NEAR(x.f, y.f, 2e-16);
      EXPECT_NEAR(x.f_u, y.f_u, 4e-16);
      EXPECT_NEAR(x.f_l, y.f_l, 4e-16);
      EXPECT_NEAR(x.f_uu, y.f_uu, 1e-15);
      EXPECT_NEAR(x.f_ul, y.f_ul, 1e-15);
      // The second lambda partial keeps fewer digits (truncation up to ~1e-13 at lambda = 1e-3);
      // it multiplies lambda'^2 <= 2 lambda |q1' - q2'|^2 in the blend, so that is harmless.
      EXPECT_NEAR(x.f_ll, y.f_ll, 1e-12);
    }
  }
}

TEST(Quaternion, HamiltonProductAndConjugate) {
  const Eigen::Quaterniond i(0, 1, 0, 0);
  const Eigen::Quaterniond j(0, 0, 1, 0);
  const Eigen::Quaterniond k(0, 0, 0, 1);
  EXPECT_EQ(quat_multiply(i, j).coeffs(), k.coeffs());
  EXPECT_EQ(quat_multiply(j, k).coeffs(), i.coeffs());
  EXPECT_EQ(quat_multiply(k, i).coeffs(), j.coeffs());
  EXPECT_EQ(quat_multiply(j, i).coeffs(), (-k.coeffs()).eval());
  std::mt19937 rng(1);
  for (int n = 0; n < 1000; ++n) {
    const Eigen::Quaterniond a = random_q(rng);
    const Eigen::Quaterniond b = random_q(rng);
    const Eigen::Vector3d w = random_unit(rng) * 3.0;
    EXPECT_LT((quat_multiply(a, quat_conjugate(a)).coeffs() - Eigen::Quaterniond::Identity().coeffs()).norm(), 1e-15);
    EXPECT_LT((pure_multiply(w, a).coeffs() - (Eigen::Quaterniond(0, w.x(), w.y(), w.z()) * a).coeffs()).norm(), 1e-14);
    EXPECT_LT((vec_multiply_conjugate(a, b) - (a * b.conjugate()).vec()).norm(), 1e-15);
    // Rotating a vector with the product equals rotating twice.
    const Eigen::Vector3d v = random_unit(rng);
    EXPECT_LT((quat_multiply(a, b) * v - a * (b * v)).norm(), 1e-14);
  }
}

TEST(Quaternion, ExpLogRoundTripAndExactAtZero) {
  EXPECT_EQ(quat_exp<double>(Eigen::Vector3d::Zero()).coeffs(), Eigen::Quaterniond::Identity().coeffs());
  EXPECT_EQ(quat_log(Eigen::Quaterniond::Identity()), Eigen::Vector3d::Zero());
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int n = 0; n < 2000; ++n) {
    // Half angles across the series thresholds and up to just below pi.
    const double scales[] = {1e-14, 1e-12, 1e-8, 0.99e-4, 1.01e-4, 1e-2, 1.0, 3.1};
    const double a = scales[n % 8] * (0.5 + 0.5 * unit(rng));
    const Eigen::Vector3d v = a * random_unit(rng);
    const Eigen::Quaterniond q = quat_exp(v);
    EXPECT_NEAR(q.norm(), 1.0, 1e-15);
    EXPECT_LT((quat_log(q) - v).norm(), 1e-15 * (1 + 10 * a)) << a;
    EXPECT_NEAR(q.w(), std::cos(a), 1e-15);
    // Rotation vector is twice the log, the same for q and -q, at most pi long.
    const Eigen::Vector3d r = rotation_vector(q);
    const Eigen::Quaterniond minus_q(-q.coeffs());
    EXPECT_LT((r - rotation_vector(minus_q)).norm(), 1e-14);
    EXPECT_LE(r.norm(), kPi + 1e-15);
    EXPECT_LT((from_rotation_vector(r).coeffs() - (q.w() >= 0 ? q.coeffs() : minus_q.coeffs())).norm(), 1e-15);
    if (a < kPi / 2) {
      EXPECT_LT((r - 2 * v).norm(), 1e-14 * (1 + a));
      EXPECT_LT((Eigen::AngleAxisd(q).angle() * Eigen::AngleAxisd(q).axis() - r).norm(), 1e-12 * (1 + a));
    }
  }
}

TEST(Quaternion, AngleIsTheFourDimensionalAngle) {
  std::mt19937 rng(3);
  const Eigen::Quaterniond q1 = random_q(rng);
  EXPECT_EQ(quat_angle(q1, q1), 0.0);
  EXPECT_NEAR(quat_angle(q1, Eigen::Quaterniond(-q1.coeffs())), kPi, 1e-15);
  for (const double theta : {1e-12, 1e-6, 0.3, kPi / 2, 2.5}) {
    const Eigen::Quaterniond q2 = quat_exp<double>(theta * random_unit(rng)) * q1;
    EXPECT_NEAR(quat_angle(q1, q2), theta, 1e-15 * (1 + 10 * theta)) << theta;
  }
}

TEST(Quaternion, SlerpIsConstantAxisAndExact) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int n = 0; n < 2000; ++n) {
    const double scales[] = {0.0, 1e-12, 1e-6, 0.05, 0.2, 1.0, kPi / 2, 2.8};
    const double theta = scales[n % 8] * (n % 8 == 0 ? 1.0 : 0.5 + 0.5 * unit(rng));
    const Eigen::Vector3d axis = random_unit(rng);
    const Eigen::Quaterniond q1 = random_q(rng);
    const Eigen::Quaterniond q2 = quat_exp<double>(theta * axis) * q1;
    const double u = unit(rng);
    const Eigen::Quaterniond q = slerp(q1, q2, u);
    ASSERT_TRUE(q.coeffs().allFinite());
    // Eq. 1 divides by sin(theta): round-off grows like theta / sin(theta) towards pi.
    const double conditioning = 1 + (theta > 0 ? theta / std::sin(theta) : 1.0);
    EXPECT_NEAR(q.norm(), 1.0, 1e-15 * conditioning);
    // Constant axis: q = exp(u theta axis) q1.
    EXPECT_LT((q.coeffs() - (quat_exp<double>(u * theta * axis) * q1).coeffs()).norm(), 1e-15 * conditioning) << theta;
    EXPECT_LT((slerp(q1, q2, 0.0).coeffs() - q1.coeffs()).norm(), 1e-15);
    EXPECT_LT((slerp(q1, q2, 1.0).coeffs() - q2.coeffs()).norm(), 1e-15);
    if (theta > 0.1 && theta < 2.5) {
      // The paper's eq. 1 with theta = acos(q1.q2) where that form is well conditioned.
      const double th = std::acos(q1.coeffs().dot(q2.coeffs()));
      const Eigen::Vector4d eq1 = q1.coeffs() * std::sin((1 - u) * th) / std::sin(th) + q2.coeffs() * std::sin(u * th) / std::sin(th);
      EXPECT_LT((q.coeffs() - eq1).norm(), 1e-13);
    }
  }
  const Eigen::Quaterniond same = random_q(rng);
  EXPECT_EQ(slerp(same, same, 0.37).coeffs(), same.coeffs());
}

TEST(Quaternion, SlerpDerivativeIsEquation3) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int n = 0; n < 500; ++n) {
    const double theta = (n % 5 == 0 ? 1e-9 : 2.5) * unit(rng);
    const Eigen::Quaterniond q1 = random_q(rng);
    const Eigen::Quaterniond q2 = quat_exp<double>(theta * random_unit(rng)) * q1;
    const double u = 0.01 + 0.98 * unit(rng);
    const double h = 1e-5;
    const Eigen::Vector4d fd = (slerp(q1, q2, u + h).coeffs() - slerp(q1, q2, u - h).coeffs()) / (2 * h);
    const Eigen::Vector4d d = slerp_derivative(q1, q2, u).coeffs();
    EXPECT_LT((fd - d).norm(), 1e-9) << theta;
    // |dq/du| = theta for a unit-speed great arc.
    EXPECT_NEAR(d.norm(), theta, 1e-14 * (1 + theta));
  }
}

TEST(Quaternion, SlerpWeightsSeriesAndClosedFormAgree) {
  std::mt19937 rng(6);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  double worst = 0;
  for (int n = 0; n < 5000; ++n) {
    const double u = unit(rng);
    const double lambda = 4e-3 + 4e-2 * unit(rng);
    const SlerpWeights<double> s = slerp_weights_series<2>(u, lambda);
    const SlerpWeights<double> d = slerp_weights_direct<2>(u, lambda);
    for (const auto& [x, y] : {std::pair{s.a, d.a}, std::pair{s.b, d.b}}) {
      const double err = std::abs(x.f - y.f) + std::abs(x.f_u - y.f_u) + std::abs(x.f_l - y.f_l) +
                         std::abs(x.f_uu - y.f_uu) + std::abs(x.f_ul - y.f_ul) + std::abs(x.f_ll - y.f_ll);
      worst = std::max(worst, err);
      EXPECT_LT(err, 1e-10) << "u " << u << " lambda " << lambda;
    }
  }
  std::printf("slerp weights: series vs closed form, worst sum of partial differences %.3e\n", worst);
}

TEST(Quaternion, SlerpWeightPartialsMatchFiniteDifferences) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double h = 1e-5;
  for (int n = 0; n < 3000; ++n) {
    const double u = 0.001 + 0.998 * unit(rng);
    const double lambda = n % 2 == 0 ? 2e-5 + 2e-2 * unit(rng) : 2e-5 + 1.8 * unit(rng);
    const SlerpWeights<double> w = slerp_weights<2>(u, lambda);
    const auto f = [](double uu, double ll) { return slerp_weights<2>(uu, ll); };
    const SlerpWeights<double> up = f(u + h, lambda);
    const SlerpWeights<double> um = f(u - h, lambda);
    const SlerpWeights<double> lp = f(u, lambda + h);
    const SlerpWeights<double> lm = f(u, lambda - h);
    const double tol = 1e-7 * (1 + std::abs(w.a.f_ll) + std::abs(w.b.f_ll));
    for (const auto& [x, p, m, q, r] : {std::tuple{w.a, up.a, um.a, lp.a, lm.a}, std::tuple{w.b, up.b, um.b, lp.b, lm.b}}) {
      EXPECT_NEAR(x.f_u, (p.f - m.f) / (2 * h), tol) << u << " " << lambda;
      EXPECT_NEAR(x.f_l, (q.f - r.f) / (2 * h), tol) << u << " " << lambda;
      EXPECT_NEAR(x.f_uu, (p.f_u - m.f_u) / (2 * h), tol) << u << " " << lambda;
      EXPECT_NEAR(x.f_ul, (q.f_u - r.f_u) / (2 * h), tol) << u << " " << lambda;
      EXPECT_NEAR(x.f_ll, (q.f_l - r.f_l) / (2 * h), tol) << u << " " << lambda;
    }
    // Definition: a = sin((1-u) theta)/sin(theta), b = sin(u theta)/sin(theta).
    const double theta = std::acos(1 - lambda);
    if (lambda > 1e-3) {
      EXPECT_NEAR(w.b.f, std::sin(u * theta) / std::sin(theta), 1e-13);
      EXPECT_NEAR(w.a.f, std::sin((1 - u) * theta) / std::sin(theta), 1e-13);
    }
  }
  // Exact limits at zero angle: linear interpolation.
  const SlerpWeights<double> zero = slerp_weights<2>(0.3, 0.0);
  EXPECT_EQ(zero.a.f, 0.7);
  EXPECT_EQ(zero.b.f, 0.3);
  EXPECT_EQ(zero.a.f_u, -1.0);
  EXPECT_EQ(zero.b.f_u, 1.0);
}

TEST(Quaternion, AngularVelocityAndAccelerationWorldFrame) {
  std::mt19937 rng(8);
  for (int n = 0; n < 200; ++n) {
    const Eigen::Quaterniond q0 = random_q(rng);
    const Eigen::Vector3d omega = 2.0 * random_unit(rng);
    const double t = 0.7;
    // q(t) = exp(t omega / 2) q0 rotates about the world axis omega at |omega| rad/s.
    const Eigen::Quaterniond q = quat_exp<double>(0.5 * t * omega) * q0;
    const Eigen::Quaterniond q_dot = pure_multiply<double>(0.5 * omega, q);
    const Eigen::Quaterniond q_ddot = pure_multiply<double>(0.5 * omega, q_dot);
    EXPECT_LT((angular_velocity(q, q_dot) - omega).norm(), 1e-14);
    EXPECT_LT(angular_acceleration(q, q_ddot).norm(), 1e-14);
    // In the world frame: rotating the tool by omega dt moves a tool point p by omega x (R p) dt.
    const Eigen::Vector3d p = random_unit(rng);
    const double h = 1e-6;
    const Eigen::Vector3d moved = (quat_exp<double>(0.5 * (t + h) * omega) * q0 * p - quat_exp<double>(0.5 * (t - h) * omega) * q0 * p) / (2 * h);
    EXPECT_LT((moved - angular_velocity(q, q_dot).cross(q * p)).norm(), 1e-8);
  }
}

TEST(Quaternion, FloatInstantiation) {
  const Eigen::Quaternionf q1 = Eigen::Quaternionf::Identity();
  const Eigen::Quaternionf q2 = quat_exp<float>(Eigen::Vector3f(0.3f, 0.0f, 0.0f));
  const Eigen::Quaternionf q = slerp(q1, q2, 0.5f);
  EXPECT_NEAR(q.norm(), 1.0f, 1e-6f);
  EXPECT_NEAR(quat_log(q).x(), 0.15f, 1e-6f);
  const SlerpWeights<float> s = slerp_weights_series<2>(0.4f, 0.009f);
  const SlerpWeights<float> d = slerp_weights_direct<2>(0.4f, 0.011f);
  EXPECT_NEAR(s.b.f, d.b.f, 1e-3f);
  EXPECT_NEAR(s.b.f_ll, d.b.f_ll, 1e-2f);
}

}  // namespace
}  // namespace spb
