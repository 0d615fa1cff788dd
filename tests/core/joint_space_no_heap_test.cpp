// No heap in the joint-space calls: inverse kinematics, planning and sampling a joint move, and
// retiming a path (double and float), counted by the allocation hooks and guarded by Eigen's
// runtime no-malloc check.

#include <gtest/gtest.h>

#include <array>

#include "alloc_counter.hpp"
#include "spb/inverse_kinematics.hpp"
#include "spb/joint_move.hpp"
#include "spb/joint_retiming.hpp"
#include "spb/lwa4d.hpp"

namespace {

template <class Scalar>
void run_calls() {
  using Vector7 = Eigen::Matrix<Scalar, 7, 1>;
  const auto chain = spb::lwa4d_chain<Scalar>();
  const auto limits = spb::lwa4d_limits<Scalar>();
  const Vector7 nominal = spb::lwa4d_nominal<Scalar>();
  std::array<spb::Waypoint<Scalar>, 3> w;
  for (int i = 0; i < 3; ++i) {
    Vector7 phi = nominal;
    phi(0) += Scalar(0.2) * Scalar(i);
    phi(3) -= Scalar(0.1) * Scalar(i);
    const spb::Pose<Scalar> p = chain.forward_kinematics(phi);
    w[static_cast<std::size_t>(i)] = {Scalar(i), Scalar(0.4), p.x, p.q};
  }
  static spb::JointRetiming<spb::kDefaultTrajectoryCapacity, 7, Scalar> retiming;
  std::array<spb::Waypoint<Scalar>, 3> out;
  spb::InverseKinematicsSolution<7, Scalar> ik;
  spb::JointMove<7, Scalar> move;
  Scalar sum(0);
  spb::test::AllocationCounter allocations;
  Eigen::internal::set_is_malloc_allowed(false);
  spb::Pose<Scalar> target;
  target.x = w[0].x;
  target.q = w[0].q;
  EXPECT_TRUE(spb::inverse_kinematics(chain, target, nominal, nominal, limits, {}, ik).ok());
  EXPECT_TRUE(move.plan(limits.lower * Scalar(0.5), ik.phi, limits, spb::lwa4d_move_acceleration_limits<Scalar>(),
                        spb::lwa4d_move_jerk_limits<Scalar>())
                  .ok());
  for (int k = 0; k < 1000; ++k) sum += move.sample(move.duration() * Scalar(k) / Scalar(1000)).velocity.sum();
  EXPECT_TRUE(
      retiming.retime(chain, w, ik.phi, limits, spb::lwa4d_move_acceleration_limits<Scalar>(), {}, out).ok());
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(allocations.count(), 0u);
  EXPECT_TRUE(ik.converged);
  EXPECT_TRUE(std::isfinite(sum));
}

TEST(JointSpaceNoHeap, DoubleCallsAllocateNothing) { run_calls<double>(); }
TEST(JointSpaceNoHeap, FloatCallsAllocateNothing) { run_calls<float>(); }

}  // namespace
