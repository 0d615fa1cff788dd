// Damped pseudo-inverse: both of its methods (Undamped: Cholesky of J J^T when every singular
// value is >= s_min; EigenDecomposition otherwise) against eq. 32 evaluated literally with
// Eigen's JacobiSVD, on random, near-singular (singular values around s_min) and exactly
// rank-deficient Jacobians, including the LWA4D's own singular configurations; each test
// that relies on a method checks that it was taken.

#include "spb/damped_pseudo_inverse.hpp"

#include <gtest/gtest.h>

#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <limits>
#include <random>

#include "alloc_counter.hpp"
#include "spb/lwa4d.hpp"

namespace {

using J67 = Eigen::Matrix<double, 6, 7>;
using P76 = Eigen::Matrix<double, 7, 6>;
using Method = spb::DampedPseudoInverse<7, double>::Method;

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
  std::array<int, 3> methods{};
  for (int n = 0; n < 300; ++n) {
    J67 j;
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 7; ++c) j(r, c) = g(rng);
    ASSERT_TRUE(pinv.compute(j, 0.01).ok());
    EXPECT_LT(relative_error(pinv.matrix(), reference(j, 0.01)), 1e-9) << "sample " << n;
    const Eigen::Matrix<double, 6, 1> s = Eigen::JacobiSVD<J67>(j).singularValues();
    EXPECT_LT((pinv.singular_values() - s).norm(), 1e-12 * s(0)) << "sample " << n;
    ++methods[static_cast<std::size_t>(pinv.method())];
  }
  // Gaussian 6x7 matrices: mostly every s_i >= 0.01, some not; both methods ran.
  EXPECT_EQ(methods[static_cast<std::size_t>(Method::None)], 0);
  EXPECT_GT(methods[static_cast<std::size_t>(Method::Undamped)], 200);
  EXPECT_GT(methods[static_cast<std::size_t>(Method::EigenDecomposition)], 0);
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
    EXPECT_EQ(pinv.method(), pinv.damped() ? Method::EigenDecomposition : Method::Undamped)
        << "sample " << n;
  }
}

// One singular value a relative 1e-6 above, at, or below s_min: above takes the Cholesky
// method, below the eigen-decomposition; both match eq. 32, and just above and just below
// give nearly the same matrix (eq. 32 is continuous in s at s_min).
TEST(DampedPseudoInverse, MethodSwitchesAtSminAndBothMatchSvd) {
  std::mt19937_64 rng(404);
  std::uniform_real_distribution<double> big(0.2, 2.0);
  const double s_min = 0.01;
  spb::DampedPseudoInverse<7, double> pinv;
  for (int n = 0; n < 100; ++n) {
    Eigen::Matrix<double, 6, 1> s;
    for (int i = 0; i < 5; ++i) s(i) = big(rng);
    std::sort(s.data(), s.data() + 5, [](double a, double b) { return a > b; });
    J67 sigma = J67::Zero();
    const Eigen::Matrix<double, 6, 6> u = random_orthogonal<6>(rng);
    const Eigen::Matrix<double, 7, 7> v = random_orthogonal<7>(rng);
    P76 above;
    for (const double factor : {1.0 + 1e-6, 1.0 - 1e-6}) {
      s(5) = s_min * factor;
      for (int i = 0; i < 6; ++i) sigma(i, i) = s(i);
      const J67 j = u * sigma * v.transpose();
      ASSERT_TRUE(pinv.compute(j, s_min).ok());
      EXPECT_LT(relative_error(pinv.matrix(), reference(j, s_min)), 1e-9) << "sample " << n;
      EXPECT_NEAR(pinv.singular_values()(5), s(5), 1e-12);
      if (factor > 1.0) {
        EXPECT_EQ(pinv.method(), Method::Undamped) << "sample " << n;
        EXPECT_FALSE(pinv.damped());
        above = pinv.matrix();
      } else {
        EXPECT_EQ(pinv.method(), Method::EigenDecomposition) << "sample " << n;
        EXPECT_TRUE(pinv.damped());
        EXPECT_LT(relative_error(pinv.matrix(), above), 1e-5) << "sample " << n;
      }
    }
  }
}

