// spb plan: samples a waypoint file into a trajectory CSV at a fixed rate.

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "spb/atomic_output_file.hpp"
#include "spb/joint_retiming.hpp"
#include "spb/lwa4d.hpp"
#include "spb/preflight.hpp"
#include "spb/commands.hpp"
#include "spb/printable.hpp"
#include "spb/sampling_grid.hpp"
#include "spb/strict_number.hpp"
#include "spb/time_parameterization.hpp"
#include "spb/trajectory.hpp"
#include "spb/waypoint_csv.hpp"

namespace spb::app {
namespace {

constexpr int kPlanCapacity = 256;
using PlanTrajectory = Trajectory<kPlanCapacity, double>;
using PlanTiming = TimeParameterization<kPlanCapacity, double>;

constexpr const char* kPlanHelp = R"(usage: spb plan WAYPOINTS.csv [--rate HZ] [-o OUT.csv] [--summary]
                [--profile parabolic|c2]
                [--max-speed V --max-accel A --max-angular-speed W --max-angular-accel B]
                [--max-jerk J --max-angular-jerk Z] [--emit-waypoints FILE]
                [--robot lwa4d]

Samples the spherical blend trajectory through the waypoints, from the first waypoint's
time to the last one's inclusive, at HZ samples per second (default 1000).

Input (CSV): a header naming the columns t,tb,x,y,z,qw,qx,qy,qz in any order, then one
waypoint per line. '#' starts a comment line; blank lines are skipped.
  t      waypoint time (s), strictly increasing
  tb     blend time (s), > 0; blends of neighbours must not overlap:
         t_j + tb_j/2 <= t_k - tb_k/2 (the first and last blends lie wholly inside [t0, tn])
  x,y,z  tool position in the world frame (m)
  qw..qz tool orientation, unit Hamilton quaternion (normalised if within 1e-6 of unit norm)
Without t and tb columns the times come from limits (the fastest timing found that keeps
|v|, |a|, |omega|, |d omega/dt| (and with --profile c2 the jerks, when limited) within
them at every instant), given as options or in a comment line of the file, options winning:
  # limits: max-speed=0.25 max-accel=0.5 max-angular-speed=0.8 max-angular-accel=2

Output (CSV, full double precision), one row per sample:
  t,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,ax,ay,az,dwx,dwy,dwz,region,index,jx,jy,jz,ddwx,ddwy,ddwz
  v: linear velocity (m/s); w: angular velocity, world frame (rad/s); a: linear acceleration
  (m/s^2); dw: angular acceleration (rad/s^2); region: blend, linear or hold; index: the
  waypoint the blend is around, or the first waypoint of the linear segment; j: linear jerk
  (m/s^3); ddw: angular jerk (rad/s^3), one-sided where the acceleration steps (parabolic).

Options:
  --rate HZ     samples per second (default 1000)
  -o FILE       write the samples to FILE instead of standard output
  --summary     print a short summary instead of the samples (unless -o is given)
  --profile P   blend profile: parabolic (the paper's, default; acceleration steps at blend
                ends and middles) or c2 (docs/c2-blends.md: acceleration continuous, jerk
                bounded, same linear regions)
  --max-speed V           linear speed limit (m/s)
  --max-accel A           linear acceleration limit (m/s^2)
  --max-angular-speed W   angular speed limit (rad/s)
  --max-angular-accel B   angular acceleration limit (rad/s^2)
  --max-jerk J            linear jerk limit (m/s^3; --profile c2 only; default none)
  --max-angular-jerk Z    angular jerk limit (rad/s^3; --profile c2 only; default none)
  --emit-waypoints FILE   write the timed waypoints (t,tb,x,y,z,qw,qx,qy,qz) to FILE

