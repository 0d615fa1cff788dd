// spb sim: the whole loop in simulated time: trajectory -> workspace controller -> kinematic
// LWA4D (port/sim), at 1 kHz, as fast as the machine runs. Prints a tracking summary and,
// with --out, writes CSV files and gnuplot PNG plots.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "spb/commands.hpp"
#include "spb/lwa4d.hpp"
#include "spb/port/sim/kinematic_arm.hpp"
#include "spb/tasks.hpp"
#include "spb/trajectory.hpp"
#include "spb/workspace_controller.hpp"

namespace spb::app {
namespace {

constexpr double kPeriod = 0.001;
constexpr long long kPeriodNs = 1'000'000;
using Controller = WorkspaceController<kLwa4dDofs, double>;

constexpr const char* kSimHelp = R"(usage: spb sim (WAYPOINTS.csv | --task NAME) [--duration S] [--out DIR]
               [--lag TAU] [--noise SIGMA] [--seed N]

Runs the closed loop at 1 kHz of simulated time: the spherical parabolic blend trajectory
through the waypoints is the reference of the damped least-squares workspace controller
(k_x = 20 /s, k_phi = 0.5 /s, s_min = 0.01), whose joint velocities drive a kinematic Schunk
LWA4D. The arm starts at rest with its flange on the first waypoint (a configuration found by
the same controller from the nominal one). Waypoints are flange poses in the arm's base frame.

Input: a waypoint CSV (see spb plan --help; at most 64 waypoints) or a built-in task:
screw, fig5.

Options:
  --duration S  simulated time from the first waypoint (default: last waypoint + 0.5 s)
  --out DIR     write DIR/trajectory.csv (reference and actual pose and twist per cycle),
                DIR/joints.csv (joint positions and velocities) and PNG plots (gnuplot)
  --lag TAU     first-order velocity lag of the simulated drives (s, default 0)
  --noise SIGMA joint position measurement noise (rad, default 0)
  --seed N      noise seed (default 1)

Prints: max and RMS position and orientation tracking error, the largest joint velocity
relative to its limit, the cycles where a limit was active, whether a joint passed its
position limit, and the per-cycle compute time (trajectory sample + control step).

Exit status: 0 success, 2 invalid input or usage, 1 runtime failure (a controller error or an
output file that cannot be written).
)";

struct SimOptions {
  std::string input;
  std::string task;
  std::string out;
  double duration = -1.0;
  port::sim::KinematicArmConfig arm;
};

bool parse_number(const char* text, double& value) {
  char* end = nullptr;
  value = std::strtod(text, &end);
  return end != text && *end == '\0' && std::isfinite(value);
}

// Returns -1 to continue, or the exit status.
int parse_options(int argc, char** argv, SimOptions& opt) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    double number = 0.0;
    if (a == "--help" || a == "-h") {
      std::fputs(kSimHelp, stdout);
      return 0;
    }
    if ((a == "--task" || a == "--out") && has_value) {
      (a == "--task" ? opt.task : opt.out) = argv[++i];
    } else if ((a == "--duration" || a == "--lag" || a == "--noise" || a == "--seed") && has_value) {
      if (!parse_number(argv[++i], number) || number < 0.0 || (a == "--duration" && number == 0.0)) {
        std::fprintf(stderr, "spb sim: %s needs a positive number, got '%s'\n", a.c_str(), argv[i]);
        return 2;
      }
      if (a == "--duration") opt.duration = number;
      if (a == "--lag") opt.arm.velocity_lag = number;
      if (a == "--noise") opt.arm.position_noise = number;
      if (a == "--seed") opt.arm.seed = static_cast<std::uint64_t>(number);
    } else if (!a.empty() && a[0] != '-' && opt.input.empty()) {
      opt.input = a;
    } else {
      std::fprintf(stderr, "spb sim: unexpected argument '%s' (see spb sim --help)\n", a.c_str());
      return 2;
    }
  }
  if (opt.input.empty() == opt.task.empty()) {
    std::fprintf(stderr, "spb sim: give either a waypoint file or --task NAME (see spb sim --help)\n");
    return 2;
  }
  return -1;
}

