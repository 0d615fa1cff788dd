// Running gnuplot and the shared figures (see gnuplot.hpp).

#include "spb/gnuplot.hpp"

#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "spb/printable.hpp"

namespace spb::app {

std::string shell_quote(const std::string& s) {
  std::string r = "'";
  for (const char c : s) r += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return r + "'";
}

std::string gnuplot_text(const std::string& text) {
  std::string r;
  for (const char c : printable(text, kPathEchoBytes)) r += c == '\'' ? std::string("''") : std::string(1, c);
  return r;
}

bool gnuplot_available() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

bool run_gnuplot(const char* command, const std::string& dir, const std::string& script) {
  const std::string line = "cd -- " + shell_quote(dir) + " && gnuplot " + shell_quote(script) + " >/dev/null 2>&1";
  const int status = std::system(line.c_str());
  if (status != 0) {
    std::fprintf(stderr, "spb %s: gnuplot failed on %s (status %d); the data files are written\n", command,
                 in_quotes(dir + "/" + script, kPathEchoBytes).c_str(), WIFEXITED(status) ? WEXITSTATUS(status) : -1);
    return false;
  }
  return true;
}

bool render(const char* command, const std::string& dir, const std::string& script) {
  if (!gnuplot_available()) {
    std::fprintf(stderr,
                 "spb %s: gnuplot not found, no pictures drawn (apt-get install gnuplot-nox); the data files and %s "
                 "are written\n",
                 command, in_quotes(dir + "/" + script, kPathEchoBytes).c_str());
    return false;
  }
  return run_gnuplot(command, dir, script);
}

bool render_if_available(const char* command, const std::string& dir, const std::string& script) {
  if (!gnuplot_available()) {
    std::printf("  plots                gnuplot not found, no pictures (apt-get install gnuplot-nox); %s is written\n",
                printable(dir + "/" + script, kPathEchoBytes).c_str());
    return true;
  }
  return run_gnuplot(command, dir, script);
}

AxisUnit unit_for(Quantity quantity, double largest) {
  static constexpr const char* kNames[5][3] = {{"m", "mm", "µm"},
                                               {"rad", "mrad", "µrad"},
                                               {"s", "ms", "µs"},
                                               {"m/s", "mm/s", "µm/s"},
                                               {"rad/s", "mrad/s", "µrad/s"}};
  const auto& names = kNames[static_cast<int>(quantity)];
  if (!std::isfinite(largest) || largest <= 0.0 || largest >= 1.0) return {1.0, names[0]};
  if (largest >= 1e-3) return {1e3, names[1]};
  return {1e6, names[2]};
}

namespace {

// The shared colours: joints 1-7 are line types 1-7 (distinct on white, no yellow); the
// axes x, y, z are 11, 12, 13 (red, green, blue, as the frames' axes).
constexpr const char* kJointColours[kLwa4dDofs] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728",
                                                   "#9467bd", "#8c564b", "#e377c2"};
constexpr const char* kAxisColours[3] = {"#d62728", "#2ca02c", "#1f77b4"};
constexpr const char* kAxisNames[3] = {"x", "y", "z"};
constexpr const char* kLimitStyle = "dt 2 lw 2 lc rgb '#505050'";

// "($3*1000)": column c in the unit's scale.
std::string scaled(int column, double scale) {
  char buffer[48];
  if (scale == 1.0) {
    std::snprintf(buffer, sizeof buffer, "%d", column);
  } else {
    std::snprintf(buffer, sizeof buffer, "($%d*%.17g)", column, scale);
  }
  return buffer;
}

std::string time_axis(const Figure& f, const DataColumns& d) { return scaled(d.t, f.time.scale); }

void time_label(const Figure& f) { std::fprintf(f.gp, "set xlabel '%s (%s)'\n", f.time_label.c_str(), f.time.name); }

// Panels of a multiplot share fixed side margins, so their time axes line up.
void panel_margins(const Figure& f, int right) { std::fprintf(f.gp, "set lmargin 12\nset rmargin %d\n", right); }

}  // namespace

