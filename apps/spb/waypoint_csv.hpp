#pragma once
// Reading waypoint files (CSV) for the spb program. Format: a header line naming the columns
// t,tb,x,y,z,qw,qx,qy,qz in any order (t and tb may be absent when timing comes from limits),
// then one waypoint per line. Lines starting with '#' are comments; blank lines are skipped.
// Units: seconds, metres; quaternion qw,qx,qy,qz (Hamilton, tool in world).

#include <string>
#include <vector>

#include "spb/trajectory.hpp"

namespace spb::app {

/// A comment line of the file, kept for directives such as "# limits: ...".
struct CsvComment {
  int line = 0;      ///< 1-based line number
  std::string text;  ///< text after '#', leading blanks removed
};

/// The contents of a waypoint file.
struct WaypointFile {
  std::string path;
  std::vector<Waypoint<double>> waypoints;
  std::vector<int> lines;  ///< 1-based source line of each waypoint
  bool has_times = false;  ///< the file has both t and tb columns
  std::vector<CsvComment> comments;
};

/// A problem with an input file, reported as "path:line: message".
struct InputError {
  std::string path;
  int line = 0;  ///< 1-based, 0 when no line applies
  std::string message;
  [[nodiscard]] std::string to_string() const;
};

/// Reads and checks the syntax of a waypoint file. Returns true on success; on failure fills
/// `error` (the trajectory's own validation comes later, see describe_status).
bool read_waypoint_csv(const std::string& path, WaypointFile& out, InputError& error);

/// Turns a trajectory validation failure into an InputError naming the file line.
InputError describe_status(const WaypointFile& file, const Status& status);

}  // namespace spb::app