  --robot lwa4d          retime the path so that the Schunk LWA4D's joints keep their
                velocity and acceleration limits all along it, as tight as those limits
                allow (spb/joint_retiming.hpp): per segment time-scale factors on a closed-
                loop model of the arm from the start configuration at the first waypoint;
                the waypoints, lines, rotation axes and blends stay; then the result is
                verified with the tracking cycle as spb check does (and scaled as one if the
                check finds a joint above 100 % or all below 92 % of their limits). A file
                without t and tb columns is timed first from the limits given, or from
                max-speed=0.1 max-accel=0.5 max-angular-speed=0.5 max-angular-accel=2.
                At most 64 waypoints. --summary prints the retiming: the durations given,
                retimed, with one factor for the whole path, and with the tracking cycle's
                run-time speed factor (as spb sim), and how close the joints come to their
                limits

Limits are SI values from 1e-6 to 1e6. At most 1e8 samples are written.

Outputs appear whole or not at all: each is written to a temporary file in its folder and
renamed when complete; an output may not be the input file or the other output.

Exit status: 0 success, 2 invalid input or usage (one line on stderr: FILE:LINE: problem;
nothing written), 1 output error (one line on stderr; no output file left).
)";

const char* region_name(Region r) {
  switch (r) {
    case Region::Blend: return "blend";
    case Region::Linear: return "linear";
    case Region::Hold: return "hold";
  }
  return "?";
}

int usage_error(const std::string& message) {
  std::fprintf(stderr, "spb plan: %s (see spb plan --help)\n", message.c_str());
  return 2;
}

struct PlanOptions {
  std::string input;
  std::string output;
  double rate = 1000.0;
  bool summary = false;
  std::string emit_waypoints;
  BlendProfile profile = BlendProfile::Parabolic;
  bool robot = false;  // --robot lwa4d
  // Limits from the options; NaN when not given. The first four are required for timing.
  double limits[6] = {NAN, NAN, NAN, NAN, NAN, NAN};
};

constexpr std::int64_t kMaxSamples = 100'000'000;

bool parse_limit(const char* text, double& out) {
  return text != nullptr && parse_decimal_in(text, kMinLimit, kMaxLimit, out);
}

// Writes timed waypoints in the format spb plan reads.
void write_waypoints(std::FILE* f, const std::vector<Waypoint<double>>& waypoints) {
  std::fputs("t,tb,x,y,z,qw,qx,qy,qz\n", f);
  for (const Waypoint<double>& w : waypoints) {
    std::fprintf(f, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", w.t, w.tb, w.x.x(), w.x.y(),
                 w.x.z(), w.q.w(), w.q.x(), w.q.y(), w.q.z());
  }
}

// Returns -1 to continue, or an exit status.
int parse_options(int argc, char** argv, PlanOptions& o) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    if (arg == "--help" || arg == "-h") {
      std::fputs(kPlanHelp, stdout);
      return 0;
    } else if (arg == "--rate") {
      const char* v = value();
      if (v == nullptr || !parse_decimal_in(v, 0.0, 1e6, o.rate) || o.rate == 0.0) {
        return usage_error("--rate needs a rate in Hz, > 0 and <= 1e6");
      }
    } else if (arg == "-o") {
      const char* v = value();
      if (v == nullptr || *v == '\0') return usage_error("-o needs a file name");
      o.output = v;
    } else if (arg == "--summary") {
      o.summary = true;
    } else if (arg == "--profile") {
      const char* v = value();
      const std::string name = v != nullptr ? v : "";
      if (name == "parabolic") {
        o.profile = BlendProfile::Parabolic;
      } else if (name == "c2") {
        o.profile = BlendProfile::C2;
      } else {
        return usage_error("--profile needs parabolic or c2");
      }
    } else if (arg == "--robot") {
      const char* v = value();
      if (v == nullptr || std::string(v) != "lwa4d") return usage_error("--robot needs lwa4d (the only arm spb models)");
      o.robot = true;
    } else if (arg == "--emit-waypoints") {
      const char* v = value();
      if (v == nullptr || *v == '\0') return usage_error("--emit-waypoints needs a file name");
      o.emit_waypoints = v;
    } else if (const auto* name = std::find_if(std::begin(kLimitNames), std::end(kLimitNames),
                                               [&](const char* n) { return arg == std::string("--") + n; });
               name != std::end(kLimitNames)) {
      if (!parse_limit(value(), o.limits[name - std::begin(kLimitNames)])) {
        return usage_error(arg + " needs a number from 1e-6 to 1e6");
      }
    } else if (!arg.empty() && arg[0] == '-') {
      return usage_error("unknown option " + in_quotes(arg));
    } else if (o.input.empty()) {
      o.input = arg;
    } else {
      return usage_error("more than one waypoint file given");
    }
  }
  if (o.input.empty()) return usage_error("no waypoint file given");
  for (const std::string* output : {&o.output, &o.emit_waypoints}) {
    if (!output->empty() && same_file(*output, o.input)) {
      return usage_error("output " + in_quotes(*output, kPathEchoBytes) + " is the input file");
    }
  }
  if (!o.output.empty() && (o.output == o.emit_waypoints || same_file(o.output, o.emit_waypoints))) {
    return usage_error("-o and --emit-waypoints name the same file");
  }
  for (int k = kRequiredLimits; k < kLimitCount; ++k) {
    if (!std::isnan(o.limits[k]) && o.profile != BlendProfile::C2) {
      return usage_error(std::string("--") + kLimitNames[k] + " needs --profile c2 (the parabolic profile's jerk is unbounded)");
    }
  }
  return -1;
}