void begin_figure(const Figure& f, const char* png, int width, int height) {
  std::fprintf(f.gp,
               "reset\nset encoding utf8\nset datafile separator ','\n"
               "set terminal pngcairo size %d,%d noenhanced font 'sans,11'\nset output '%s'\n"
               "set grid\nset key below horizontal height 1.5\nset tics nomirror\nset autoscale xfix\n",
               width, height, png);
  for (int i = 0; i < kLwa4dDofs; ++i) std::fprintf(f.gp, "set linetype %d lc rgb '%s' lw 2 pt 7\n", i + 1, kJointColours[i]);
  for (int i = 0; i < 3; ++i) std::fprintf(f.gp, "set linetype %d lc rgb '%s' lw 2 pt 7\n", 11 + i, kAxisColours[i]);
  std::fputs("set linetype 14 lc rgb '#404040' lw 2 pt 7\n", f.gp);
}

std::vector<Pose<double>> waypoint_poses(const TaskTrajectory& trajectory, Eigen::Vector3d& lo, Eigen::Vector3d& hi) {
  std::vector<Pose<double>> poses;
  for (int i = 0; i < trajectory.size(); ++i) {
    Pose<double> p;
    p.x = trajectory.waypoint(i).x;
    p.q = trajectory.waypoint(i).q;
    poses.push_back(p);
    lo = lo.cwiseMin(p.x);
    hi = hi.cwiseMax(p.x);
  }
  return poses;
}

void write_frames(std::FILE* out, const std::vector<Pose<double>>& poses, const Eigen::Vector3d& lo,
                  const Eigen::Vector3d& hi) {
  const double axis_length = std::max(0.08 * (hi - lo).maxCoeff(), 0.005);
  std::fputs("x,y,z,xx,xy,xz,yx,yy,yz,zx,zy,zz\n", out);
  for (const Pose<double>& p : poses) {
    const Eigen::Matrix3d r = p.q.normalized().toRotationMatrix() * axis_length;
    std::fprintf(out, "%.9g,%.9g,%.9g", p.x.x(), p.x.y(), p.x.z());
    for (int axis = 0; axis < 3; ++axis) std::fprintf(out, ",%.9g,%.9g,%.9g", r(0, axis), r(1, axis), r(2, axis));
    std::fputc('\n', out);
  }
}

void plot_path_3d(const Figure& f, const DataColumns& path, int ref, int actual, const std::string& frames,
                  const AxisUnit& length, const std::string& frames_note, const Eigen::Vector3d& lo,
                  const Eigen::Vector3d& hi) {
  begin_figure(f, "path_3d.png", 1000, 900);
  const double s = length.scale;
  const Eigen::Vector3d centre = (lo + hi) / 2.0;
  const double half = std::max(0.6 * (hi - lo).maxCoeff(), 0.01);  // room for the frames
  const char* names[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    std::fprintf(f.gp, "set %srange [%.9g:%.9g]\n", names[a], (centre(a) - half) * s, (centre(a) + half) * s);
  }
  std::fprintf(f.gp,
               "set title '%s: tool path, orientation frames %s (x red, y green, z blue)'\n"
               "set view 62,35,1.0\nset view equal xyz\nset xyplane relative 0\n"
               "set xlabel 'x (%s)'\nset ylabel 'y (%s)'\nset zlabel 'z (%s)' rotate parallel\n"
               "set xtics offset 0,-0.5\nset key below horizontal\nset autoscale xfix\n",
               f.name.c_str(), frames_note.c_str(), length.name, length.name, length.name);
  std::fprintf(f.gp, "splot '%s' u %s:%s:%s w l lw 2 lc rgb '#404040' t 'reference'", path.file.c_str(),
               scaled(ref, s).c_str(), scaled(ref + 1, s).c_str(), scaled(ref + 2, s).c_str());
  if (actual > 0) {
    std::fprintf(f.gp, ", '%s' every %d u %s:%s:%s w p pt 7 ps 0.6 lc rgb '#404040' t 'actual'", path.file.c_str(),
                 path.every, scaled(actual, s).c_str(), scaled(actual + 1, s).c_str(), scaled(actual + 2, s).c_str());
  }
  for (int axis = 0; axis < 3; ++axis) {
    const int c = 4 + 3 * axis;
    std::fprintf(f.gp, ", '%s' skip 1 u %s:%s:%s:%s:%s:%s w vectors nohead lw 3 lc rgb '%s' t 'tool %s axis'",
                 frames.c_str(), scaled(1, s).c_str(), scaled(2, s).c_str(), scaled(3, s).c_str(),
                 scaled(c, s).c_str(), scaled(c + 1, s).c_str(), scaled(c + 2, s).c_str(), kAxisColours[axis],
                 kAxisNames[axis]);
  }
  std::fprintf(f.gp, ", '%s' skip 1 u %s:%s:%s:(sprintf('%%d', $0 + 1)) w labels offset 1.2,1.2 tc rgb '#202020' notitle\n",
               frames.c_str(), scaled(1, s).c_str(), scaled(2, s).c_str(), scaled(3, s).c_str());
}

