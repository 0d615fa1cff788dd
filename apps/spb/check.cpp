// spb check: the pre-flight of a task. Without moving anything, runs the tracking cycle on the
// kinematic LWA4D over the path (the loop of spb sim, sim_loop.hpp) and checks, cycle by cycle
// (spb/path_check.hpp), what the path asks of the joints at its own timing, reachability,
// position margins and conditioning.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "spb/atomic_output_file.hpp"
#include "spb/commands.hpp"
#include "spb/gnuplot.hpp"
#include "spb/lwa4d.hpp"
#include "spb/path_check.hpp"
#include "spb/preflight.hpp"
#include "spb/printable.hpp"
#include "spb/sim_loop.hpp"
#include "spb/strict_number.hpp"
#include "spb/tasks.hpp"

namespace spb::app {
namespace {

constexpr const char* kCheckHelp = R"(usage: spb check (WAYPOINTS.csv | --task NAME) [--profile parabolic|c2]
                 [--min-singular S] [--out DIR]

The pre-flight of a task on the Schunk LWA4D, without moving anything: runs the tracking
cycle (as spb sim does) on the kinematic arm model over the path and reports, per joint,
  - the peak velocity and acceleration the path asks for at its own timing (speed factor 1)
    against the joint's limits, with where they occur: w = J+ [v; omega] and
    w_a = J+ ([a; alpha] - J' w) along the configurations the arm passes through;
  - the peak velocity, acceleration and jerk of the commands the tracking cycle sent;
  - the smallest distance to its position limits;
and the smallest singular value of the Jacobian and where it occurs, whether the start pose
and the path are reachable (the run followed the path to its end), the speed factor the path
needs for every joint to stay within 100 % of its limits, and the one the tracking cycle ran
at (it keeps 80 % of each velocity limit for itself). Then the first problem in path time,
with its joint, waypoint and time.

Input: a timed waypoint CSV (see spb plan --help) or a built-in task: screw, fig5.

Options:
  --profile P       blend profile: parabolic (default) or c2
  --min-singular S  a smallest singular value below S is a problem (default 0: reported only)
  --out DIR         write DIR/check.csv (per cycle on the path: times, speed factor, each
                    joint's velocity and acceleration need as a share of its limit, its
                    position margin, the smallest singular value), path.csv and frames.csv
                    (the reference path, the waypoints' frames) and PNG plots drawn by
                    gnuplot from check.gp (README "Plots"): path_3d.png,
                    joint_velocity_need.png, joint_acceleration_need.png (shares against the
                    100 % line), position_margin.png, singular_value.png, speed_factor.png

Times are path times (the waypoint file's t). Waypoints are numbered from 1.

Exit status: 0 the task is feasible as timed, 1 it is not (or a runtime failure), 2 invalid
input or usage (one line on stderr naming the input).
)";

struct CheckOptions {
  std::string input;
  std::string task;
  BlendProfile profile = BlendProfile::Parabolic;
  double min_singular = 0.0;
  std::string out;
};

constexpr const char* kCheckOutputs[] = {"check.csv",          "path.csv",
                                         "frames.csv",         "check.gp",
                                         "path_3d.png",        "joint_velocity_need.png",
                                         "joint_acceleration_need.png", "position_margin.png",
                                         "singular_value.png", "speed_factor.png"};
constexpr std::size_t kFirstPicture = 4;  // kCheckOutputs from here on are the PNG files

// Writes DIR/path.csv (the reference position every 10 ms of path time), DIR/frames.csv (at the
// waypoints) and DIR/check.gp, and runs gnuplot on it. Returns true, or false after one line
// on stderr.
bool write_check_plots(const std::string& dir, const std::string& name, const TaskTrajectory& trajectory, double s_min) {
  AtomicOutputFile path;
  AtomicOutputFile frames;
  AtomicOutputFile script;
  std::string error;
  if (!path.open(dir + "/path.csv", error) || !frames.open(dir + "/frames.csv", error) ||
      !script.open(dir + "/check.gp", error)) {
    std::fprintf(stderr, "spb check: %s\n", error.c_str());
    return false;
  }
  const double t0 = trajectory.start_time();
  const double tn = trajectory.end_time();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300);
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-1e300);
  std::fputs("t,x,y,z\n", path.file());
  TrajectoryCursor cursor;
  const long samples = static_cast<long>(std::ceil((tn - t0) / 0.01));
  for (long k = 0; k <= samples; ++k) {
    const double t = std::min(tn, t0 + 0.01 * static_cast<double>(k));
    const Eigen::Vector3d x = trajectory.evaluate<Eval::Pose>(t, cursor).x;
    std::fprintf(path.file(), "%.6f,%.9g,%.9g,%.9g\n", t, x.x(), x.y(), x.z());
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  write_frames(frames.file(), waypoint_poses(trajectory, lo, hi), lo, hi);
  Figure f;
  f.gp = script.file();
  f.name = gnuplot_text(name);
  f.time = unit_for(Quantity::Time, std::max(std::abs(t0), std::abs(tn)));
  f.time_label = "path time";
  std::fprintf(f.gp, "# spb check %s: gnuplot check.gp in this folder draws the pictures\n", f.name.c_str());
  plot_path_3d(f, DataColumns{"path.csv", 1, 1}, 2, 0, "frames.csv",
               unit_for(Quantity::Length, std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff())),
               "at the waypoints (numbered)", lo, hi);
  const DataColumns data{"check.csv", 2, 1};
  double percent[kLwa4dDofs];
  std::fill(std::begin(percent), std::end(percent), 100.0);
  plot_joint_share(f, data, "joint_velocity_need.png", 4, percent, false, "velocity",
                   "joint velocity the path needs at its own timing");
  plot_joint_share(f, data, "joint_acceleration_need.png", 11, percent, false, "acceleration",
                   "joint acceleration the path needs at its own timing");
  begin_figure(f, "position_margin.png", 1000, 640);
  std::fprintf(f.gp, "set title '%s: distance of each joint to its nearer position limit'\n"
               "set xlabel 'path time (%s)'\nset ylabel 'margin (rad)'\nset yrange [0:*]\nplot ",
               f.name.c_str(), f.time.name);
  for (int i = 0; i < kLwa4dDofs; ++i) {
    std::fprintf(f.gp, "%s'check.csv' u ($2*%.17g):%d w l lt %d t 'joint %d'", i ? ", " : "", f.time.scale, 18 + i, i + 1, i + 1);
  }
  std::fprintf(f.gp, "\n");
  plot_singular_value(f, data, 25, s_min);
  Figure run = f;
  run.time_label = "time of the run";
  plot_speed_factor(run, DataColumns{"check.csv", 1, 1}, 3, 0, " of the tracking cycle (it keeps 20 % of each velocity limit)");
  if (!path.commit(error) || !frames.commit(error) || !script.commit(error)) {
    std::fprintf(stderr, "spb check: %s\n", error.c_str());
    return false;
  }
  return render_if_available("check", dir, "check.gp");
}

int parse_options(int argc, char** argv, CheckOptions& opt) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--help" || a == "-h") {
      std::fputs(kCheckHelp, stdout);
      return 0;
    }
    if (a == "--task" && has_value) {
      opt.task = argv[++i];
    } else if (a == "--profile" && has_value) {
      if (!parse_blend_profile(argv[++i], opt.profile)) {
        std::fprintf(stderr, "spb check: --profile needs parabolic or c2, got %s\n", in_quotes(argv[i]).c_str());
        return 2;
      }
    } else if (a == "--min-singular" && has_value) {
      if (!parse_decimal_in(argv[++i], 0.0, 1e6, opt.min_singular)) {
        std::fprintf(stderr, "spb check: --min-singular needs a number from 0 to 1e6, got %s\n",
                     in_quotes(argv[i]).c_str());
        return 2;
      }
    } else if (a == "--out" && has_value) {
      opt.out = argv[++i];
      if (opt.out.empty()) {
        std::fprintf(stderr, "spb check: --out needs a folder name\n");
        return 2;
      }
    } else if (!a.empty() && a[0] != '-' && opt.input.empty() && opt.task.empty()) {
      opt.input = a;
    } else {
      std::fprintf(stderr, "spb check: unexpected argument %s (see spb check --help)\n", in_quotes(a).c_str());
      return 2;
    }
  }
  if (opt.input.empty() == opt.task.empty()) {
    std::fprintf(stderr, "spb check: give either a waypoint file or --task NAME (see spb check --help)\n");
    return 2;
  }
  for (const char* name : kCheckOutputs) {
    const std::string path = opt.out + "/" + name;
    if (!opt.out.empty() && !opt.input.empty() && same_file(path, opt.input)) {
      std::fprintf(stderr, "spb check: output %s is the input file\n", in_quotes(path, kPathEchoBytes).c_str());
      return 2;
    }
  }
  return -1;
}

