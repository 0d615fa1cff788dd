// Damped pseudo-inverse: the eigen-decomposition form against eq. 32 evaluated literally with
// Eigen's JacobiSVD, on random, near-singular (singular values around s_min) and exactly
// rank-deficient Jacobians, including the LWA4D's own singular configurations.

#include "spb/damped_pseudo_inverse.hpp"

#include <gtest/gtest.h>

#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <limits>
#include <random>

#include "alloc_counter.hpp"
#include "spb/lwa4d.hpp"

namespace {

using J67 = Eigen::Matrix<double, 6, 7>;
using P76 = Eigen::Matrix<double, 7, 6>;

// Eq. 32 term by term from a full SVD.
P76 reference(const J67& j, double s_min) {
  const Eigen::JacobiSVD<J67> svd(j, Eigen::ComputeFullU | Eigen::ComputeFullV);
  P76 r = P76::Zero();
  for (int i = 0; i < 6; ++i) {
    const double s = svd.singularValues()(i);
    r += (s / std::max(s * s, s_min * s_min)) * svd.matrixV().col(i) * svd.matrixU().col(i).transpose();
  }
  return r;
}

double relative_error(const P76& a, const P76& b) { return (a - b).norm() / b.norm(); }

template <int N>
Eigen::Matrix<double, N, N> random_orthogonal(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  Eigen::Matrix<double, N, N> m;
  for (int i = 0; i < N; ++i)
    for (int k = 0; k < N; ++k) m(i, k) = g(rng);
  return Eigen::HouseholderQR<Eigen::Matrix<double, N, N>>(m).householderQ();
}

// J = U diag(s) V^T with prescribed singular values.
J67 with_singular_values(std::mt19937_64& rng, const Eigen::Matrix<double, 6, 1>& s) {
  J67 sigma = J67::Zero();
  for (int i = 0; i < 6; ++i) sigma(i, i) = s(i);
  return random_orthogonal<6>(rng) * sigma * random_orthogonal<7>(rng).transpose();
}

TEST(DampedPseudoInverse, MatchesSvdOnRandomJacobians) {
  std::mt19937_64 rng(2024);
  std::normal_distribution<double> g;
  spb::DampedPseudoInverse<7, double> pinv;
  for (int n = 0; n < 300; ++n) {
    J67 j;
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 7; ++c) j(r, c) = g(rng);
    ASSERT_TRUE(pinv.compute(j, 0.01).ok());
    EXPECT_LT(relative_error(pinv.matrix(), reference(j, 0.01)), 1e-9) << "sample " << n;
  }
}

TEST(DampedPseudoInverse, MatchesSvdNearAndAtSingularity) {
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> big(0.1, 2.0);
  std::uniform_real_distribution<double> around(-3.0, 0.0);
  const double s_min = 0.01;
  spb::DampedPseudoInverse<7, double> pinv;
  for (int n = 0; n < 300; ++n) {
    Eigen::Matrix<double, 6, 1> s;
    for (int i = 0; i < 6; ++i) s(i) = big(rng);
    const int small = 1 + n % 4;
    for (int i = 6 - small; i < 6; ++i) {
      switch ((n + i) % 4) {
        case 0: s(i) = 0.0; break;                                   // exactly singular
        case 1: s(i) = s_min * (1.0 + 1e-6 * around(rng)); break;    // just below s_min
        case 2: s(i) = s_min * (1.0 - 1e-6 * around(rng)); break;    // just above s_min
        default: s(i) = std::pow(10.0, around(rng) * 3.0); break;    // 1e-9 .. 1
      }
    }
    const J67 j = with_singular_values(rng, s);
    ASSERT_TRUE(pinv.compute(j, s_min).ok());
    EXPECT_LT(relative_error(pinv.matrix(), reference(j, s_min)), 1e-9) << "sample " << n;
    const double smallest = *std::min_element(s.data(), s.data() + 6);
    EXPECT_NEAR(pinv.singular_values()(5), smallest, 1e-7);
    EXPECT_EQ(pinv.damped(), smallest < s_min * (1 - 1e-9));
  }
}

