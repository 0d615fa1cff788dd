// spb sim: the tracking cycle in simulated time against the kinematic LWA4D (port/sim), at
// 1 kHz, as fast as the machine runs. Prints a tracking summary and,
// with --out, writes CSV files and gnuplot PNG plots.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "spb/atomic_output_file.hpp"
#include "spb/commands.hpp"
#include "spb/gnuplot.hpp"
#include "spb/latency_stats.hpp"
#include "spb/lwa4d.hpp"
#include "spb/port/sim/kinematic_arm.hpp"
#include "spb/printable.hpp"
#include "spb/sim_loop.hpp"
#include "spb/strict_number.hpp"
#include "spb/tasks.hpp"
#include "spb/tracking_cycle.hpp"
#include "spb/trajectory.hpp"

namespace spb::app {
namespace {

constexpr double kPeriod = kSimPeriod;
using Cycle = SimCycle;

constexpr const char* kSimHelp = R"(usage: spb sim (WAYPOINTS.csv | --task NAME | --stream WAYPOINTS.csv [--arrivals SPEC])
               [--duration S] [--speed F] [--events LIST] [--out DIR] [--lag TAU]
               [--noise SIGMA] [--seed N] [--profile parabolic|c2]

Runs the tracking cycle (spb/tracking_cycle.hpp) at 1 kHz of simulated time against a
kinematic Schunk LWA4D: the spherical parabolic blend trajectory through the waypoints is the
reference of the damped least-squares workspace controller (k_x = 20 /s, k_phi = 0.5 /s,
s_min = 0.01). Joint limits are kept by slowing the trajectory clock along the path (speed
factor sigma), never by leaving it; every joint command is bounded in velocity, acceleration
(2.79, 2.79, 2.65, 2.65, 2.79, 8.73, 8.73 rad/s^2) and jerk (acceleration / 0.05 s), and
brakes ahead of position limits. The arm starts at rest with its flange on the first waypoint
(a configuration found by the same controller from the nominal one). Waypoints are flange
poses in the arm's base frame.

Input: a waypoint CSV (see spb plan --help; at most 64 waypoints) or a built-in task:
screw, fig5.

Options:
  --duration S  simulated time from the first waypoint after which the run stops on the path
                (default: when the trajectory has been followed to its end)
  --speed F     operator speed factor in [0, 1] (default 1)
  --events LIST operator commands at simulated times (s from the start), comma-separated:
                T:pause, T:resume, T:speed F, T:stop   e.g. "3:pause,4:resume,6:speed 0.5"
  --stream FILE the waypoints of FILE streamed into the running cycle through a ring of 16
                knots (spb/waypoint_stream.hpp), as they arrive by --arrivals; the summary
                says when the stream ran dry (the arm then rests on the last waypoint it has
                and goes on when the next arrives, its times shifted by the wait)
  --arrivals S  when each waypoint of --stream arrives, in simulated time: "ahead" (default:
                all at the start, the offline run's result) or "K@T,..." (waypoint K, from 2,
                and those after it at T s at the earliest), e.g. "5@12" or "3@4,6@20"
  --profile P   blend profile: parabolic (default) or c2 (continuous acceleration, which the
                tracking cycle feeds forward; docs/c2-blends.md)
  --out DIR     write DIR/trajectory.csv (reference and actual pose and twist per cycle),
                DIR/joints.csv (joint positions, velocity and acceleration commands, speed
                factor, smallest singular value), DIR/frames.csv (the waypoints' frames) and
                PNG plots drawn by gnuplot from DIR/plots.gp (README "Plots"): path_3d,
                position, orientation, linear_velocity, angular_velocity, tracking_error,
                joint_positions, joint_velocity_share, joint_acceleration_share,
                singular_value, speed_factor
  --lag TAU     first-order velocity lag of the simulated drives (s, default 0)
  --noise SIGMA joint position measurement noise (rad, default 0)
  --seed N      noise seed (default 1)

Prints: how the run ended, how long it took against the planned duration, the smallest speed
factor and which joint limited it, max and RMS position and orientation tracking error, the
largest joint velocity, acceleration and jerk relative to their limits, whether a joint passed
its position limit, and the per-cycle compute time of the tracking cycle.

Exit status: 0 the run ended on the path (completed or stopped by an event), 1 it stopped for
another reason (out of reach, position limit, a fault) or a runtime failure (an output file that
cannot be written), 2 invalid input or usage.
)";

struct SimOptions {
  std::string input;
  std::string task;
  BlendProfile profile = BlendProfile::Parabolic;
  std::string out;
  double duration = -1.0;
  double speed = 1.0;
  std::vector<SimEvent> events;
  port::sim::KinematicArmConfig arm;
  bool stream = false;
  std::string arrivals = "ahead";
};

bool parse_number(const char* text, double& value) { return parse_decimal(text, value) == NumberStatus::Ok; }

// "T:pause,T:resume,T:speed F,T:stop" in time order. Returns false with `bad` set to the item.
bool parse_events(const std::string& list, std::vector<SimEvent>& events, std::string& bad) {
  std::size_t begin = 0;
  while (begin <= list.size()) {
    const std::size_t comma = std::min(list.find(',', begin), list.size());
    bad = list.substr(begin, comma - begin);
    const std::size_t colon = bad.find(':');
    if (colon == std::string::npos) return false;
    SimEvent e;
    const std::string when = bad.substr(0, colon);
    const std::string what = bad.substr(colon + 1);
    if (!parse_number(when.c_str(), e.time) || e.time < 0.0 || e.time > kMaxSimulatedTime) return false;
    if (what == "pause") {
      e.command = OperatorCommand::Pause;
    } else if (what == "resume") {
      e.command = OperatorCommand::Resume;
    } else if (what == "stop") {
      e.command = OperatorCommand::Stop;
    } else if (what.rfind("speed ", 0) == 0 && parse_number(what.c_str() + 6, e.speed) && e.speed >= 0.0 &&
               e.speed <= 1.0) {
      e.command = OperatorCommand::Speed;
    } else {
      return false;
    }
    if (!events.empty() && e.time < events.back().time) return false;
    events.push_back(e);
    begin = comma + 1;
  }
  return true;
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
    } else if (a == "--stream" && has_value && !opt.stream && opt.input.empty()) {
      opt.stream = true;
      opt.input = argv[++i];
    } else if (a == "--arrivals" && has_value) {
      opt.arrivals = argv[++i];
    } else if (a == "--profile" && has_value) {
      if (!parse_blend_profile(argv[++i], opt.profile)) {
        std::fprintf(stderr, "spb sim: --profile needs parabolic or c2, got '%s'\n", argv[i]);
        return 2;
      }
    } else if (a == "--events" && has_value) {
      std::string bad;
      if (!parse_events(argv[++i], opt.events, bad)) {
        std::fprintf(stderr,
                     "spb sim: --events: %s is not T:pause, T:resume, T:stop or T:speed F (T in s, in time order, "
                     "F in [0, 1])\n", in_quotes(bad).c_str());
        return 2;
      }
    } else if (a == "--speed" && has_value) {
      if (!parse_number(argv[++i], number) || number < 0.0 || number > 1.0) {
        std::fprintf(stderr, "spb sim: --speed needs a factor from 0 to 1, got %s\n", in_quotes(argv[i]).c_str());
        return 2;
      }
      opt.speed = number;
    } else if ((a == "--duration" || a == "--lag" || a == "--noise" || a == "--seed") && has_value) {
      if (!parse_number(argv[++i], number) || number < 0.0 || (a == "--duration" && number == 0.0)) {
        std::fprintf(stderr, "spb sim: %s needs a positive number, got %s\n", a.c_str(), in_quotes(argv[i]).c_str());
        return 2;
      }
      if (a == "--duration" && number > kMaxSimulatedTime) {
        std::fprintf(stderr, "spb sim: --duration %s s is longer than the %.0f s spb sim simulates\n", in_quotes(argv[i]).c_str(),
                     kMaxSimulatedTime);
        return 2;
      }
      if (a == "--duration") opt.duration = number;
      if (a == "--lag") opt.arm.velocity_lag = number;
      if (a == "--noise") opt.arm.position_noise = number;
      if (a == "--seed" && !parse_unsigned(argv[i], opt.arm.seed)) {
        std::fprintf(stderr, "spb sim: --seed needs an integer from 0 to 2^64-1, got %s\n", in_quotes(argv[i]).c_str());
        return 2;
      }
      if ((a == "--lag" && number > 10.0) || (a == "--noise" && number > 1.0)) {
        std::fprintf(stderr, "spb sim: %s %s is out of range (--lag at most 10 s, --noise at most 1 rad)\n", a.c_str(),
                     in_quotes(argv[i]).c_str());
        return 2;
      }
    } else if (!a.empty() && a[0] != '-' && opt.input.empty()) {
      opt.input = a;
    } else {
      std::fprintf(stderr, "spb sim: unexpected argument %s (see spb sim --help)\n", in_quotes(a).c_str());
      return 2;
    }
  }
  if (opt.input.empty() == opt.task.empty()) {
    std::fprintf(stderr, "spb sim: give either a waypoint file or --task NAME (see spb sim --help)\n");
    return 2;
  }
  if (opt.arrivals != "ahead" && !opt.stream) {
    std::fprintf(stderr, "spb sim: --arrivals needs --stream FILE (see spb sim --help)\n");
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
  Lwa4dVector ddphi;
  double tau;
  double sigma;
  SpeedLimit limit;
  int limiting_joint;
  TrackingState state;
  double min_singular;
};

struct Summary {
  double max_position = 0.0;
  double max_orientation = 0.0;
  double sum_position2 = 0.0;
  double sum_orientation2 = 0.0;
  double max_velocity_ratio = 0.0;
  int max_velocity_joint = 0;
  double max_acceleration_ratio = 0.0;
  int max_acceleration_joint = 0;
  double max_jerk_ratio = 0.0;
  int max_jerk_joint = 0;
  double min_sigma = 1.0;
  double min_sigma_time = 0.0;
  long limited_cycles = 0;
  long limited_by[kLwa4dDofs] = {};
  long damped = 0;
  int joint_past_limit = -1;
  double worst_excursion = 0.0;
  // The box around the reference and actual flange positions (m), for the plots' units.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300);
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-1e300);
  double max_speed = 0.0;          // largest component of the reference or actual velocity (m/s)
  double max_angular_speed = 0.0;  // ditto of the angular velocity (rad/s)
  // Per-cycle compute time: 10 ns bins up to 1 ms, exact maximum (memory independent of the
  // duration).
  std::unique_ptr<LatencyHistogram<100000>> compute =
      std::make_unique<LatencyHistogram<100000>>(std::chrono::nanoseconds(10));
};

