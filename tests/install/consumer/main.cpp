// Links against the installed spb. The body of example() is the README's 20-line API example,
// kept verbatim so the README cannot drift from the API.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include <array>
#include "spb/trajectory.hpp"

namespace {

double g_max_omega = 0.0;

void example() {
std::array<spb::Waypoint<double>, 3> w{{
    {0.0, 0.5, {0.45, 0.0, 0.55}, Eigen::Quaterniond::Identity()},
    {2.0, 0.5, {0.45, 0.1, 0.55}, Eigen::Quaterniond(Eigen::AngleAxisd(0.8, Eigen::Vector3d::UnitZ()))},
    {4.0, 0.5, {0.40, 0.1, 0.60}, Eigen::Quaterniond(Eigen::AngleAxisd(0.8, Eigen::Vector3d::UnitX()))},
}};
static spb::Trajectory<64, double> trajectory;      // fixed capacity: no heap
if (spb::Status s = trajectory.generate(w); !s.ok()) {
  std::printf("waypoint %d: %s\n", s.index(), spb::to_string(s.error()));
  return;
}
spb::TrajectoryCursor cursor;                        // O(1) per cycle while time advances
for (double t = 0.0; t <= trajectory.end_time(); t += 0.001) {
  const spb::Sample<double> ref = trajectory.sample(t, cursor);
  // ref.x, ref.q: pose; ref.v, ref.omega: twist (world frame); ref.a, ref.alpha: acceleration
  g_max_omega = std::max(g_max_omega, ref.omega.norm());
}
}

}  // namespace

int main() {
  example();
  // 0.8 rad about z in 2 s, then a turn to 0.8 rad about x: a real, bounded angular speed.
  const bool ok = std::isfinite(g_max_omega) && g_max_omega > 0.4 && g_max_omega < 2.0;
  std::printf("consumer: max |omega| = %.6f rad/s %s\n", g_max_omega, ok ? "ok" : "WRONG");
  return ok ? 0 : 1;
}