TEST(DampedPseudoInverse, MatchesSvdOnLwa4dSingularConfigurations) {
  const auto chain = spb::lwa4d_chain<double>();
  spb::DampedPseudoInverse<7, double> pinv;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> angle(-1.5, 1.5);
  for (int n = 0; n < 100; ++n) {
    Eigen::Matrix<double, 7, 1> phi;
    for (int i = 0; i < 7; ++i) phi(i) = angle(rng);
    phi(1 + 2 * (n % 3)) = 0.0;  // a stretched shoulder, elbow or wrist: rank-deficient J
    if (n % 10 == 0) phi.setZero();  // arm straight up: joints 1, 3, 5, 7 collinear
    const J67 j = chain.jacobian(phi);
    ASSERT_TRUE(pinv.compute(j, 0.01).ok());
    EXPECT_LT(relative_error(pinv.matrix(), reference(j, 0.01)), 1e-9) << "sample " << n;
  }
  ASSERT_TRUE(pinv.compute(chain.jacobian(Eigen::Matrix<double, 7, 1>::Zero()), 0.01).ok());
  EXPECT_TRUE(pinv.damped());
  EXPECT_LT(pinv.singular_values()(5), 1e-6);
}

TEST(DampedPseudoInverse, IsTheMoorePenroseInverseWhenWellConditioned) {
  std::mt19937_64 rng(8);
  spb::DampedPseudoInverse<7, double> pinv;
  for (int n = 0; n < 50; ++n) {
    Eigen::Matrix<double, 6, 1> s;
    s << 2.0, 1.5, 1.0, 0.8, 0.5, 0.3;
    const J67 j = with_singular_values(rng, s);
    ASSERT_TRUE(pinv.compute(j, 0.01).ok());
    EXPECT_LT((j * pinv.matrix() - Eigen::Matrix<double, 6, 6>::Identity()).norm(), 1e-12);
    EXPECT_LT((j.completeOrthogonalDecomposition().pseudoInverse() - pinv.matrix()).norm(), 1e-12);
  }
}

TEST(DampedPseudoInverse, FloatAgreesWithDouble) {
  std::mt19937_64 rng(31);
  std::normal_distribution<double> g;
  spb::DampedPseudoInverse<7, float> pinv;
  for (int n = 0; n < 100; ++n) {
    J67 j;
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 7; ++c) j(r, c) = g(rng);
    ASSERT_TRUE(pinv.compute(j.cast<float>(), 0.01f).ok());
    const P76 got = pinv.matrix().cast<double>();
    EXPECT_LT(relative_error(got, reference(j.cast<float>().cast<double>(), 0.01)), 1e-3);
  }
}

TEST(DampedPseudoInverse, RejectsBadInputWithZeroResult) {
  spb::DampedPseudoInverse<7, double> pinv;
  J67 j = J67::Identity();
  ASSERT_TRUE(pinv.compute(j, 0.01).ok());
  j(2, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(pinv.compute(j, 0.01).error(), spb::Error::NonFinite);
  EXPECT_TRUE(pinv.matrix().isZero(0.0));
  j(2, 3) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(pinv.compute(j, 0.01).error(), spb::Error::NonFinite);
  EXPECT_TRUE(pinv.matrix().isZero(0.0));
  EXPECT_EQ(pinv.compute(J67::Identity(), 0.0).error(), spb::Error::InvalidArgument);
  EXPECT_EQ(pinv.compute(J67::Identity(), -1.0).error(), spb::Error::InvalidArgument);
  EXPECT_EQ(pinv.compute(J67::Identity(), std::numeric_limits<double>::quiet_NaN()).error(),
            spb::Error::InvalidArgument);
}

TEST(DampedPseudoInverse, ComputesWithoutHeap) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> g;
  J67 j;
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 7; ++c) j(r, c) = g(rng);
  spb::DampedPseudoInverse<7, double> pinv;
  spb::test::AllocationCounter allocations;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int n = 0; n < 100; ++n) {
    j(n % 6, n % 7) += 0.01;
    ASSERT_TRUE(pinv.compute(j, 0.01).ok());
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(allocations.count(), 0u);
}

}  // namespace
