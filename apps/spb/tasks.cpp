#include "spb/tasks.hpp"

#include <Eigen/Geometry>
#include <cstdio>
#include <numbers>

#include "spb/inverse_kinematics.hpp"
#include "spb/printable.hpp"
#include "spb/sampling_grid.hpp"
#include "spb/waypoint_csv.hpp"
#include "spb/workspace_controller.hpp"

namespace spb::app {

namespace {

using Eigen::AngleAxisd;
using Eigen::Quaterniond;
using Eigen::Vector3d;

constexpr double kPi = std::numbers::pi;

Waypoint<double> waypoint(double t, double tb, const Vector3d& x, const Quaterniond& q) {
  Waypoint<double> w;
  w.t = t;
  w.tb = tb;
  w.x = x;
  w.q = q.normalized();
  return w;
}

}  // namespace

std::vector<Waypoint<double>> screw_task() {
  const Vector3d hole(0.50, 0.0, 0.25);      // where the screw axis meets the board (m)
  const Vector3d axis(0.0, 0.0, -1.0);       // screwing direction
  const Vector3d grip(0.0, 0.05, 0.0);       // flange position relative to the screw axis
  const double turn_step = kPi / 3.0;        // rotation between turning waypoints (rad)
  const double advance_step = 0.002;         // advance along the axis per turning waypoint (m)
  const double insert_depth = 0.01;          // pushed in before turning (m)
  // Flange pointing down, pre-rotated -120 degrees about the axis so that the 240 degree turn
  // is centred on joint 7's neutral angle.
  const Quaterniond down(AngleAxisd(kPi, Vector3d::UnitY()));
  const Quaterniond aligned = Quaterniond(AngleAxisd(-2.0 * kPi / 3.0, axis)) * down;
  const Quaterniond tilted = Quaterniond(AngleAxisd(0.5, Vector3d::UnitY())) * aligned;

  std::vector<Waypoint<double>> w;
  w.push_back(waypoint(0.0, 0.6, hole + grip + Vector3d(-0.12, 0.0, 0.18), tilted));   // approach
  w.push_back(waypoint(3.0, 0.6, hole + grip + Vector3d(0.0, 0.0, 0.08), aligned));    // align
  w.push_back(waypoint(5.0, 0.6, hole + grip, aligned));                               // touch
  w.push_back(waypoint(6.5, 0.6, hole + grip + insert_depth * axis, aligned));         // insert
  for (int k = 1; k <= 4; ++k) {                                                       // turn
    const AngleAxisd turn(turn_step * k, axis);
    const Vector3d x = hole + turn * grip + (insert_depth + advance_step * k) * axis;
    w.push_back(waypoint(6.5 + 1.2 * k, 0.6, x, Quaterniond(turn) * aligned));
  }
  return w;
}

std::vector<Waypoint<double>> fig5_task() {
  // Fig. 5 caption: XZY Euler angles, intrinsic: q = qx(a) qz(b) qy(c).
  const double e[5][3] = {{-kPi / 2, 0.0, kPi},
                          {-kPi / 2, kPi / 10, kPi},
                          {-kPi / 2, -kPi / 10, -kPi},
                          {kPi, -kPi / 10, -kPi},
                          {kPi, 0.0, kPi}};
  const Vector3d x[5] = {{0.45, 0.00, 0.55}, {0.45, 0.10, 0.55}, {0.40, 0.10, 0.60},
                         {0.40, -0.05, 0.60}, {0.45, 0.00, 0.55}};
  std::vector<Waypoint<double>> w;
  for (int i = 0; i < 5; ++i) {
    const Quaterniond q = Quaterniond(AngleAxisd(e[i][0], Vector3d::UnitX())) *
                          Quaterniond(AngleAxisd(e[i][1], Vector3d::UnitZ())) *
                          Quaterniond(AngleAxisd(e[i][2], Vector3d::UnitY()));
    w.push_back(waypoint(4.0 * i, 1.0, x[i], q));
  }
  return w;
}

bool parse_blend_profile(const std::string& name, BlendProfile& profile) {
  if (name != "parabolic" && name != "c2") return false;
  profile = name == "c2" ? BlendProfile::C2 : BlendProfile::Parabolic;
  return true;
}

int load_task_or_file(const char* command, const std::string& task, const std::string& path,
                      TaskTrajectory& trajectory, BlendProfile profile) {
  std::vector<Waypoint<double>> waypoints;
  WaypointFile file;
  if (!task.empty()) {
    if (!builtin_task(task, waypoints)) {
      std::fprintf(stderr, "spb %s: no built-in task %s (tasks: %s)\n", command, in_quotes(task).c_str(), kBuiltinTaskNames);
      return 2;
    }
  } else {
    InputError error;
    if (!read_waypoint_csv(path, file, error)) {
      std::fprintf(stderr, "%s\n", error.to_string().c_str());
      return 2;
    }
    if (!file.has_times) {
      std::fprintf(stderr, "%s: the file has no t and tb columns\n", printable(path, kPathEchoBytes).c_str());
      return 2;
    }
    waypoints = file.waypoints;
  }
  if (const Status s = trajectory.generate(waypoints, profile); !s.ok()) {
    if (task.empty()) {
      std::fprintf(stderr, "%s\n", describe_status(file, s).to_string().c_str());
    } else {
      std::fprintf(stderr, "spb %s: task '%s': %s (waypoint %d)\n", command, task.c_str(), to_string(s.error()),
                   static_cast<int>(s.index()));
    }
    return 2;
  }
  SamplingGrid grid;
  if (std::string problem; !make_sampling_grid(trajectory.start_time(), trajectory.end_time(), kTaskRate,
                                               kMaxTaskCycles, grid, problem)) {
    std::fprintf(stderr, "%s: %s\n", task.empty() ? printable(path, kPathEchoBytes).c_str() : task.c_str(),
                 problem.c_str());
    return 2;
  }
  return -1;
}

bool builtin_task(const std::string& name, std::vector<Waypoint<double>>& out) {
  if (name == "screw") {
    out = screw_task();
    return true;
  }
  if (name == "fig5") {
    out = fig5_task();
    return true;
  }
  return false;
}

Status find_start_configuration(const Chain<kLwa4dDofs, double>& chain, const Pose<double>& target,
                                const Lwa4dVector& nominal, StartConfiguration& out,
                                double max_time) {
  // The workspace controller's default gains at its period, as inverse_kinematics() states.
  const WorkspaceControllerConfig<double> controller;
  const JointLimits<kLwa4dDofs, double> limits = lwa4d_limits<double>();
  InverseKinematicsConfig<kLwa4dDofs, double> config;
  config.gain = controller.k_x * controller.period;
  config.nullspace_gain = controller.k_phi * controller.period;
  config.s_min = controller.s_min;
  config.max_step = limits.velocity * controller.period;
  config.max_iterations = static_cast<int>(max_time / controller.period);
  InverseKinematicsSolution<kLwa4dDofs, double> solution;
  out = StartConfiguration{};
  out.target = target;
  out.phi = nominal;
  if (const Status s = inverse_kinematics(chain, target, nominal, nominal, limits, config, solution); !s.ok()) {
    return s;
  }
  out.phi = solution.phi;
  out.position_error = solution.position_error;
  out.orientation_error = solution.orientation_error;
  out.settle_time = static_cast<double>(solution.iterations) * controller.period;
  return Status();
}

int start_configuration_of(const char* command, const TaskTrajectory& trajectory, StartConfiguration& out) {
  return start_configuration_of(command, trajectory.waypoint(0), out);
}

int start_configuration_of(const char* command, const Waypoint<double>& waypoint, StartConfiguration& out) {
  Pose<double> first;
  first.x = waypoint.x;
  first.q = waypoint.q;
  if (const Status s = find_start_configuration(lwa4d_chain<double>(), first, lwa4d_nominal<double>(), out); !s.ok()) {
    std::fprintf(stderr, "spb %s: no start configuration: %s\n", command, to_string(s.error()));
    return 1;
  }
  out.target = first;
  if (out.position_error > 1e-6 || out.orientation_error > 1e-6) {
    std::fprintf(stderr,
                 "spb %s: warning: first waypoint not reached from the nominal configuration "
                 "(remaining %.3g m, %.3g rad); starting there anyway\n",
                 command, out.position_error, out.orientation_error);
  }
  return -1;
}

}  // namespace spb::app