// The files of --out: CSV records streamed from the first cycle, the gnuplot script and the
// plots written at the end.
constexpr const char* kOutputNames[] = {"trajectory.csv",  "joints.csv",           "frames.csv",
                                        "plots.gp",        "path_3d.png",          "position.png",
                                        "orientation.png", "linear_velocity.png",  "angular_velocity.png",
                                        "tracking_error.png", "joint_positions.png", "joint_velocity_share.png",
                                        "joint_acceleration_share.png", "singular_value.png", "speed_factor.png"};
constexpr std::size_t kFirstPicture = 4;  // kOutputNames from here on are the PNG files

struct SimOutputs {
  AtomicOutputFile trajectory;
  AtomicOutputFile joints;
};

// Makes the folder and opens the CSV files (as temporaries) before anything is simulated.
// Returns -1, or an exit status after one line on stderr.
int open_outputs(const SimOptions& opt, SimOutputs& out) {
  for (const char* name : kOutputNames) {
    const std::string path = opt.out + "/" + name;
    if (!opt.input.empty() && same_file(path, opt.input)) {
      std::fprintf(stderr, "spb sim: output %s is the input file\n", in_quotes(path, kPathEchoBytes).c_str());
      return 2;
    }
  }
  std::error_code ec;
  std::filesystem::create_directories(opt.out, ec);
  if (ec) {
    std::fprintf(stderr, "spb sim: cannot make the folder %s: %s\n", in_quotes(opt.out, kPathEchoBytes).c_str(),
                 ec.message().c_str());
    return 1;
  }
  std::string error;
  if (!out.trajectory.open(opt.out + "/trajectory.csv", error) || !out.joints.open(opt.out + "/joints.csv", error)) {
    std::fprintf(stderr, "spb sim: %s\n", error.c_str());
    return 1;
  }
  std::FILE* traj = out.trajectory.file();
  std::FILE* joints = out.joints.file();
  std::fputs("t,ref_x,ref_y,ref_z,ref_qw,ref_qx,ref_qy,ref_qz,ref_vx,ref_vy,ref_vz,ref_wx,ref_wy,"
             "ref_wz,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,position_error,orientation_error\n",
             traj);
  std::fputs("t,phi1,phi2,phi3,phi4,phi5,phi6,phi7,dphi1,dphi2,dphi3,dphi4,dphi5,dphi6,dphi7,"
             "ddphi1,ddphi2,ddphi3,ddphi4,ddphi5,ddphi6,ddphi7,tau,sigma,limit,limiting_joint,state,min_singular\n",
             joints);
  return -1;
}

