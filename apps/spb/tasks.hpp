#pragma once
// Built-in tasks of `spb sim` for the LWA4D (poses of the flange, see spb/lwa4d.hpp), and the
// start configuration that puts the flange on a task's first waypoint.
//   screw: approach, align, insert, then turn 240 degrees about a vertical screw axis that is
//          offset 5 cm from the flange axis (as the paper's Fig. 8: the whole arm must move,
//          not only joint 7) while advancing along it.
//   fig5:  the paper's Fig. 5 orientations with the small translation loop of
//          examples/fig5.csv, at half its speed (4 s apart, 1 s blends): at 2 s spacing the
//          LWA4D's 0.42-0.44 rad/s joints 1-5 cannot follow and the command is velocity-scaled.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "spb/chain.hpp"
#include "spb/lwa4d.hpp"
#include "spb/result.hpp"
#include "spb/trajectory.hpp"

namespace spb::app {

using Lwa4dVector = Eigen::Matrix<double, kLwa4dDofs, 1>;

/// Names accepted by builtin_task(), for help texts.
inline constexpr const char* kBuiltinTaskNames = "screw, fig5";

/// Waypoints of the screwing task (see the file comment).
std::vector<Waypoint<double>> screw_task();

/// Waypoints of the paper's Fig. 5 orientations (see the file comment).
std::vector<Waypoint<double>> fig5_task();

/// The waypoints of the built-in task `name`; false when there is no such task.
bool builtin_task(const std::string& name, std::vector<Waypoint<double>>& out);

/// The trajectory type of spb sim and spb run (instantiated in spb_core).
using TaskTrajectory = Trajectory<kDefaultTrajectoryCapacity, double>;

/// Cycle rate of spb sim and spb run (Hz).
inline constexpr double kTaskRate = 1000.0;
/// Most cycles of spb sim and spb run (1e6 s at kTaskRate).
inline constexpr std::int64_t kMaxTaskCycles = 1'000'000'000;

/// Generates `trajectory` with `profile` from the built-in task `task` when it is not empty,
/// else from the timed waypoint file `path`, and checks that it can be run for kMaxTaskCycles
/// at most. Returns -1 on success, or exit status 2 after printing one line on stderr
/// ("spb COMMAND: ..." or "FILE:LINE: ...").
int load_task_or_file(const char* command, const std::string& task, const std::string& path,
                      TaskTrajectory& trajectory, BlendProfile profile = BlendProfile::Parabolic);

/// The blend profile named by a --profile value ("parabolic" or "c2"); false for any other.
bool parse_blend_profile(const std::string& name, BlendProfile& profile);

/// Result of find_start_configuration().
struct StartConfiguration {
  Pose<double> target;                    ///< the flange pose sought (the first waypoint's)
  Lwa4dVector phi = Lwa4dVector::Zero();  ///< joint angles (rad)
  double position_error = 0.0;            ///< remaining |x - x_target| (m)
  double orientation_error = 0.0;         ///< remaining rotation angle to the target (rad)
  double settle_time = 0.0;               ///< simulated time the controller took (s)
};

/// Joint angles whose flange pose is `target`: spb::inverse_kinematics() from `nominal` with
/// the null space toward it, the LWA4D limits, and the workspace controller's default gains at
/// its 1 kHz period (the iterates of that controller on a stationary reference) for at most
/// `max_time` s of that time. Errors: NonFinite, NotUnitQuaternion; a target out of reach is
/// not an error: the result then reports the remaining error.
Status find_start_configuration(const Chain<kLwa4dDofs, double>& chain, const Pose<double>& target,
                                const Lwa4dVector& nominal, StartConfiguration& out,
                                double max_time = 30.0);

/// The start configuration of `trajectory`: find_start_configuration() toward its first
/// waypoint from the LWA4D's nominal configuration. Returns -1, or exit status 1 after one line
/// on stderr ("spb COMMAND: no start configuration: ..."); warns on stderr when the waypoint
/// is not reached exactly (the result is then the closest configuration found).
int start_configuration_of(const char* command, const TaskTrajectory& trajectory, StartConfiguration& out);
/// start_configuration_of() toward the pose of `first` (a streamed path's first waypoint).
int start_configuration_of(const char* command, const Waypoint<double>& first, StartConfiguration& out);

}  // namespace spb::app
