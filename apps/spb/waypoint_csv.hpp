#pragma once
// Reading waypoint files (CSV) for the spb program. Format: a header line naming the columns
// t,tb,x,y,z,qw,qx,qy,qz in any order (t and tb may be absent when timing comes from limits),
// then one waypoint per line. Lines starting with '#' are comments; blank lines are skipped.
// Units: seconds, metres; quaternion qw,qx,qy,qz (Hamilton, tool in world). A UTF-8 byte
// order mark at the start is skipped. Bounds: kMaxWaypointFileBytes, kMaxWaypointLineBytes,
// |t| and tb up to kMaxWaypointTime, |x|, |y|, |z| up to kMaxWaypointPosition.

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "spb/trajectory.hpp"

namespace spb::app {

/// Largest waypoint file read (bytes).
inline constexpr std::size_t kMaxWaypointFileBytes = std::size_t{16} << 20;
/// Longest line of a waypoint file (bytes, without the newline).
inline constexpr std::size_t kMaxWaypointLineBytes = 4096;
/// Largest |t| and tb accepted (s, about 32 years).
inline constexpr double kMaxWaypointTime = 1e9;
/// Largest |x|, |y|, |z| accepted (m).
inline constexpr double kMaxWaypointPosition = 1e6;

/// Number of motion limits, and how many of them timing needs (the jerk ones only the C2 profile).
inline constexpr int kLimitCount = 6;
inline constexpr int kRequiredLimits = 4;
/// Names of the motion limits, in the order of MotionLimits (speed, acceleration, angular
/// speed, angular acceleration, jerk, angular jerk): the keys of a "# limits:" line and,
/// after "--", the options.
inline constexpr const char* kLimitNames[kLimitCount] = {"max-speed",         "max-accel", "max-angular-speed",
                                                         "max-angular-accel", "max-jerk",  "max-angular-jerk"};
/// Range of an accepted limit value (SI units: m/s, m/s^2, rad/s, rad/s^2).
inline constexpr double kMinLimit = 1e-6;
inline constexpr double kMaxLimit = 1e6;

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

/// A problem with an input file, reported as "path:line: message" (the path made printable).
struct InputError {
  std::string path;
  int line = 0;  ///< 1-based, 0 when no line applies
  std::string message;
  [[nodiscard]] std::string to_string() const;
};

/// Reads and checks the syntax of a waypoint file. Returns true on success; on failure fills
/// `error` (the trajectory's own validation comes later, see describe_status). Refuses
/// directories and devices, files over kMaxWaypointFileBytes and lines over
/// kMaxWaypointLineBytes.
bool read_waypoint_csv(const std::string& path, WaypointFile& out, InputError& error);

/// read_waypoint_csv() on the contents `text` of the file `path`.
bool parse_waypoint_csv(std::string_view text, const std::string& path, WaypointFile& out, InputError& error);

/// Fills the limits that are NaN from the file's "# limits: key=value ..." comment lines
/// (keys kLimitNames, values within [kMinLimit, kMaxLimit]); false with `error` when a line
/// is malformed.
bool limits_from_comments(const WaypointFile& file, double (&limits)[kLimitCount], InputError& error);

/// Turns a trajectory validation failure into an InputError naming the file line.
InputError describe_status(const WaypointFile& file, const Status& status);

}  // namespace spb::app
