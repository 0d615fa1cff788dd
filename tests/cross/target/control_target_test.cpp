// LWA4D kinematics and workspace control on the target's FPU, in the image's scalar, at seeded
// random joint angles: the Jacobian is the derivative of forward kinematics, the damped
// pseudo-inverse inverts J where J is well conditioned, the null-space term moves the joints
// toward phi0 without moving the tool, and bad input is an error with a zero command.
#include <cmath>
#include <limits>
#include <random>
#include <type_traits>

#include "spb/lwa4d.hpp"
#include "spb/quaternion.hpp"
#include "spb/workspace_controller.hpp"
#include "target_test.hpp"

namespace {

using Scalar = SPB_SCALAR;
using Chain = spb::Chain<spb::kLwa4dDofs, Scalar>;
using JointVector = Chain::JointVector;
using Controller = spb::WorkspaceController<spb::kLwa4dDofs, Scalar>;
constexpr bool kFloat = std::is_same_v<Scalar, float>;

JointVector random_phi(std::mt19937& rng) {
  std::uniform_real_distribution<double> d(-1.0, 1.0);
  JointVector phi = spb::lwa4d_nominal<Scalar>();
  for (int i = 0; i < spb::kLwa4dDofs; ++i) phi(i) += static_cast<Scalar>(0.8 * d(rng));
  return phi;
}

}  // namespace

TEST(ControlOnTarget, JacobianIsTheDerivativeOfForwardKinematics) {
  const Chain chain = spb::lwa4d_chain<Scalar>();
  std::mt19937 rng(42U);
  const Scalar h = kFloat ? Scalar(1e-2) : Scalar(1e-6);
  const double tol = kFloat ? 2e-3 : 1e-8;
  for (int c = 0; c < spb::target_test::kPropertyCases; ++c) {
    const JointVector phi = random_phi(rng);
    const Chain::Jacobian j = chain.jacobian(phi);
    for (int i = 0; i < spb::kLwa4dDofs; ++i) {
      JointVector plus = phi;
      JointVector minus = phi;
      plus(i) += h;
      minus(i) -= h;
      const spb::Pose<Scalar> a = chain.forward_kinematics(minus);
      const spb::Pose<Scalar> b = chain.forward_kinematics(plus);
      const Eigen::Matrix<Scalar, 3, 1> v = (b.x - a.x) / (Scalar(2) * h);
      const Eigen::Matrix<Scalar, 3, 1> w = spb::rotation_vector<Scalar>(b.q * a.q.conjugate()) / (Scalar(2) * h);
      EXPECT_LE(static_cast<double>((v - j.col(i).head<3>()).norm()), tol) << "case " << c << " joint " << i;
      EXPECT_LE(static_cast<double>((w - j.col(i).tail<3>()).norm()), tol) << "case " << c << " joint " << i;
    }
  }
}

TEST(ControlOnTarget, PseudoInverseInvertsAWellConditionedJacobian) {
  const Chain chain = spb::lwa4d_chain<Scalar>();
  spb::DampedPseudoInverse<spb::kLwa4dDofs, Scalar> pinv;
  std::mt19937 rng(43U);
  int checked = 0;
  for (int c = 0; c < spb::target_test::kPropertyCases; ++c) {
    const Chain::Jacobian j = chain.jacobian(random_phi(rng));
    ASSERT_TRUE(pinv.compute(j, Scalar(0.01)).ok()) << "case " << c;
    if (pinv.damped()) continue;
    ++checked;
    const Eigen::Matrix<Scalar, 6, 6> identity = j * pinv.matrix();
    const double err = static_cast<double>((identity - Eigen::Matrix<Scalar, 6, 6>::Identity()).norm());
    EXPECT_LE(err, kFloat ? 5e-3 : 1e-9) << "case " << c << " smallest s " << pinv.singular_values()(5);
  }
  EXPECT_GT(checked, spb::target_test::kPropertyCases / 2);
}

TEST(ControlOnTarget, NullSpaceTermPullsTowardNominalWithoutMovingTheTool) {
  const Chain chain = spb::lwa4d_chain<Scalar>();
  Controller controller(chain);
  spb::WorkspaceControllerConfig<Scalar> config;
  config.k_phi = Scalar(1);
  spb::JointLimits<spb::kLwa4dDofs, Scalar> wide;
  wide.lower.setConstant(Scalar(-10));
  wide.upper.setConstant(Scalar(10));
  wide.velocity.setConstant(Scalar(100));
  ASSERT_TRUE(controller.configure(config, wide, spb::lwa4d_nominal<Scalar>()).ok());
  std::mt19937 rng(44U);
  for (int c = 0; c < spb::target_test::kPropertyCases; ++c) {
    const JointVector phi = random_phi(rng);
    Controller::Command command;
    ASSERT_TRUE(controller.step(spb::hold_reference(chain.forward_kinematics(phi)), phi, command).ok()) << "case " << c;
    if (command.damped) continue;
    const Chain::Jacobian j = chain.jacobian(phi);
    const double tool_speed = static_cast<double>((j * command.velocity).norm());
    const JointVector dphi = phi - spb::lwa4d_nominal<Scalar>();
    EXPECT_LE(tool_speed, kFloat ? 2e-3 : 1e-9) << "case " << c;
    EXPECT_LE(static_cast<double>(command.velocity.dot(dphi)), 0.0) << "case " << c;
  }
}

TEST(ControlOnTarget, NonFiniteInputIsAnErrorWithZeroCommand) {
  const Chain chain = spb::lwa4d_chain<Scalar>();
  Controller controller(chain);
  ASSERT_TRUE(controller.configure({}, spb::lwa4d_limits<Scalar>(), spb::lwa4d_nominal<Scalar>()).ok());
  JointVector phi = spb::lwa4d_nominal<Scalar>();
  spb::Sample<Scalar> ref = spb::hold_reference(chain.forward_kinematics(phi));
  phi(3) = std::numeric_limits<Scalar>::quiet_NaN();
  Controller::Command command;
  command.velocity.setOnes();
  EXPECT_EQ(controller.step(ref, phi, command).error(), spb::Error::NonFinite);
  EXPECT_EQ(static_cast<double>(command.velocity.norm()), 0.0);
  phi = spb::lwa4d_nominal<Scalar>();
  ref.q.coeffs() *= Scalar(2);
  EXPECT_EQ(controller.step(ref, phi, command).error(), spb::Error::NotUnitQuaternion);
}
