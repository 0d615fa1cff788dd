// Seeded random property tests of the parabolic profile: 10,000 random trajectories in double
// and 1,000 in float (trajectory_random.hpp), each put through every check of
// trajectory_checks.hpp with one random point per piece for the numeric derivatives. Float
// tolerances (Tolerances<float>): |q| within 1e-6, continuity checked over 2.5e-4 s steps with
// 2e-5 slack, derivatives within 2e-2 relative beyond a round-off floor of 1e-4/tb_min
// (omega), 1e-4/tb_min^2 (alpha) and 1e-4/tb_min^3 (angular jerk).
#include "trajectory_random.hpp"

namespace spb::test {
namespace {

TEST(TrajectoryProperty, TenThousandRandomTrajectoriesDouble) {
  run_random_trajectories<kDefaultTrajectoryCapacity, double>(10000, 20261214u, "double, 10000 trajectories");
}

TEST(TrajectoryProperty, ThousandRandomTrajectoriesFloat) {
  run_random_trajectories<kDefaultTrajectoryCapacity, float>(1000, 4242u, "float, 1000 trajectories");
}

}  // namespace
}  // namespace spb::test
