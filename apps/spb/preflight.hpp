#pragma once
// The pre-flight run behind spb check (and the verification of spb plan --robot): the tracking
// cycle on the kinematic LWA4D over a trajectory (sim_loop.hpp), observed cycle by cycle by a
// PathCheck (spb/path_check.hpp).

#include <cstdio>
#include <memory>

#include "spb/path_check.hpp"
#include "spb/sim_loop.hpp"
#include "spb/tasks.hpp"

namespace spb::app {

/// What a pre-flight run found.
struct Preflight {
  std::unique_ptr<PathCheck<kLwa4dDofs, double>> check;  ///< the joints' needs, margins, singular values
  StartConfiguration start;      ///< the configuration at the first waypoint
  SimLoopResult run;             ///< how the tracking cycle's run ended
  bool start_reached = false;    ///< the start pose is reached (1e-4 m and rad)
  bool completed = false;        ///< the run followed the path to its end
  double min_sigma = 1.0;        ///< smallest speed factor of the run after its first ramp up
  double min_sigma_tau = 0.0;    ///< path time of min_sigma (s)
  int min_sigma_joint = -1;      ///< the joint that limited it there (-1: none)
  double max_position_error = 0.0;     ///< largest tracking error while running (m)
  double max_orientation_error = 0.0;  ///< ditto (rad)
  double s_min = 0.0;            ///< the controller's damping threshold

  /// Start reached, path followed to its end and no problem found.
  [[nodiscard]] bool feasible() const noexcept {
    return start_reached && completed && check && check->first_problem().problem == PathProblem::None;
  }
};

/// Header of the rows run_preflight() writes to `csv`.
inline constexpr const char* kPreflightCsvHeader =
    "t,tau,sigma,v1,v2,v3,v4,v5,v6,v7,a1,a2,a3,a4,a5,a6,a7,m1,m2,m3,m4,m5,m6,m7,min_singular\n";

/// Runs the pre-flight of `trajectory` (min_singular: PathCheckConfig::min_singular_value).
/// With `csv`, writes one row per cycle on the path (kPreflightCsvHeader: simulated time and
/// path time (s), the speed factor, each joint's velocity and acceleration need at the path's
/// timing as a share of its limit, its distance to the nearer position limit (rad), and the
/// smallest singular value). Returns -1, or an exit status after one line on stderr ("spb
/// COMMAND: ...").
int run_preflight(const char* command, const TaskTrajectory& trajectory, double min_singular, Preflight& out,
                  std::FILE* csv = nullptr);

}  // namespace spb::app