TEST(DampedPseudoInverse, RankDeficientTakesTheEigenDecomposition) {
  std::mt19937_64 rng(405);
  spb::DampedPseudoInverse<7, double> pinv;
  for (int rank = 0; rank < 6; ++rank) {
    Eigen::Matrix<double, 6, 1> s = Eigen::Matrix<double, 6, 1>::Zero();
    for (int i = 0; i < rank; ++i) s(i) = 1.5 - 0.2 * i;
    const J67 j = with_singular_values(rng, s);
    ASSERT_TRUE(pinv.compute(j, 0.01).ok());
    EXPECT_EQ(pinv.method(), Method::EigenDecomposition) << "rank " << rank;
    EXPECT_TRUE(pinv.damped());
    EXPECT_LT((pinv.matrix() - reference(j, 0.01)).norm(), 1e-9 * (1.0 + reference(j, 0.01).norm()))
        << "rank " << rank;
  }
}

TEST(DampedPseudoInverse, MatchesSvdOnLwa4dSingularConfigurations) {
  const auto chain = spb::lwa4d_chain<double>();
  spb::DampedPseudoInverse<7, double> pinv;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> angle(-1.5, 1.5);
  std::array<int, 3> methods{};
  for (int n = 0; n < 100; ++n) {
    Eigen::Matrix<double, 7, 1> phi;
    for (int i = 0; i < 7; ++i) phi(i) = angle(rng);
    phi(1 + 2 * (n % 3)) = 0.0;  // a stretched shoulder, elbow or wrist: rank-deficient J
    if (n % 10 == 0) phi.setZero();  // arm straight up: joints 1, 3, 5, 7 collinear
    const J67 j = chain.jacobian(phi);
    ASSERT_TRUE(pinv.compute(j, 0.01).ok());
    EXPECT_LT(relative_error(pinv.matrix(), reference(j, 0.01)), 1e-9) << "sample " << n;
    EXPECT_EQ(pinv.method(), pinv.damped() ? Method::EigenDecomposition : Method::Undamped)
        << "sample " << n;
    ++methods[static_cast<std::size_t>(pinv.method())];
  }
  // A zero shoulder angle alone need not be singular: both methods occur.
  EXPECT_GT(methods[static_cast<std::size_t>(Method::Undamped)], 0);
  EXPECT_GT(methods[static_cast<std::size_t>(Method::EigenDecomposition)], 30);
  ASSERT_TRUE(pinv.compute(chain.jacobian(Eigen::Matrix<double, 7, 1>::Zero()), 0.01).ok());
  EXPECT_TRUE(pinv.damped());
  EXPECT_EQ(pinv.method(), Method::EigenDecomposition);
  EXPECT_LT(pinv.singular_values()(5), 1e-6);
}

// Away from its singularities (the nominal pose and random poses with bent shoulder, elbow
// and wrist) the LWA4D's Jacobian takes the Cholesky method, which then gives the Moore-Penrose
// inverse and the singular values of eq. 32's SVD.
TEST(DampedPseudoInverse, Lwa4dRegularConfigurationsTakeTheCholeskyMethod) {
  const auto chain = spb::lwa4d_chain<double>();
  spb::DampedPseudoInverse<7, double> pinv;
  ASSERT_TRUE(pinv.compute(chain.jacobian(spb::lwa4d_nominal<double>()), 0.01).ok());
  EXPECT_EQ(pinv.method(), Method::Undamped);
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> angle(-1.5, 1.5);
  std::uniform_real_distribution<double> bend(0.5, 1.5);
  for (int n = 0; n < 100; ++n) {
    Eigen::Matrix<double, 7, 1> phi;
    for (int i = 0; i < 7; ++i) phi(i) = angle(rng);
    for (int i = 1; i < 7; i += 2) phi(i) = (n + i) % 2 == 0 ? bend(rng) : -bend(rng);
    const J67 j = chain.jacobian(phi);
    ASSERT_TRUE(pinv.compute(j, 0.01).ok());
    EXPECT_EQ(pinv.method(), Method::Undamped) << "sample " << n;
    EXPECT_LT(relative_error(pinv.matrix(), reference(j, 0.01)), 1e-9) << "sample " << n;
    EXPECT_LT((j * pinv.matrix() - Eigen::Matrix<double, 6, 6>::Identity()).norm(), 1e-12);
    const Eigen::Matrix<double, 6, 1> s = Eigen::JacobiSVD<J67>(j).singularValues();
    EXPECT_LT((pinv.singular_values() - s).norm(), 1e-12 * s(0)) << "sample " << n;
  }
}