int output_failure(const std::string& message) {
  std::fprintf(stderr, "spb plan: %s\n", message.c_str());
  return 1;
}

// Flushes standard output; false after one line on stderr when anything written there was lost.
bool flush_stdout() {
  if (std::fflush(stdout) == 0 && std::ferror(stdout) == 0) return true;
  std::fprintf(stderr, "spb plan: cannot write standard output: %s\n", std::strerror(errno));
  return false;
}

void write_row(std::FILE* out, double t, const Sample<double>& s) {
  std::fprintf(out,
               "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,"
               "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%s,%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
               t, s.x.x(), s.x.y(), s.x.z(), s.q.w(), s.q.x(), s.q.y(), s.q.z(), s.v.x(), s.v.y(),
               s.v.z(), s.omega.x(), s.omega.y(), s.omega.z(), s.a.x(), s.a.y(), s.a.z(),
               s.alpha.x(), s.alpha.y(), s.alpha.z(), region_name(s.region), static_cast<int>(s.index),
               s.jerk.x(), s.jerk.y(), s.jerk.z(), s.angular_jerk.x(), s.angular_jerk.y(), s.angular_jerk.z());
}

// Initial workspace limits of an untimed file retimed with --robot (the retiming then sets
// each segment's time from the joints).
constexpr double kRobotInitialLimits[kRequiredLimits] = {0.1, 0.5, 0.5, 2.0};

// What --robot lwa4d did, for --summary.
struct RetimingSummary {
  double given = 0.0;            // t_n - t_0 as given or timed from workspace limits (s)
  double given_run = -1.0;       // the tracking cycle on the given path, to its end (s); -1: did not finish
  double given_need = 0.0;       // largest joint need of the given path (1: at a limit)
  double retimed = 0.0;          // t_n - t_0 retimed (s)
  double uniform = 0.0;          // one factor for the whole path, same largest need (s)
  double retimed_run = -1.0;     // the tracking cycle on the retimed path, to its end (s)
  double velocity_share[kLwa4dDofs] = {};
  double acceleration_share[kLwa4dDofs] = {};
  double need = 0.0;             // largest need of the retimed path
  int iterations = 0;            // retiming simulations
  int rescales = 0;              // uniform corrections after the check
};

// Lower and upper bound of the largest need after the check's correction, and its target.
constexpr double kNeedFloor = 0.92;
constexpr double kNeedTarget = 0.97;