void plot_tracking(const Figure& f, const DataColumns& d, const char* png, const std::string& what, int count,
                   const char* const* names, int ref, int actual, const AxisUnit& unit) {
  begin_figure(f, png, 1000, count > 3 ? 1100 : 900);
  std::fprintf(f.gp, "set multiplot layout %d,1 title '%s: %s, reference (line) and actual (dots)'\n", count,
               f.name.c_str(), what.c_str());
  panel_margins(f, 22);
  std::fprintf(f.gp, "set key outside right top vertical\n");
  for (int k = 0; k < count; ++k) {
    if (k == count - 1) time_label(f);
    const int lt = k < 3 ? 11 + k : 14;
    if (unit.name[0] != '\0') {
      std::fprintf(f.gp, "set ylabel '%s (%s)'\n", names[k], unit.name);
    } else {
      std::fprintf(f.gp, "set ylabel '%s'\n", names[k]);
    }
    std::string actual_value = scaled(actual + k, unit.scale);
    if (count == 4) {
      // A quaternion: q and -q are the same orientation; the actual one is drawn on the
      // reference's side (positive dot product), so that a sign flip is not read as an error.
      char flip[160];
      std::snprintf(flip, sizeof flip, "(($%d*$%d + $%d*$%d + $%d*$%d + $%d*$%d) < 0 ? -$%d : $%d)", ref, actual, ref + 1,
                    actual + 1, ref + 2, actual + 2, ref + 3, actual + 3, actual + k, actual + k);
      actual_value = flip;
    }
    std::fprintf(f.gp,
                 "plot '%s' u %s:%s w l lt %d t '%s reference', '%s' every %d u %s:%s w p pt 7 ps 0.5 lt %d t '%s actual'\n",
                 d.file.c_str(), time_axis(f, d).c_str(), scaled(ref + k, unit.scale).c_str(), lt, names[k],
                 d.file.c_str(), d.every, time_axis(f, d).c_str(), actual_value.c_str(), lt, names[k]);
  }
  std::fputs("unset multiplot\n", f.gp);
}

void plot_position_tracking(const Figure& f, const DataColumns& d, int ref, int actual, const AxisUnit& length) {
  plot_tracking(f, d, "position.png", "flange position", 3, kAxisNames, ref, actual, length);
}

void plot_tracking_error(const Figure& f, const DataColumns& d, int position, int orientation, const AxisUnit& length,
                         const AxisUnit& angle) {
  begin_figure(f, "tracking_error.png", 1000, 700);
  std::fprintf(f.gp, "set multiplot layout 2,1 title '%s: tracking error, actual against reference'\n", f.name.c_str());
  panel_margins(f, 4);
  std::fprintf(f.gp, "unset key\nset yrange [0:*]\nset ylabel 'position |x - x_r| (%s)'\n"
               "plot '%s' u %s:%s w l lw 2 lc rgb '#1f77b4'\n",
               length.name, d.file.c_str(), time_axis(f, d).c_str(), scaled(position, length.scale).c_str());
  time_label(f);
  std::fprintf(f.gp, "set ylabel 'orientation angle (%s)'\nplot '%s' u %s:%s w l lw 2 lc rgb '#d62728'\nunset multiplot\n",
               angle.name, d.file.c_str(), time_axis(f, d).c_str(), scaled(orientation, angle.scale).c_str());
}