// "blend at waypoint 3", "segment from waypoint 2 to 3", "hold at waypoint 1" (1-based).
std::string where(std::int32_t index, Region region) {
  if (index < 0) return "before the path";
  const int w = index + 1;
  switch (region) {
    case Region::Blend: return "blend at waypoint " + std::to_string(w);
    case Region::Linear: return "segment from waypoint " + std::to_string(w) + " to " + std::to_string(w + 1);
    case Region::Hold: return "hold at waypoint " + std::to_string(w);
  }
  return "waypoint " + std::to_string(w);
}

std::string percent(double share) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.1f %%", 100.0 * share);
  return buffer;
}

}  // namespace

int check_main(int argc, char** argv) {
  CheckOptions opt;
  if (const int status = parse_options(argc, argv, opt); status >= 0) return status;

  auto trajectory = std::make_unique<TaskTrajectory>();
  if (const int status = load_task_or_file("check", opt.task, opt.input, *trajectory, opt.profile); status >= 0) {
    return status;
  }
  const auto limits = lwa4d_limits<double>();
  AtomicOutputFile csv;
  if (!opt.out.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(opt.out, ec);
    std::string error;
    if (ec) {
      std::fprintf(stderr, "spb check: cannot make the folder %s: %s\n", in_quotes(opt.out, kPathEchoBytes).c_str(),
                   ec.message().c_str());
      return 1;
    }
    if (!csv.open(opt.out + "/check.csv", error)) {
      std::fprintf(stderr, "spb check: %s\n", error.c_str());
      return 1;
    }
    std::fputs(kPreflightCsvHeader, csv.file());
  }
  Preflight pre;
  if (const int status = run_preflight("check", *trajectory, opt.min_singular, pre, opt.out.empty() ? nullptr : csv.file());
      status >= 0) {
    return status;
  }
  const auto& check = pre.check;
  const auto& start = pre.start;
  const auto& run = pre.run;
  const double t0 = trajectory->start_time();
  const double tn = trajectory->end_time();
  const bool start_reached = pre.start_reached;
  const bool completed = pre.completed;
  const double min_sigma = pre.min_sigma;
  const double min_sigma_tau = pre.min_sigma_tau;
  const int min_sigma_joint = pre.min_sigma_joint;
  const double max_position_error = pre.max_position_error;
  const double max_orientation_error = pre.max_orientation_error;

  const std::string name = opt.task.empty() ? printable(opt.input, kPathEchoBytes) : "task " + opt.task;
  std::printf("spb check: %s, %d waypoints, %.3f s as timed (t = %.3f .. %.3f), kinematic LWA4D\n", name.c_str(),
              trajectory->size(), tn - t0, t0, tn);
  std::printf("  start pose           %s (residual %.2g m, %.2g rad)\n",
              start_reached ? "reachable" : "NOT reachable", start.position_error, start.orientation_error);
  std::printf("  path                 %s", completed ? "reachable: the tracking cycle followed it to its end"
                                                     : "NOT followed to its end: ");
  if (!completed) {
    std::printf("%s", run.stopped ? to_string(run.reason) : "the run did not stop");
    if (run.reason == StopReason::OutOfReach) std::printf(" (waypoint %d)", run.reason_index + 1);
    if (run.reason == StopReason::PositionLimit) std::printf(" (joint %d)", run.reason_index + 1);
    std::printf(" at path time %.3f s", run.clock_time);
  }
  std::printf("; tracking error max %.3g mm, %.3g mrad\n", max_position_error * 1e3, max_orientation_error * 1e3);

  if (check->observations() == 0) {
    std::printf("  joints               not checked: the tracking cycle ran no cycle on the path\n");
  } else {
    std::printf("  joint  velocity need at the timing       acceleration need at the timing   "
                "commands: velocity accel.  jerk   position margin\n");
    for (int i = 0; i < kLwa4dDofs; ++i) {
      const auto& v = check->need_velocity(i);
      const auto& a = check->need_acceleration(i);
      const auto& m = check->margin(i);
      std::printf("  %-5d  %6.3f rad/s %7s at %7.3f s    %6.3f rad/s^2 %7s at %7.3f s    %7s %7s %7s   "
                  "%.3f rad at %.3f s\n",
                  i + 1, v.value, percent(v.value / limits.velocity(i)).c_str(), v.tau, a.value,
                  percent(a.value / limits.acceleration(i)).c_str(), a.tau,
                  percent(check->command_velocity(i).value / limits.velocity(i)).c_str(),
                  percent(check->command_acceleration(i).value / limits.acceleration(i)).c_str(),
                  percent(check->command_jerk(i).value / limits.jerk(i)).c_str(), m.value, m.tau);
    }
    const auto& s = check->min_singular_value();
    std::printf("  smallest singular    %.4f at %.3f s (%s)%s\n", s.value, s.tau, where(s.index, s.region).c_str(),
                s.value < pre.s_min ? ", damped there" : "");
    const auto& need = check->need();
    std::printf("  speed factor         the timing needs %.3f for 100 %% of the limits (largest need %s at %.3f s, "
                "%s); the tracking cycle ran at min %.3f",
                check->speed_factor_needed(), percent(need.value).c_str(), need.tau,
                where(need.index, need.region).c_str(), min_sigma);
    if (min_sigma < 1.0) {
      std::printf(" at %.3f s", min_sigma_tau);
      if (min_sigma_joint >= 0) std::printf(" (joint %d)", min_sigma_joint + 1);
    }
    std::printf("\n");
  }

  const auto& first = check->first_problem();
  const bool feasible = pre.feasible();
  std::printf("  first problem        ");
  if (!start_reached) {
    std::printf("waypoint 1 is out of reach of the arm (residual %.2g m, %.2g rad)\n", start.position_error,
                start.orientation_error);
  } else if (first.problem != PathProblem::None) {
    const std::string at = where(first.index, first.region);
    switch (first.problem) {
      case PathProblem::Velocity:
        std::printf("joint %d velocity %.4f rad/s, %.2f %% of its limit %.3f rad/s, at t = %.3f s (%s)\n",
                    first.joint + 1, first.value, 100.0 * first.value / first.limit, first.limit, first.tau, at.c_str());
        break;
      case PathProblem::Acceleration:
        std::printf("joint %d acceleration %.4f rad/s^2, %.2f %% of its limit %.3f rad/s^2, at t = %.3f s (%s)\n",
                    first.joint + 1, first.value, 100.0 * first.value / first.limit, first.limit, first.tau, at.c_str());
        break;
      case PathProblem::PositionLimit:
        std::printf("joint %d at its position limit at t = %.3f s (%s)\n", first.joint + 1, first.tau, at.c_str());
        break;
      case PathProblem::Singular:
        std::printf("smallest singular value %.4f < %.4f at t = %.3f s (%s)\n", first.value, first.limit, first.tau,
                    at.c_str());
        break;
      case PathProblem::None: break;
    }
  } else if (!completed) {
    std::printf("the run stopped: %s", run.stopped ? to_string(run.reason) : "it did not stop");
    if (run.reason == StopReason::OutOfReach) std::printf(" (waypoint %d)", run.reason_index + 1);
    if (run.reason == StopReason::PositionLimit) std::printf(" (joint %d)", run.reason_index + 1);
    std::printf(" at t = %.3f s\n", run.clock_time);
  } else {
    std::printf("none\n");
  }
  std::printf("  verdict              %s\n", feasible ? "feasible as timed" : "NOT feasible as timed");
  if (!opt.out.empty()) {
    std::string error;
    if (!csv.commit(error)) {
      std::fprintf(stderr, "spb check: %s\n", error.c_str());
      return 1;
    }
    const std::string dir = printable(opt.out, kPathEchoBytes);
    std::printf("  wrote                %s/check.csv\n", dir.c_str());
    if (!write_check_plots(opt.out, name, *trajectory, pre.s_min)) return 1;
    if (gnuplot_available()) {
      for (std::size_t i = kFirstPicture; i < std::size(kCheckOutputs); ++i) {
        std::printf("  plot                 %s/%s\n", dir.c_str(), kCheckOutputs[i]);
      }
    }
  }
  return feasible ? 0 : 1;
}

}  // namespace spb::app