// Appends one cycle to the CSV files.
void write_record(const Record& r, std::FILE* traj, std::FILE* joints) {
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
  for (int i = 0; i < kLwa4dDofs; ++i) std::fprintf(joints, ",%.12g", r.ddphi(i));
  std::fprintf(joints, ",%.9f,%.9f,%d,%d,%d,%.9g\n", r.tau, r.sigma, static_cast<int>(r.limit), r.limiting_joint + 1,
               static_cast<int>(r.state), r.min_singular);
}

// Writes DIR/frames.csv (at the waypoints) and DIR/plots.gp and runs gnuplot on it. Returns
// true, or false after one line on stderr.
bool write_plots(const std::string& dir, const std::string& name, const TaskTrajectory& trajectory, const Summary& sum,
                 long cycles, double s_min) {
  AtomicOutputFile frames;
  AtomicOutputFile script;
  std::string error;
  if (!frames.open(dir + "/frames.csv", error) || !script.open(dir + "/plots.gp", error)) {
    std::fprintf(stderr, "spb sim: %s\n", error.c_str());
    return false;
  }
  Eigen::Vector3d lo = sum.lo;
  Eigen::Vector3d hi = sum.hi;
  write_frames(frames.file(), waypoint_poses(trajectory, lo, hi), lo, hi);
  Figure f;
  f.gp = script.file();
  f.name = gnuplot_text(name);
  const double t0 = trajectory.start_time();
  f.time = unit_for(Quantity::Time, std::max(std::abs(t0), std::abs(t0 + static_cast<double>(cycles) * kPeriod)));
  const auto limits = lwa4d_limits<double>();
  const DataColumns traj{"trajectory.csv", 1, static_cast<int>(std::max(1L, cycles / 150))};
  const DataColumns joints{"joints.csv", 1, 1};
  const AxisUnit length = unit_for(Quantity::Length, std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff()));
  std::fprintf(f.gp, "# spb sim %s: gnuplot plots.gp in this folder draws the pictures\n", f.name.c_str());
  plot_path_3d(f, traj, 2, 15, "frames.csv", length, "at the waypoints (numbered)", lo, hi);
  plot_position_tracking(f, traj, 2, 15, length);
  static constexpr const char* kQuaternion[] = {"qw", "qx", "qy", "qz"};
  plot_tracking(f, traj, "orientation.png", "flange orientation quaternion", 4, kQuaternion, 5, 18, AxisUnit{1.0, ""});
  static constexpr const char* kLinear[] = {"vx", "vy", "vz"};
  plot_tracking(f, traj, "linear_velocity.png", "flange velocity", 3, kLinear, 9, 22,
                unit_for(Quantity::Speed, sum.max_speed));
  static constexpr const char* kAngular[] = {"wx", "wy", "wz"};
  plot_tracking(f, traj, "angular_velocity.png", "flange angular velocity (world frame)", 3, kAngular, 12, 25,
                unit_for(Quantity::AngularSpeed, sum.max_angular_speed));
  plot_tracking_error(f, traj, 28, 29, unit_for(Quantity::Length, sum.max_position),
                      unit_for(Quantity::Angle, sum.max_orientation));
  plot_joint_positions(f, joints, 2, limits);
  double velocity[kLwa4dDofs];
  double acceleration[kLwa4dDofs];
  for (int i = 0; i < kLwa4dDofs; ++i) {
    velocity[i] = 100.0 / limits.velocity(i);
    acceleration[i] = 100.0 / limits.acceleration(i);
  }
  plot_joint_share(f, joints, "joint_velocity_share.png", 9, velocity, true, "velocity",
                   "joint velocity commands as a share of their limits");
  // Steps at the parabolic profile's blend boundaries (cut to ramps by the jerk limit), smooth
  // with --profile c2.
  plot_joint_share(f, joints, "joint_acceleration_share.png", 16, acceleration, true, "acceleration",
                   "joint acceleration commands as a share of their limits");
  plot_singular_value(f, joints, 28, s_min);
  plot_speed_factor(f, joints, 24, sum.limited_cycles > 0 ? 26 : 0,
                    sum.limited_cycles > 0 ? "" : " (no joint limited it)");
  if (!frames.commit(error) || !script.commit(error)) {
    std::fprintf(stderr, "spb sim: %s\n", error.c_str());
    return false;
  }
  return render_if_available("sim", dir, "plots.gp");
}

}  // namespace

