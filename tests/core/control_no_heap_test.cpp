// No heap in the control step and in the tracking cycle: many cycles of trajectory sampling,
// forward kinematics, Jacobian, damped pseudo-inverse and limits, and of TrackingCycle::update
// through a pause, a resume and a stop (double and float), counted by the allocation hooks and
// guarded by Eigen's runtime no-malloc check.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <array>

#include "alloc_counter.hpp"
#include "spb/lwa4d.hpp"
#include "spb/tracking_cycle.hpp"
#include "spb/trajectory.hpp"
#include "spb/workspace_controller.hpp"

namespace {

// Three waypoints 1 s apart (0.4 s blends) from pose p0: steps of 5 cm in x and -3 cm in z,
// each turned `turn` rad further about z.
template <class Scalar>
std::array<spb::Waypoint<Scalar>, 3> three_waypoints(const spb::Pose<Scalar>& p0, Scalar turn) {
  std::array<spb::Waypoint<Scalar>, 3> w;
  for (int i = 0; i < 3; ++i) {
    auto& wp = w[static_cast<std::size_t>(i)];
    wp.t = Scalar(i);
    wp.tb = Scalar(0.4);
    wp.x = p0.x + Eigen::Matrix<Scalar, 3, 1>(Scalar(0.05) * Scalar(i), Scalar(0), Scalar(-0.03) * Scalar(i));
    wp.q = Eigen::Quaternion<Scalar>(Eigen::AngleAxis<Scalar>(turn * Scalar(i), Eigen::Matrix<Scalar, 3, 1>::UnitZ())) * p0.q;
  }
  return w;
}

template <class Scalar>
void run_cycles() {
  using Vector7 = Eigen::Matrix<Scalar, 7, 1>;
  const auto chain = spb::lwa4d_chain<Scalar>();
  spb::WorkspaceController<7, Scalar> controller(chain);
  ASSERT_TRUE(controller.configure({}, spb::lwa4d_limits<Scalar>(), spb::lwa4d_nominal<Scalar>()).ok());
  Vector7 phi = spb::lwa4d_nominal<Scalar>();
  const spb::Pose<Scalar> p0 = chain.forward_kinematics(phi);
  const std::array<spb::Waypoint<Scalar>, 3> w = three_waypoints(p0, Scalar(0.3));
  spb::Trajectory<8, Scalar> trajectory;
  ASSERT_TRUE(trajectory.generate(w).ok());
  spb::TrajectoryCursor cursor;
  typename spb::WorkspaceController<7, Scalar>::Command cmd;
  spb::test::AllocationCounter allocations;
  Eigen::internal::set_is_malloc_allowed(false);
  int failures = 0;
  for (int k = 0; k < 3000; ++k) {
    const Scalar t = Scalar(k) * Scalar(0.001);
    const spb::Sample<Scalar> ref = trajectory.sample(t, cursor);
    if (!controller.step(ref, phi, cmd).ok()) ++failures;
    phi += cmd.velocity * Scalar(0.001);
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(allocations.count(), 0u);
  EXPECT_EQ(failures, 0);
  EXPECT_LT(cmd.position_error, Scalar(1e-3));
}

template <class Scalar>
void run_tracking_cycles() {
  using Vector7 = Eigen::Matrix<Scalar, 7, 1>;
  const auto chain = spb::lwa4d_chain<Scalar>();
  spb::TrackingCycle<7, Scalar> cycle(chain);
  ASSERT_TRUE(cycle.configure({}, {}, spb::lwa4d_limits<Scalar>(), spb::lwa4d_nominal<Scalar>()).ok());
  Vector7 phi = spb::lwa4d_nominal<Scalar>();
  const spb::Pose<Scalar> p0 = chain.forward_kinematics(phi);
  const std::array<spb::Waypoint<Scalar>, 3> w = three_waypoints(p0, Scalar(0));
  spb::Trajectory<spb::kDefaultTrajectoryCapacity, Scalar> trajectory;
  ASSERT_TRUE(trajectory.generate(w).ok());
  ASSERT_TRUE(cycle.start(trajectory).ok());
  spb::TrackingInput<7, Scalar> in;
  spb::TrackingOutput<7, Scalar> out;
  spb::test::AllocationCounter allocations;
  Eigen::internal::set_is_malloc_allowed(false);
  int k = 0;
  for (; k < 8000 && !out.disable; ++k) {
    in.position = phi;
    in.valid = true;
    in.stamp = std::chrono::milliseconds(k);
    in.cycle = static_cast<std::uint64_t>(k);
    in.command = k == 800 ? spb::OperatorCommand::Pause : k == 1500 ? spb::OperatorCommand::Resume
                 : k == 2500 ? spb::OperatorCommand::Stop : spb::OperatorCommand::None;
    cycle.update(in, out);
    phi += out.velocity * Scalar(0.001);
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(allocations.count(), 0u);
  EXPECT_TRUE(out.disable);
  EXPECT_EQ(out.reason, spb::StopReason::Request);
}

TEST(ControlNoHeap, DoubleControlStepAllocatesNothing) { run_cycles<double>(); }
TEST(ControlNoHeap, DoubleTrackingCycleAllocatesNothing) { run_tracking_cycles<double>(); }
TEST(ControlNoHeap, FloatTrackingCycleAllocatesNothing) { run_tracking_cycles<float>(); }
TEST(ControlNoHeap, FloatControlStepAllocatesNothing) { run_cycles<float>(); }

}  // namespace