// One simulated cycle, as written to the CSV files.
struct Record {
  double t;
  Sample<double> ref;
  Pose<double> pose;
  Eigen::Vector3d v;
  Eigen::Vector3d omega;
  double position_error;
  double orientation_error;
  Lwa4dVector phi;
  Lwa4dVector dphi;
  bool velocity_scaled;
  bool position_limited;
};

struct Summary {
  double max_position = 0.0;
  double max_orientation = 0.0;
  double sum_position2 = 0.0;
  double sum_orientation2 = 0.0;
  double max_velocity_ratio = 0.0;
  int max_velocity_joint = 0;
  long velocity_scaled = 0;
  long position_limited = 0;
  long damped = 0;
  int joint_past_limit = -1;
  double worst_excursion = 0.0;
  std::vector<double> compute_us;
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(std::min<double>(static_cast<double>(v.size() - 1),
                                                           std::floor(p * static_cast<double>(v.size()))));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

bool write_csv(const std::string& dir, const std::vector<Record>& records) {
  std::FILE* traj = std::fopen((dir + "/trajectory.csv").c_str(), "w");
  std::FILE* joints = std::fopen((dir + "/joints.csv").c_str(), "w");
  bool ok = traj != nullptr && joints != nullptr;
  if (ok) {
    std::fputs("t,ref_x,ref_y,ref_z,ref_qw,ref_qx,ref_qy,ref_qz,ref_vx,ref_vy,ref_vz,ref_wx,ref_wy,"
               "ref_wz,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,position_error,orientation_error\n",
               traj);
    std::fputs("t,phi1,phi2,phi3,phi4,phi5,phi6,phi7,dphi1,dphi2,dphi3,dphi4,dphi5,dphi6,dphi7,"
               "velocity_scaled,position_limited\n",
               joints);
    for (const Record& r : records) {
      std::fprintf(traj, "%.6f", r.t);
      const double cols[] = {r.ref.x.x(), r.ref.x.y(), r.ref.x.z(), r.ref.q.w(), r.ref.q.x(),
                             r.ref.q.y(), r.ref.q.z(), r.ref.v.x(), r.ref.v.y(), r.ref.v.z(),
                             r.ref.omega.x(), r.ref.omega.y(), r.ref.omega.z(), r.pose.x.x(),
                             r.pose.x.y(), r.pose.x.z(), r.pose.q.w(), r.pose.q.x(), r.pose.q.y(),
                             r.pose.q.z(), r.v.x(), r.v.y(), r.v.z(), r.omega.x(), r.omega.y(),
                             r.omega.z(), r.position_error, r.orientation_error};
      for (const double c : cols) std::fprintf(traj, ",%.12g", c);
      std::fputc('\n', traj);
      std::fprintf(joints, "%.6f", r.t);
      for (int i = 0; i < kLwa4dDofs; ++i) std::fprintf(joints, ",%.12g", r.phi(i));
      for (int i = 0; i < kLwa4dDofs; ++i) std::fprintf(joints, ",%.12g", r.dphi(i));
      std::fprintf(joints, ",%d,%d\n", r.velocity_scaled ? 1 : 0, r.position_limited ? 1 : 0);
    }
    ok = std::ferror(traj) == 0 && std::ferror(joints) == 0;
  }
  if (traj != nullptr) ok = std::fclose(traj) == 0 && ok;
  if (joints != nullptr) ok = std::fclose(joints) == 0 && ok;
  return ok;
}

// Quotes a path for /bin/sh.
std::string shell_quote(const std::string& s) {
  std::string r = "'";
  for (const char c : s) r += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return r + "'";
}

// Writes DIR/plots.gp and runs gnuplot on it; returns the PNG names, empty if gnuplot failed.
std::vector<std::string> write_plots(const std::string& dir, const std::string& title) {
  const std::vector<std::string> pngs = {"orientation.png",      "translation.png",     "angular_velocity.png",
                                         "linear_velocity.png",  "joint_positions.png", "joint_velocities.png",
                                         "tracking_error.png"};
  const std::string script = dir + "/plots.gp";
  std::FILE* gp = std::fopen(script.c_str(), "w");
  if (gp == nullptr) return {};
  const auto limits = lwa4d_limits<double>();
  std::fprintf(gp,
               "set datafile separator ','\nset terminal pngcairo size 1000,600 noenhanced\n"
               "set grid\nset key outside right\nset xlabel 't (s)'\n"
               "traj = 'trajectory.csv'\njoints = 'joints.csv'\n");
  std::fprintf(gp,
               "set output 'orientation.png'\nset title '%s: workspace orientation, reference quaternion'\n"
               "set ylabel 'q'\nplot traj u 1:5 w l lw 2 t 'qw', traj u 1:6 w l lw 2 t 'qx', "
               "traj u 1:7 w l lw 2 t 'qy', traj u 1:8 w l lw 2 t 'qz'\n",
               title.c_str());
  std::fprintf(gp,
               "set output 'linear_velocity.png'\nset title '%s: workspace translational velocity "
               "(lines reference, dots actual)'\nset ylabel 'v (m/s)'\n"
               "plot traj u 1:9 w l lw 2 t 'ref vx', traj u 1:10 w l lw 2 t 'ref vy', "
               "traj u 1:11 w l lw 2 t 'ref vz', traj every 50 u 1:22 w p pt 7 ps 0.4 t 'vx', "
               "traj every 50 u 1:23 w p pt 7 ps 0.4 t 'vy', traj every 50 u 1:24 w p pt 7 ps 0.4 t 'vz'\n",
               title.c_str());
  std::fprintf(gp,
               "set output 'angular_velocity.png'\nset title '%s: workspace angular velocity "
               "(world frame; lines reference, dots actual)'\nset ylabel 'omega (rad/s)'\n"
               "plot traj u 1:12 w l lw 2 t 'ref wx', traj u 1:13 w l lw 2 t 'ref wy', "
               "traj u 1:14 w l lw 2 t 'ref wz', traj every 50 u 1:25 w p pt 7 ps 0.4 t 'wx', "
               "traj every 50 u 1:26 w p pt 7 ps 0.4 t 'wy', traj every 50 u 1:27 w p pt 7 ps 0.4 t 'wz'\n",
               title.c_str());
  std::fprintf(gp,
               "set output 'translation.png'\nset title '%s: workspace translation (lines reference, "
               "dots actual)'\nset ylabel 'x (m)'\n"
               "plot traj u 1:2 w l lw 2 t 'ref x', traj u 1:3 w l lw 2 t 'ref y', "
               "traj u 1:4 w l lw 2 t 'ref z', traj every 50 u 1:15 w p pt 7 ps 0.4 t 'x', "
               "traj every 50 u 1:16 w p pt 7 ps 0.4 t 'y', traj every 50 u 1:17 w p pt 7 ps 0.4 t 'z'\n",
               title.c_str());
  std::fprintf(gp, "set output 'joint_positions.png'\nset title '%s: joint positions'\nset ylabel 'phi (rad)'\nplot ",
               title.c_str());
  for (int i = 0; i < kLwa4dDofs; ++i) std::fprintf(gp, "%sjoints u 1:%d w l lw 2 t 'joint %d'", i ? ", " : "", 2 + i, i + 1);
  std::fprintf(gp, "\nset output 'joint_velocities.png'\nset title '%s: joint velocity commands "
               "(limits: +-%.3f rad/s joints 1-2, %.3f joints 3-4, %.3f joint 5, %.3f joints 6-7)'\n"
               "set ylabel 'dphi/dt (rad/s)'\nplot ",
               title.c_str(), limits.velocity(0), limits.velocity(2), limits.velocity(4), limits.velocity(5));
  for (int i = 0; i < kLwa4dDofs; ++i) std::fprintf(gp, "%sjoints u 1:%d w l lw 2 t 'joint %d'", i ? ", " : "", 9 + i, i + 1);
  std::fprintf(gp,
               "\nset output 'tracking_error.png'\nset title '%s: tracking error'\n"
               "set ylabel 'position error (mm)'\nset y2label 'orientation error (mrad)'\n"
               "set ytics nomirror\nset y2tics\n"
               "plot traj u 1:($28*1000) w l lw 2 axes x1y1 t 'position |x - x_r| (mm)', "
               "traj u 1:($29*1000) w l lw 2 axes x1y2 t 'orientation angle (mrad)'\n",
               title.c_str());
  std::fclose(gp);
  const std::string command = "cd " + shell_quote(dir) + " && gnuplot plots.gp >/dev/null 2>&1";
  if (std::system(command.c_str()) != 0) return {};
  return pngs;
}

bool gnuplot_available() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

}  // namespace

