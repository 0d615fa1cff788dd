#pragma once
// The CSV that `spb run --log` writes (one line per executed cycle) and `spb plot` reads.

#include <cstddef>

namespace spb::app {

/// The header line of a run log. Columns: cycle number; t, time since the start of the run
/// (s); release jitter and the tracking cycle's execution time (us; execution 0 during a
/// --move-to-start move); TrackingState; measured joint angles (rad); joint velocity commands
/// (rad/s); reference flange position (m) and orientation qw,qx,qy,qz (all zero, qw 1, during a
/// move); tracking error (m, rad); trajectory clock time tau (s); speed factor; limiting joint
/// (1-7, 0 none).
inline constexpr const char* kRunLogHeader =
    "cycle,t,jitter_us,compute_us,state,phi1,phi2,phi3,phi4,phi5,phi6,phi7,cmd1,cmd2,cmd3,cmd4,cmd5,"
    "cmd6,cmd7,x,y,z,qw,qx,qy,qz,position_error,orientation_error,tau,sigma,limiting_joint\n";

/// Number of columns of a run log line.
inline constexpr std::size_t kRunLogColumns = 31;

}  // namespace spb::app