void plot_joint_positions(const Figure& f, const DataColumns& d, int phi, const JointLimits<kLwa4dDofs, double>& limits) {
  begin_figure(f, "joint_positions.png", 1000, 1100);
  std::fprintf(f.gp, "set multiplot layout 4,2 title '%s: joint positions (line) within their limits (dashed)'\n"
               "unset key\nset ylabel 'rad'\nset ytics 1\n", f.name.c_str());
  for (int i = 0; i < kLwa4dDofs; ++i) {
    const double lo = limits.lower(i);
    const double hi = limits.upper(i);
    const double pad = 0.08 * (hi - lo);
    if (i >= kLwa4dDofs - 2) time_label(f);
    std::fprintf(f.gp,
                 "set title 'joint %d: limits %.3f .. %.3f rad'\nset yrange [%.6g:%.6g]\n"
                 "plot '%s' u %s:%d w l lt %d, %.9g w l %s, %.9g w l %s\n",
                 i + 1, lo, hi, lo - pad, hi + pad, d.file.c_str(), time_axis(f, d).c_str(), phi + i, i + 1, lo,
                 kLimitStyle, hi, kLimitStyle);
  }
  std::fputs("unset multiplot\n", f.gp);
}

void plot_joint_share(const Figure& f, const DataColumns& d, const char* png, int first,
                      const double (&factor)[kLwa4dDofs], bool signed_values, const char* quantity,
                      const std::string& what) {
  begin_figure(f, png, 1000, 640);
  std::fprintf(f.gp, "set title '%s: %s'\nset ylabel 'share of the %s limit (%%)'\n", f.name.c_str(), what.c_str(), quantity);
  time_label(f);
  std::fprintf(f.gp, "set yrange [%s:110<*]\nplot ", signed_values ? "*<-110" : "0");
  for (int i = 0; i < kLwa4dDofs; ++i) {
    std::fprintf(f.gp, "'%s' u %s:($%d*%.9g) w l lt %d t 'joint %d', ", d.file.c_str(), time_axis(f, d).c_str(), first + i,
                 factor[i], i + 1, i + 1);
  }
  std::fprintf(f.gp, "100 w l %s t 'limit'%s\n", kLimitStyle, signed_values ? ", -100 w l dt 2 lw 2 lc rgb '#505050' notitle" : "");
}

void plot_singular_value(const Figure& f, const DataColumns& d, int column, double s_min) {
  begin_figure(f, "singular_value.png", 1000, 600);
  std::fprintf(f.gp,
               "set title '%s: smallest singular value of the Jacobian (how far from a singularity)'\n"
               "set ylabel 'smallest singular value'\nset yrange [0:*]\n",
               f.name.c_str());
  time_label(f);
  std::fprintf(f.gp, "plot '%s' u %s:%d w l lw 2 lc rgb '#1f77b4' t 'smallest singular value', %.9g w l %s t "
               "'damping threshold s_min = %g (damped below)'\n",
               d.file.c_str(), time_axis(f, d).c_str(), column, s_min, kLimitStyle, s_min);
}

void plot_speed_factor(const Figure& f, const DataColumns& d, int sigma, int limiting, const std::string& note) {
  begin_figure(f, "speed_factor.png", 1000, limiting > 0 ? 760 : 560);
  if (limiting > 0) {
    std::fprintf(f.gp, "set multiplot layout 2,1 title '%s: speed factor and the joint that limits it%s'\n",
                 f.name.c_str(), note.c_str());
    panel_margins(f, 4);
  } else {
    std::fprintf(f.gp, "set title '%s: speed factor%s'\n", f.name.c_str(), note.c_str());
    time_label(f);
  }
  std::fprintf(f.gp, "unset key\nset ylabel 'sigma = d(tau)/dt'\nset yrange [0:1.05]\n"
               "plot '%s' u %s:%d w l lw 2 lc rgb '#1f77b4'\n",
               d.file.c_str(), time_axis(f, d).c_str(), sigma);
  if (limiting > 0) {
    time_label(f);
    std::fprintf(f.gp,
                 "set ylabel 'limiting joint'\nset yrange [0.5:7.5]\nset ytics 1\n"
                 "plot '%s' u %s:($%d > 0 ? $%d : 1/0):%d w p pt 7 ps 0.6 lc variable\nunset multiplot\n",
                 d.file.c_str(), time_axis(f, d).c_str(), limiting, limiting, limiting);
  }
}

}  // namespace spb::app
