#pragma once
// Plots of the spb program (spb sim --out, spb check --out, spb plot): the C++ side writes
// data files and a gnuplot script next to them, then runs gnuplot on the script. The drawing
// helpers here write the figures the three commands share, in one style: the same colour for a
// joint (or an axis x, y, z) in every figure, reference as a line and actual as markers of the
// same colour, keys outside the data, axis units scaled to the values (unit_for()).

#include <cstdio>
#include <string>
#include <vector>

#include "spb/chain.hpp"
#include "spb/joint_limits.hpp"
#include "spb/lwa4d.hpp"
#include "spb/tasks.hpp"

namespace spb::app {

/// `s` quoted for /bin/sh.
std::string shell_quote(const std::string& s);

/// `text` as the contents of a gnuplot single-quoted string: printable, and ' doubled (the
/// only escape inside such a string, gnuplot manual "Strings").
std::string gnuplot_text(const std::string& text);

/// True when a gnuplot program is on the PATH.
bool gnuplot_available();

/// Runs gnuplot on DIR/SCRIPT in DIR. Returns true, or false after one line on stderr
/// ("spb COMMAND: gnuplot failed ...").
bool run_gnuplot(const char* command, const std::string& dir, const std::string& script);

/// The quantity an axis shows, for unit_for().
enum class Quantity { Length, Angle, Time, Speed, AngularSpeed };

/// A unit to show values in: shown value = SI value (m, rad, s) * scale.
struct AxisUnit {
  double scale = 1.0;
  const char* name = "";  ///< "m", "mm", "µm", "rad", "mrad", "s", "ms", "µs", "mm/s", ... (UTF-8)
};

/// The unit in which magnitudes up to `largest` (SI unit: m, rad, s, m/s, rad/s) read as numbers from 1 to
/// 1000: the SI unit from 1 up, milli from 1e-3, micro below; the SI unit when `largest` is 0,
/// negative or not finite.
AxisUnit unit_for(Quantity quantity, double largest);

/// One figure's frame: the script it goes to, the name in its title (a task or file name,
/// already gnuplot_text()) and the unit of its time axis.
struct Figure {
  std::FILE* gp = nullptr;
  std::string name;
  AxisUnit time{1.0, "s"};
  std::string time_label = "t";  ///< the time axis' name, e.g. "t" or "path time"
};

/// Starts a figure: resets gnuplot's settings to the shared style and opens PNG `png` of
/// width x height pixels.
void begin_figure(const Figure& f, const char* png, int width, int height);

/// Columns (1-based, as gnuplot's `using`) of a data file.
struct DataColumns {
  std::string file;  ///< data file name in the script's folder
  int t = 1;         ///< time (s)
  int every = 1;     ///< markers (actual values) on every this many rows
};

/// The tool path in space: the reference (line, column `ref` = x, then y and z) and, when
/// `actual` > 0, the actual position (markers) from `path`, and at each row of `frames` (from
/// write_frames()) a small frame of the orientation there: x red, y green, z blue. `length`:
/// unit of the axes; `frames_note`: what the frames mark (e.g. "at the waypoints"); the
/// frames are numbered from 1. The axes span one cube around the box lo..hi (m), so that a
/// path in a plane keeps readable ticks at equal scales.
void plot_path_3d(const Figure& f, const DataColumns& path, int ref, int actual, const std::string& frames,
                  const AxisUnit& length, const std::string& frames_note, const Eigen::Vector3d& lo,
                  const Eigen::Vector3d& hi);

/// Writes one row per pose to `out` for plot_path_3d(): x,y,z (m) and the tool's x, y and z
/// axes in world coordinates, each 8 % of the largest side of the path's box lo..hi (m) long,
/// at least 5 mm.
void write_frames(std::FILE* out, const std::vector<Pose<double>>& poses, const Eigen::Vector3d& lo,
                  const Eigen::Vector3d& hi);

/// The poses of the waypoints of `trajectory`, with the box lo..hi (m) grown to hold them.
std::vector<Pose<double>> waypoint_poses(const TaskTrajectory& trajectory, Eigen::Vector3d& lo, Eigen::Vector3d& hi);

/// Reference against actual, one panel per component (`count` of 3 or 4, named `names`):
/// reference (columns ref..) as lines, actual (actual..) as markers of the same colour. With
/// 4 components (a quaternion qw,qx,qy,qz) the actual one is drawn with the sign that puts it
/// on the reference's side.
void plot_tracking(const Figure& f, const DataColumns& d, const char* png, const std::string& what, int count,
                   const char* const* names, int ref, int actual, const AxisUnit& unit);

/// plot_tracking() of the flange position x, y, z to position.png.
void plot_position_tracking(const Figure& f, const DataColumns& d, int ref, int actual, const AxisUnit& length);

/// Tracking error: position (column `position`, m) and orientation (`orientation`, rad) in two
/// panels, in the units given.
void plot_tracking_error(const Figure& f, const DataColumns& d, int position, int orientation,
                         const AxisUnit& length, const AxisUnit& angle);

/// Joint positions (columns phi..phi+6, rad), one panel per joint, with its position limits as
/// dashed lines.
void plot_joint_positions(const Figure& f, const DataColumns& d, int phi, const JointLimits<kLwa4dDofs, double>& limits);

/// Each joint's `quantity` ("velocity", "acceleration"; columns first..first+6) as a share of
/// its limit in %, to `png`: the value times factor[i] (100 / limit for a value in SI units, 100
/// for a share), with 100 % (and with `signed_values` -100 %) as dashed lines.
void plot_joint_share(const Figure& f, const DataColumns& d, const char* png, int first,
                      const double (&factor)[kLwa4dDofs], bool signed_values, const char* quantity,
                      const std::string& what);

/// The smallest singular value of the Jacobian (column `column`) with the damping threshold
/// s_min as a dashed line.
void plot_singular_value(const Figure& f, const DataColumns& d, int column, double s_min);

/// The speed factor sigma (column `sigma`) and, when `limiting` > 0, the joint that limits it
/// (column `limiting`, 1-7, 0 none) in a panel below (pass 0 when no joint ever limited it: no
/// empty panel). `note` ends the title.
void plot_speed_factor(const Figure& f, const DataColumns& d, int sigma, int limiting, const std::string& note);

/// Renders DIR/SCRIPT: when gnuplot is missing, one line on stderr ("spb COMMAND: gnuplot not
/// found, ... (apt-get install gnuplot-nox) ...") and false; else run_gnuplot().
bool render(const char* command, const std::string& dir, const std::string& script);

/// For commands whose pictures come with a report (spb sim, spb check): when gnuplot is
/// missing, one note on stdout naming the fix and the script written, and true; else
/// run_gnuplot().
bool render_if_available(const char* command, const std::string& dir, const std::string& script);

}  // namespace spb::app
