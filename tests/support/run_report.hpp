#pragma once
// What `spb run --move-to-start` reports of its move, and the command bounds in a
// `spb run --log` file: shared by the simulated-drive tests (tests/apps) and the vcan tests
// (tests/hil), which assert the same bounds. Test-only.

#include <array>
#include <cstddef>
#include <string>

namespace spb::test {

/// The "move to start: arrived after T s (or, spb run --move-to, "move: arrived ...") (planned P s); peak command velocity V % ...,
/// acceleration A % ..., jerk J % ..." line of spb run; NaN for what is missing.
struct MoveReport {
  std::string line;  ///< the whole line ("" when absent)
  bool arrived = false;
  double took = 0, planned = 0;             ///< s
  double velocity = 0, acceleration = 0, jerk = 0;  ///< peak shares of the limits (%)
};
MoveReport move_report(const std::string& out);

/// The largest joint velocity command of a run log as a share of `velocity` (rad/s), and the
/// largest change of command between logged cycles over the time between them (a skipped
/// release lengthens that step, as the drives' time) as a share of `acceleration` (rad/s^2).
/// `rows` is the number of logged cycles read.
struct CommandPeaks {
  double velocity = 0, acceleration = 0;
  std::size_t rows = 0;
};
CommandPeaks command_peaks(const std::string& log_path, const std::array<double, 7>& velocity,
                           const std::array<double, 7>& acceleration);
/// The same against a JointLimits (spb/joint_limits.hpp) of seven joints.
template <class Limits>
CommandPeaks command_peaks(const std::string& log_path, const Limits& limits) {
  std::array<double, 7> velocity{}, acceleration{};
  for (std::size_t i = 0; i < 7; ++i) {
    velocity[i] = static_cast<double>(limits.velocity(static_cast<int>(i)));
    acceleration[i] = static_cast<double>(limits.acceleration(static_cast<int>(i)));
  }
  return command_peaks(log_path, velocity, acceleration);
}

}  // namespace spb::test
