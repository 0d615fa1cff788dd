// Seeded random property tests of the C2 profile: 10,000 random trajectories in double and
// 1,000 in float (trajectory_random.hpp, the same generator as the parabolic ones), each put
// through every check of trajectory_checks.hpp: one random point per piece for the numeric
// derivatives (omega, alpha, angular jerk, v, a, jerk), every region boundary and blend
// middle for continuity (pose and twist over 1e-9 s; alpha and a over 1 us and 0.1 us, where
// the change must stay below max|jerk| times the step), and one random point per linear
// region against the parabolic profile built from the same waypoints.
#include "trajectory_random.hpp"

namespace spb::test {
namespace {

TEST(TrajectoryC2Property, TenThousandRandomTrajectoriesDouble) {
  run_random_trajectories<kDefaultTrajectoryCapacity, double>(10000, 20261216u, "C2, double, 10000 trajectories",
                                                              BlendProfile::C2);
}

TEST(TrajectoryC2Property, ThousandRandomTrajectoriesFloat) {
  run_random_trajectories<kDefaultTrajectoryCapacity, float>(1000, 4343u, "C2, float, 1000 trajectories",
                                                             BlendProfile::C2);
}

}  // namespace
}  // namespace spb::test