TEST(DampedPseudoInverse, IsTheMoorePenroseInverseWhenWellConditioned) {
  std::mt19937_64 rng(8);
  spb::DampedPseudoInverse<7, double> pinv;
  for (int n = 0; n < 50; ++n) {
    Eigen::Matrix<double, 6, 1> s;
    s << 2.0, 1.5, 1.0, 0.8, 0.5, 0.3;
    const J67 j = with_singular_values(rng, s);
    ASSERT_TRUE(pinv.compute(j, 0.01).ok());
    EXPECT_EQ(pinv.method(), Method::Undamped);
    EXPECT_LT((j * pinv.matrix() - Eigen::Matrix<double, 6, 6>::Identity()).norm(), 1e-12);
    EXPECT_LT((j.completeOrthogonalDecomposition().pseudoInverse() - pinv.matrix()).norm(), 1e-12);
  }
}

TEST(DampedPseudoInverse, FloatAgreesWithDouble) {
  std::mt19937_64 rng(31);
  std::normal_distribution<double> g;
  spb::DampedPseudoInverse<7, float> pinv;
  using MethodF = spb::DampedPseudoInverse<7, float>::Method;
  std::array<int, 3> methods{};
  for (int n = 0; n < 100; ++n) {
    J67 j;
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 7; ++c) j(r, c) = g(rng);
    if (n % 4 == 0) j.row(n % 6).setZero();  // rank 5: the eigen-decomposition in float
    ASSERT_TRUE(pinv.compute(j.cast<float>(), 0.01f).ok());
    const P76 got = pinv.matrix().cast<double>();
    const J67 jf = j.cast<float>().cast<double>();
    // The eigen-decomposition in float of a rank-deficient J is only as good as its
    // eigenvalues, which carry a round-off of eps_float |J|^2 (~1e-6 here) against s_min^2 =
    // 1e-4 and a zero singular value's sqrt(eps_float) |J|: looser bounds for that method.
    const bool cholesky = pinv.method() == MethodF::Undamped;
    EXPECT_LT(relative_error(got, reference(jf, 0.01)), cholesky ? 1e-3 : 2e-2) << "sample " << n;
    const Eigen::Matrix<double, 6, 1> s = Eigen::JacobiSVD<J67>(jf).singularValues();
    EXPECT_LT((pinv.singular_values().cast<double>() - s).norm(), (cholesky ? 1e-5 : 2e-3) * s(0))
        << "sample " << n;
    ++methods[static_cast<std::size_t>(pinv.method())];
  }
  EXPECT_GT(methods[static_cast<std::size_t>(MethodF::Undamped)], 50);
  EXPECT_GE(methods[static_cast<std::size_t>(MethodF::EigenDecomposition)], 25);
}

TEST(DampedPseudoInverse, RejectsBadInputWithZeroResult) {
  spb::DampedPseudoInverse<7, double> pinv;
  J67 j = J67::Identity();
  ASSERT_TRUE(pinv.compute(j, 0.01).ok());
  EXPECT_EQ(pinv.method(), Method::Undamped);
  j(2, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(pinv.compute(j, 0.01).error(), spb::Error::NonFinite);
  EXPECT_TRUE(pinv.matrix().isZero(0.0));
  EXPECT_EQ(pinv.method(), Method::None);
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
  J67 singular = j;
  singular.row(2).setZero();
  std::array<int, 3> methods{};
  for (int n = 0; n < 100; ++n) {
    j(n % 6, n % 7) += 0.01;
    ASSERT_TRUE(pinv.compute(n % 2 == 0 ? j : singular, 0.01).ok());
    ++methods[static_cast<std::size_t>(pinv.method())];
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(allocations.count(), 0u);
  EXPECT_EQ(methods[static_cast<std::size_t>(Method::Undamped)], 50);
  EXPECT_EQ(methods[static_cast<std::size_t>(Method::EigenDecomposition)], 50);
}

}  // namespace