int sim_main(int argc, char** argv) {
  AtomicOutputFile::remove_temporaries_on_signals();
  SimOptions opt;
  if (const int status = parse_options(argc, argv, opt); status >= 0) return status;

  auto trajectory = std::make_unique<TaskTrajectory>();
  if (const int status = load_task_or_file("sim", opt.task, opt.input, *trajectory, opt.profile); status >= 0) return status;

  const auto chain = lwa4d_chain<double>();
  const auto limits = lwa4d_limits<double>();
  const Lwa4dVector nominal = lwa4d_nominal<double>();
  StartConfiguration start;
  if (const int status = start_configuration_of("sim", *trajectory, start); status >= 0) return status;

  auto cycle = std::make_unique<Cycle>(chain);
  if (const Status s = cycle->configure({}, {}, limits, nominal); !s.ok()) {
    std::fprintf(stderr, "spb sim: tracking cycle configuration: %s\n", to_string(s.error()));
    return 1;
  }
  const double t0 = trajectory->start_time();
  const double planned = trajectory->end_time() - t0;
  SimOutputs outputs;
  if (!opt.out.empty()) {
    if (const int status = open_outputs(opt, outputs); status >= 0) return status;
  }
  SimLoopOptions loop;
  loop.speed = opt.speed;
  loop.duration = opt.duration;
  loop.events = opt.events;
  loop.arm = opt.arm;
  Summary sum;
  Lwa4dVector last_acceleration = Lwa4dVector::Zero();
  bool ramped_up = false;
  const auto observe = [&](const SimStep& step) {
    const Cycle::Output& out = *step.out;
    const long k = step.k;
    const double t = step.t;
    sum.compute->record(step.compute);
    const Lwa4dVector& phi = *step.phi;
    const Pose<double> actual = chain.forward_kinematics(phi);
    const Eigen::Matrix<double, 6, 1> twist = chain.jacobian(phi) * *step.dphi;
    const double pe = (actual.x - out.reference.x).norm();
    const double oe = rotation_vector<double>(actual.q * out.reference.q.conjugate()).norm();
    if (!opt.out.empty()) {
      write_record({t0 + t, out.reference, actual, twist.head<3>(), twist.tail<3>(), pe, oe, phi, out.velocity,
                    out.acceleration, out.clock_time, out.sigma, out.limit, out.limiting_joint, out.state,
                    out.min_singular_value},
                   outputs.trajectory.file(), outputs.joints.file());
    }

    sum.max_speed = std::max({sum.max_speed, out.reference.v.cwiseAbs().maxCoeff(), twist.head<3>().cwiseAbs().maxCoeff()});
    sum.max_angular_speed = std::max(
        {sum.max_angular_speed, out.reference.omega.cwiseAbs().maxCoeff(), twist.tail<3>().cwiseAbs().maxCoeff()});
    sum.lo = sum.lo.cwiseMin(out.reference.x).cwiseMin(actual.x);
    sum.hi = sum.hi.cwiseMax(out.reference.x).cwiseMax(actual.x);
    sum.max_position = std::max(sum.max_position, pe);
    sum.max_orientation = std::max(sum.max_orientation, oe);
    sum.sum_position2 += pe * pe;
    sum.sum_orientation2 += oe * oe;
    for (int i = 0; i < kLwa4dDofs; ++i) {
      const double ratios[3] = {std::abs(out.velocity(i)) / limits.velocity(i),
                                std::abs(out.acceleration(i)) / limits.acceleration(i),
                                k == 0 ? 0.0 : std::abs(out.acceleration(i) - last_acceleration(i)) / kPeriod / limits.jerk(i)};
      double* best[3] = {&sum.max_velocity_ratio, &sum.max_acceleration_ratio, &sum.max_jerk_ratio};
      int* joint[3] = {&sum.max_velocity_joint, &sum.max_acceleration_joint, &sum.max_jerk_joint};
      for (int r = 0; r < 3; ++r) {
        if (ratios[r] > *best[r]) {
          *best[r] = ratios[r];
          *joint[r] = i;
        }
      }
      const double excursion = std::max(phi(i) - limits.upper(i), limits.lower(i) - phi(i));
      if (excursion > 0.0 && excursion > sum.worst_excursion) {
        sum.worst_excursion = excursion;
        sum.joint_past_limit = i;
      }
    }
    last_acceleration = out.acceleration;
    // The smallest speed factor after the first ramp up from rest (sigma starts at 0).
    if (out.state == TrackingState::Running && out.sigma_rate <= 0.0 && out.clock_time > t0) ramped_up = true;
    if (ramped_up && out.state == TrackingState::Running && out.sigma < sum.min_sigma && out.clock_time > t0 &&
        out.clock_time < trajectory->end_time()) {
      sum.min_sigma = out.sigma;
      sum.min_sigma_time = t0 + t;
    }
    if (out.limit != SpeedLimit::None && out.limiting_joint >= 0) {
      ++sum.limited_cycles;
      ++sum.limited_by[out.limiting_joint];
    }
    sum.damped += out.damped ? 1 : 0;
  };
  SimLoopResult run;
  std::string stream_summary;
  if (opt.stream) {
    if (const int status = run_streamed("sim", opt.input, opt.arrivals, opt.profile, *trajectory, start.phi, loop,
                                        observe, run, stream_summary);
        status >= 0) {
      return status;
    }
  } else if (const int status = run_sim_loop("sim", *trajectory, start.phi, loop, *cycle, observe, run); status >= 0) {
    return status;
  }
  const long cycles = run.cycles;
  const double finished_at = run.finished_at;
  struct {
    bool disable;
    std::int32_t reason_index;
    double clock_time;
  } out{run.stopped, run.reason_index, run.clock_time};
  const bool on_path = run.reason == StopReason::Completed || run.reason == StopReason::Request;

  const double n = static_cast<double>(cycles);
  const std::string name = opt.task.empty() ? opt.input : "task " + opt.task;
  std::printf("spb sim: %s, %d waypoints, %.3f s at 1 kHz (%ld cycles), kinematic LWA4D%s\n",
              printable(name, kPathEchoBytes).c_str(),
              trajectory->size(), static_cast<double>(cycles) * kPeriod, cycles,
              opt.arm.velocity_lag > 0.0 || opt.arm.position_noise > 0.0 ? " with lag/noise" : "");
  std::printf("  start configuration  found in %.3f s simulated (residual %.2g m, %.2g rad)\n",
              start.settle_time, start.position_error, start.orientation_error);
  std::printf("  ended                %s", out.disable ? to_string(run.reason) : "NOT stopped (cycle limit)");
  if (run.reason == StopReason::OutOfReach) std::printf(" (waypoint %d)", out.reason_index + 1);
  if (run.reason == StopReason::PositionLimit) std::printf(" (joint %d)", out.reason_index + 1);
  std::printf(" at t = %.3f s, trajectory time %.3f of %.3f s\n", t0 + static_cast<double>(cycles - 1) * kPeriod,
              out.clock_time, trajectory->end_time());
  if (finished_at >= 0.0) {
    std::printf("  duration             %.3f s to the end of the trajectory, planned %.3f s (%+.1f %%)\n", finished_at,
                planned, planned > 0.0 ? (finished_at / planned - 1.0) * 100.0 : 0.0);
  } else {
    std::printf("  duration             the end of the trajectory was not reached\n");
  }
  if (sum.limited_cycles > 0) {
    const long* most = std::max_element(std::begin(sum.limited_by), std::end(sum.limited_by));
    std::printf("  speed factor         min %.3f at t = %.3f s; held below %.3f by joint limits for %ld cycles, "
                "most by joint %d (%ld cycles)\n",
                sum.min_sigma, sum.min_sigma_time, opt.speed, sum.limited_cycles,
                static_cast<int>(most - std::begin(sum.limited_by)) + 1, *most);
  } else {
    std::printf("  speed factor         never limited by the joints (operator speed %.3f)\n", opt.speed);
  }
  std::printf("  position error       max %.3g m   rms %.3g m\n", sum.max_position, std::sqrt(sum.sum_position2 / n));
  std::printf("  orientation error    max %.3g rad   rms %.3g rad\n", sum.max_orientation,
              std::sqrt(sum.sum_orientation2 / n));
  std::printf("  joint velocity       max %.3f of its limit (joint %d: %.3f of %.3f rad/s)\n", sum.max_velocity_ratio,
              sum.max_velocity_joint + 1, sum.max_velocity_ratio * limits.velocity(sum.max_velocity_joint),
              limits.velocity(sum.max_velocity_joint));
  std::printf("  joint acceleration   max %.3f of its limit (joint %d: %.3f of %.3f rad/s^2)\n",
              sum.max_acceleration_ratio, sum.max_acceleration_joint + 1,
              sum.max_acceleration_ratio * limits.acceleration(sum.max_acceleration_joint),
              limits.acceleration(sum.max_acceleration_joint));
  std::printf("  joint jerk           max %.3f of its limit (joint %d: %.1f of %.1f rad/s^3)\n", sum.max_jerk_ratio,
              sum.max_jerk_joint + 1, sum.max_jerk_ratio * limits.jerk(sum.max_jerk_joint),
              limits.jerk(sum.max_jerk_joint));
  std::printf("  singularity          damped %ld cycles\n", sum.damped);
  if (opt.stream) std::printf("  stream               %s\n", stream_summary.c_str());
  if (sum.joint_past_limit >= 0) {
    std::printf("  joint limits         CROSSED: joint %d by %.3g rad\n", sum.joint_past_limit + 1, sum.worst_excursion);
  } else {
    std::printf("  joint limits         none crossed\n");
  }
  const auto us = [](std::chrono::nanoseconds d) { return static_cast<double>(d.count()) / 1e3; };
  std::printf("  compute per cycle    median %.2f us   p99 %.2f us   max %.2f us (tracking cycle)\n",
              us(sum.compute->quantile(0.5)), us(sum.compute->quantile(0.99)), us(sum.compute->max()));

  if (!opt.out.empty()) {
    std::string error;
    if (!outputs.trajectory.commit(error) || !outputs.joints.commit(error)) {
      std::fprintf(stderr, "spb sim: %s\n", error.c_str());
      return 1;
    }
    const std::string dir = printable(opt.out, kPathEchoBytes);
    std::printf("  wrote                %s/trajectory.csv, %s/joints.csv\n", dir.c_str(), dir.c_str());
    if (!write_plots(opt.out, name, *trajectory, sum, cycles, cycle->controller().config().s_min)) return 1;
    if (gnuplot_available()) {
      for (std::size_t i = kFirstPicture; i < std::size(kOutputNames); ++i) {
        std::printf("  plot                 %s/%s\n", dir.c_str(), kOutputNames[i]);
      }
    }
  }
  return on_path && out.disable ? 0 : 1;
}

}  // namespace spb::app