// Retimes file.waypoints for the LWA4D (see --help). Returns -1, or an exit status after one
// line on stderr.
int retime_for_lwa4d(const PlanOptions& opt, WaypointFile& file, RetimingSummary& summary) {
  const std::string input = printable(opt.input, kPathEchoBytes);
  if (file.waypoints.size() > static_cast<std::size_t>(kDefaultTrajectoryCapacity)) {
    std::fprintf(stderr, "%s: --robot lwa4d retimes at most %d waypoints, the file has %zu\n", input.c_str(),
                 kDefaultTrajectoryCapacity, file.waypoints.size());
    return 2;
  }
  auto given = std::make_unique<TaskTrajectory>();
  if (const Status s = given->generate(file.waypoints, opt.profile); !s.ok()) {
    std::fprintf(stderr, "%s\n", describe_status(file, s).to_string().c_str());
    return 2;
  }
  Preflight before;
  if (const int status = run_preflight("plan", *given, 0.0, before); status >= 0) return status;
  if (!before.start_reached) {
    std::fprintf(stderr, "%s: waypoint 1 is out of reach of the LWA4D (closest: %.3g m, %.3g rad away)\n",
                 input.c_str(), before.start.position_error, before.start.orientation_error);
    return 2;
  }
  if (!before.completed) {
    // The tracking cycle slows down for every joint limit, so a stop is the geometry's.
    const int index = before.run.reason == StopReason::OutOfReach ? before.run.reason_index : -1;
    InputError e = describe_status(file, Status(Error::InvalidArgument, index));
    e.message = "the LWA4D cannot follow the path at any timing: the tracking cycle stopped, " +
                std::string(to_string(before.run.reason));
    if (before.run.reason == StopReason::PositionLimit) e.message += " of joint " + std::to_string(before.run.reason_index + 1);
    std::fprintf(stderr, "%s\n", e.to_string().c_str());
    return 2;
  }
  summary.given = given->end_time() - given->start_time();
  summary.given_run = before.run.finished_at;
  summary.given_need = before.check->need().value;

  const auto chain = lwa4d_chain<double>();
  const auto limits = lwa4d_limits<double>();
  auto retiming = std::make_unique<JointRetiming<kDefaultTrajectoryCapacity, kLwa4dDofs, double>>();
  std::vector<Waypoint<double>> out(file.waypoints.size());
  JointRetimingConfig<double> config;
  config.target = kNeedTarget;
  if (const Status s = retiming->retime(chain, file.waypoints, before.start.phi, limits, limits.acceleration, config, out);
      !s.ok()) {
    if (s.error() == Error::JointLimit && s.index() >= 0) {
      InputError e = describe_status(file, s);
      e.message = "the path drives a joint of the LWA4D into its position limit here";
      std::fprintf(stderr, "%s\n", e.to_string().c_str());
    } else if (s.error() == Error::InfeasibleLimits || s.index() < 0) {
      std::fprintf(stderr, "%s: no timing keeps the LWA4D's joints within their limits (%s)\n", input.c_str(),
                   to_string(s.error()));
    } else {
      std::fprintf(stderr, "%s\n", describe_status(file, s).to_string().c_str());
    }
    return 2;
  }
  summary.iterations = retiming->report().iterations;
  summary.uniform = retiming->report().uniform_duration;
  // The check: the tracking cycle's model (with its null-space motion) decides; scale the
  // whole path as one when it disagrees with the retiming's model.
  Preflight after;
  for (int attempt = 0;; ++attempt) {
    auto trajectory = std::make_unique<TaskTrajectory>();
    if (const Status s = trajectory->generate(out, opt.profile); !s.ok()) {
      std::fprintf(stderr, "%s: the retimed path is refused: %s (waypoint %d)\n", input.c_str(), to_string(s.error()),
                   static_cast<int>(s.index()) + 1);
      return 1;
    }
    if (const int status = run_preflight("plan", *trajectory, 0.0, after); status >= 0) return status;
    if (!after.completed) {
      std::fprintf(stderr, "%s: the LWA4D cannot follow the path at any timing: the tracking cycle stopped (%s)\n",
                   input.c_str(), to_string(after.run.reason));
      return 2;
    }
    const double need = after.check->need().value;
    summary.need = need;
    summary.retimed = trajectory->end_time() - trajectory->start_time();
    summary.retimed_run = after.run.finished_at;
    const bool within = after.feasible() && need <= 1.0 && need >= kNeedFloor;
    if (within || attempt == 6 || !(need > 0.0)) break;
    // A factor f on every duration divides velocities by f and the path's accelerations by f^2.
    const double f = need / kNeedTarget;
    const double t0 = out.front().t;
    for (auto& w : out) {
      w.t = t0 + (w.t - t0) * f;
      w.tb *= f;
    }
    ++summary.rescales;
  }
  if (!after.feasible()) {
    std::fprintf(stderr, "%s: the retimed path does not pass the check (%s); see spb check\n", input.c_str(),
                 to_string(after.check->first_problem().problem));
    return 1;
  }
  for (int i = 0; i < kLwa4dDofs; ++i) {
    summary.velocity_share[i] = after.check->need_velocity(i).value / limits.velocity(i);
    summary.acceleration_share[i] = after.check->need_acceleration(i).value / limits.acceleration(i);
  }
  file.waypoints = out;
  return -1;
}