int sim_main(int argc, char** argv) {
  SimOptions opt;
  if (const int status = parse_options(argc, argv, opt); status >= 0) return status;

  auto trajectory = std::make_unique<TaskTrajectory>();
  if (const int status = load_task_or_file("sim", opt.task, opt.input, *trajectory); status >= 0) return status;

  const auto chain = lwa4d_chain<double>();
  const auto limits = lwa4d_limits<double>();
  const Lwa4dVector nominal = lwa4d_nominal<double>();
  StartConfiguration start;
  if (const int status = start_configuration_of("sim", *trajectory, start); status >= 0) return status;

  Controller controller(chain);
  if (const Status s = controller.configure({}, limits, nominal); !s.ok()) {
    std::fprintf(stderr, "spb sim: controller configuration: %s\n", to_string(s.error()));
    return 1;
  }
  port::sim::KinematicArm arm(start.phi);
  if (const Status s = arm.configure(opt.arm); !s.ok()) {
    std::fprintf(stderr, "spb sim: arm options: %s\n", to_string(s.error()));
    return 2;
  }
  if (const Status s = arm.enable(); !s.ok()) return 1;

  const double t0 = trajectory->start_time();
  const double duration = opt.duration > 0.0 ? opt.duration : trajectory->end_time() - t0 + 0.5;
  const auto cycles = static_cast<long>(std::floor(duration / kPeriod + 1e-9)) + 1;
  std::vector<Record> records;
  records.reserve(static_cast<std::size_t>(cycles));
  Summary sum;
  sum.compute_us.reserve(static_cast<std::size_t>(cycles));
  TrajectoryCursor cursor;
  Controller::Command cmd;

  for (long k = 0; k < cycles; ++k) {
    const double t = t0 + static_cast<double>(k) * kPeriod;
    if (const Status s = arm.update(hal::Nanoseconds(k * kPeriodNs)); !s.ok()) {
      std::fprintf(stderr, "spb sim: arm update at t = %.3f s: %s\n", t, to_string(s.error()));
      return 1;
    }
    const auto m = arm.read();
    const auto tic = std::chrono::steady_clock::now();
    const Sample<double> ref = trajectory->evaluate<Eval::Velocity>(t, cursor);
    const Status s = controller.step(ref, m.position, cmd);
    const auto toc = std::chrono::steady_clock::now();
    if (!s.ok()) {
      std::fprintf(stderr, "spb sim: control step at t = %.3f s: %s\n", t, to_string(s.error()));
      return 1;
    }
    if (const Status c = arm.command_velocity(cmd.velocity); !c.ok()) {
      std::fprintf(stderr, "spb sim: command at t = %.3f s: %s\n", t, to_string(c.error()));
      return 1;
    }
    sum.compute_us.push_back(std::chrono::duration<double, std::micro>(toc - tic).count());

    const Lwa4dVector& phi = arm.true_position();
    const Pose<double> actual = chain.forward_kinematics(phi);
    const Eigen::Matrix<double, 6, 1> twist = chain.jacobian(phi) * arm.true_velocity();
    const double pe = (actual.x - ref.x).norm();
    const double oe = rotation_vector<double>(actual.q * ref.q.conjugate()).norm();
    records.push_back({t, ref, actual, twist.head<3>(), twist.tail<3>(), pe, oe, phi, cmd.velocity,
                       cmd.velocity_scaled, cmd.position_limited});

    sum.max_position = std::max(sum.max_position, pe);
    sum.max_orientation = std::max(sum.max_orientation, oe);
    sum.sum_position2 += pe * pe;
    sum.sum_orientation2 += oe * oe;
    for (int i = 0; i < kLwa4dDofs; ++i) {
      const double ratio = std::abs(cmd.velocity(i)) / limits.velocity(i);
      if (ratio > sum.max_velocity_ratio) {
        sum.max_velocity_ratio = ratio;
        sum.max_velocity_joint = i;
      }
      const double excursion = std::max(phi(i) - limits.upper(i), limits.lower(i) - phi(i));
      if (excursion > 0.0 && excursion > sum.worst_excursion) {
        sum.worst_excursion = excursion;
        sum.joint_past_limit = i;
      }
    }
    sum.velocity_scaled += cmd.velocity_scaled ? 1 : 0;
    sum.position_limited += cmd.position_limited ? 1 : 0;
    sum.damped += cmd.damped ? 1 : 0;
  }

  const double n = static_cast<double>(cycles);
  const std::string name = opt.task.empty() ? opt.input : "task " + opt.task;
  std::printf("spb sim: %s, %d waypoints, %.3f s at 1 kHz (%ld cycles), kinematic LWA4D%s\n", name.c_str(),
              trajectory->size(), duration, cycles,
              opt.arm.velocity_lag > 0.0 || opt.arm.position_noise > 0.0 ? " with lag/noise" : "");
  std::printf("  start configuration  found in %.3f s simulated (residual %.2g m, %.2g rad)\n",
              start.settle_time, start.position_error, start.orientation_error);
  std::printf("  position error       max %.3g m   rms %.3g m\n", sum.max_position, std::sqrt(sum.sum_position2 / n));
  std::printf("  orientation error    max %.3g rad   rms %.3g rad\n", sum.max_orientation,
              std::sqrt(sum.sum_orientation2 / n));
  std::printf("  joint velocity       max %.3f of its limit (joint %d: %.3f of %.3f rad/s)\n", sum.max_velocity_ratio,
              sum.max_velocity_joint + 1, sum.max_velocity_ratio * limits.velocity(sum.max_velocity_joint),
              limits.velocity(sum.max_velocity_joint));
  std::printf("  limits               velocity-scaled %ld cycles, position-limited %ld cycles, damped %ld cycles\n",
              sum.velocity_scaled, sum.position_limited, sum.damped);
  if (sum.joint_past_limit >= 0) {
    std::printf("  joint limits         CROSSED: joint %d by %.3g rad\n", sum.joint_past_limit + 1, sum.worst_excursion);
  } else {
    std::printf("  joint limits         none crossed\n");
  }
  std::printf("  compute per cycle    median %.2f us   p99 %.2f us   max %.2f us (trajectory sample + control step)\n",
              percentile(sum.compute_us, 0.5), percentile(sum.compute_us, 0.99),
              *std::max_element(sum.compute_us.begin(), sum.compute_us.end()));

  if (!opt.out.empty()) {
    const std::string mk = "mkdir -p " + shell_quote(opt.out);
    if (std::system(mk.c_str()) != 0 || !write_csv(opt.out, records)) {
      std::fprintf(stderr, "spb sim: cannot write CSV files in '%s'\n", opt.out.c_str());
      return 1;
    }
    std::printf("  wrote                %s/trajectory.csv, %s/joints.csv\n", opt.out.c_str(), opt.out.c_str());
    if (!gnuplot_available()) {
      std::printf("  plots                gnuplot not found: no PNG plots (install gnuplot-nox); CSV written\n");
    } else {
      const std::vector<std::string> pngs = write_plots(opt.out, name);
      if (pngs.empty()) {
        std::printf("  plots                gnuplot failed (script: %s/plots.gp); CSV written\n", opt.out.c_str());
      }
      for (const std::string& p : pngs) std::printf("  plot                 %s/%s\n", opt.out.c_str(), p.c_str());
    }
  }
  return 0;
}

}  // namespace spb::app
