// Links against the installed spb: generates a trajectory and checks one sample.
#include <array>
#include <cmath>
#include <cstdio>

#include "spb/trajectory.hpp"

int main() {
  std::array<spb::Waypoint<double>, 3> w{};
  for (int i = 0; i < 3; ++i) {
    w[static_cast<std::size_t>(i)].t = 2.0 * i;
    w[static_cast<std::size_t>(i)].tb = 0.5;
    w[static_cast<std::size_t>(i)].x = Eigen::Vector3d(0.1 * i, 0.0, 0.5);
    w[static_cast<std::size_t>(i)].q = Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * i, Eigen::Vector3d::UnitZ()));
  }
  spb::Trajectory<spb::kDefaultTrajectoryCapacity, double> trajectory;
  if (const spb::Status s = trajectory.generate(w); !s.ok()) {
    std::printf("generate failed: %s\n", spb::to_string(s.error()));
    return 1;
  }
  const spb::Sample<double> mid = trajectory.sample(2.0);
  const bool ok = std::abs(mid.q.norm() - 1.0) < 1e-12 && mid.omega.allFinite() && mid.omega.z() > 0.0;
  std::printf("consumer: sample at t=2: omega_z=%.6f %s\n", mid.omega.z(), ok ? "ok" : "WRONG");
  return ok ? 0 : 1;
}