void print_retiming(std::FILE* s, const RetimingSummary& r) {
  std::fprintf(s, "  retimed (lwa4d)  %.3f s, given %.3f s; one factor for the whole path: %.3f s\n", r.retimed, r.given,
               r.uniform);
  const auto seconds = [](double t) {
    char text[48];
    if (t < 0.0) return std::string("longer than its end");
    std::snprintf(text, sizeof text, "%.3f s", t);
    return std::string(text);
  };
  std::fprintf(s, "  tracking cycle   the given path takes %s, the retimed one %s (run-time speed factor, as spb sim)\n",
               seconds(r.given_run).c_str(), seconds(r.retimed_run).c_str());
  std::fprintf(s, "  joint need       largest %.1f %% of a limit (given path %.1f %%); velocity / acceleration per joint:",
               100.0 * r.need, 100.0 * r.given_need);
  for (int i = 0; i < kLwa4dDofs; ++i) {
    std::fprintf(s, " %d: %.0f/%.0f %%", i + 1, 100.0 * r.velocity_share[i], 100.0 * r.acceleration_share[i]);
  }
  std::fprintf(s, "\n  retiming         %d simulations, %d uniform corrections after the check\n", r.iterations,
               r.rescales);
}

}  // namespace

int plan_main(int argc, char** argv) {
  AtomicOutputFile::remove_temporaries_on_signals();
  PlanOptions opt;
  if (const int status = parse_options(argc, argv, opt); status >= 0) return status;

  WaypointFile file;
  InputError error;
  if (!read_waypoint_csv(opt.input, file, error)) {
    std::fprintf(stderr, "%s\n", error.to_string().c_str());
    return 2;
  }
  if (!file.has_times) {
    if (!limits_from_comments(file, opt.limits, error)) {
      std::fprintf(stderr, "%s\n", error.to_string().c_str());
      return 2;
    }
    for (int k = 0; k < kLimitCount; ++k) {
      if (k >= kRequiredLimits && !std::isnan(opt.limits[k]) && opt.profile != BlendProfile::C2) {
        std::fprintf(stderr, "%s: limits: %s needs --profile c2 (the parabolic profile's jerk is unbounded)\n",
                     opt.input.c_str(), kLimitNames[k]);
        return 2;
      }
      if (k < kRequiredLimits && std::isnan(opt.limits[k]) && opt.robot) {
        opt.limits[k] = kRobotInitialLimits[k];
      } else if (k < kRequiredLimits && std::isnan(opt.limits[k])) {
        std::fprintf(stderr, "%s: the file has no t and tb columns and no %s limit (--%s or # limits:)\n",
                     printable(opt.input, kPathEchoBytes).c_str(), kLimitNames[k], kLimitNames[k]);
        return 2;
      }
    }
    const auto optional = [](double v) { return std::isnan(v) ? std::numeric_limits<double>::infinity() : v; };
    const MotionLimits<double> limits{opt.limits[0], opt.limits[1], opt.limits[2], opt.limits[3],
                                      optional(opt.limits[4]), optional(opt.limits[5])};
    std::vector<PoseWaypoint<double>> poses(file.waypoints.size());
    for (std::size_t i = 0; i < poses.size(); ++i) {
      poses[i].x = file.waypoints[i].x;
      poses[i].q = file.waypoints[i].q;
    }
    auto timing = std::make_unique<PlanTiming>();
    if (const Status s = timing->compute(poses, limits, file.waypoints, opt.profile); !s.ok()) {
      std::fprintf(stderr, "%s\n", describe_status(file, s).to_string().c_str());
      return 2;
    }
  }
  RetimingSummary retimed;
  if (opt.robot) {
    if (const int status = retime_for_lwa4d(opt, file, retimed); status >= 0) return status;
  }
  auto trajectory = std::make_unique<PlanTrajectory>();
  if (const Status s = trajectory->generate(file.waypoints, opt.profile); !s.ok()) {
    std::fprintf(stderr, "%s\n", describe_status(file, s).to_string().c_str());
    return 2;
  }

  const double t0 = trajectory->start_time();
  const double tn = trajectory->end_time();
  SamplingGrid grid;
  if (std::string problem; !make_sampling_grid(t0, tn, opt.rate, kMaxSamples, grid, problem)) {
    std::fprintf(stderr, "%s: %s\n", printable(opt.input, kPathEchoBytes).c_str(), problem.c_str());
    return 2;
  }
  const bool write_samples = !opt.summary || !opt.output.empty();

  std::string output_error;
  AtomicOutputFile waypoints_file, samples_file;
  if (!opt.emit_waypoints.empty()) {
    if (!waypoints_file.open(opt.emit_waypoints, output_error)) return output_failure(output_error);
    write_waypoints(waypoints_file.file(), file.waypoints);
  }
  std::FILE* out = stdout;
  if (write_samples && !opt.output.empty()) {
    if (!samples_file.open(opt.output, output_error)) return output_failure(output_error);
    out = samples_file.file();
  }
  if (write_samples) {
    std::fputs("t,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,ax,ay,az,dwx,dwy,dwz,region,index,jx,jy,jz,ddwx,ddwy,ddwz\n", out);
  }

  double max_speed = 0, max_angular_speed = 0, max_accel = 0, max_angular_accel = 0, path = 0;
  double max_jerk = 0, max_angular_jerk = 0;
  long long rows = 0, blend_rows = 0;
  TrajectoryCursor cursor;
  Eigen::Vector3d previous_x = trajectory->waypoint(0).x;
  auto emit = [&](double t) {
    const Sample<double> s = trajectory->sample(t, cursor);
    if (write_samples) write_row(out, t, s);
    max_speed = std::max(max_speed, s.v.norm());
    max_angular_speed = std::max(max_angular_speed, s.omega.norm());
    max_accel = std::max(max_accel, s.a.norm());
    max_angular_accel = std::max(max_angular_accel, s.alpha.norm());
    max_jerk = std::max(max_jerk, s.jerk.norm());
    max_angular_jerk = std::max(max_angular_jerk, s.angular_jerk.norm());
    path += (s.x - previous_x).norm();
    previous_x = s.x;
    ++rows;
    if (s.region == Region::Blend) ++blend_rows;
  };
  for (std::int64_t k = 0; k <= grid.steps && !(write_samples && std::ferror(out)); ++k) emit(grid.time(k));
  if (grid.end_off_grid) emit(tn);

  if (!opt.emit_waypoints.empty() && !waypoints_file.commit(output_error)) return output_failure(output_error);
  if (write_samples && out != stdout && !samples_file.commit(output_error)) return output_failure(output_error);
  if (write_samples && out == stdout && !flush_stdout()) return 1;
  if (opt.summary) {
    std::FILE* s = out == stdout && write_samples ? stderr : stdout;
    std::fprintf(s, "spb plan: %s\n", printable(opt.input, kPathEchoBytes).c_str());
    std::fprintf(s, "  waypoints        %d (plus 2 virtual end waypoints)\n", trajectory->size());
    std::fprintf(s, "  duration         %.3f s (t = %.3f .. %.3f)\n", tn - t0, t0, tn);
    std::fprintf(s, "  samples          %lld at %.0f Hz, %lld in blends\n", rows, opt.rate, blend_rows);
    std::fprintf(s, "  path length      %.4f m\n", path);
    std::fprintf(s, "  max speed        %.4f m/s, max acceleration %.4f m/s^2\n", max_speed, max_accel);
    std::fprintf(s, "  max angular      %.4f rad/s, max angular acceleration %.4f rad/s^2\n",
                 max_angular_speed, max_angular_accel);
    std::fprintf(s, "  profile          %s: max jerk %.4f m/s^3, max angular jerk %.4f rad/s^3%s\n",
                 opt.profile == BlendProfile::C2 ? "c2" : "parabolic", max_jerk, max_angular_jerk,
                 opt.profile == BlendProfile::C2 ? "" : " (between acceleration steps)");
    if (opt.robot) print_retiming(s, retimed);
    if (s == stdout && !flush_stdout()) return 1;
  }
  return 0;
}

}  // namespace spb::app
