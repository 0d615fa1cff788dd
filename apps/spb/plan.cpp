// spb plan: samples a waypoint file into a trajectory CSV at a fixed rate.

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>

#include "spb/commands.hpp"
#include "spb/trajectory.hpp"
#include "spb/waypoint_csv.hpp"

namespace spb::app {
namespace {

constexpr int kPlanCapacity = 256;
using PlanTrajectory = Trajectory<kPlanCapacity, double>;

constexpr const char* kPlanHelp = R"(usage: spb plan WAYPOINTS.csv [--rate HZ] [-o OUT.csv] [--summary]

Samples the spherical parabolic blend trajectory through the waypoints, from the first
waypoint's time to the last one's inclusive, at HZ samples per second (default 1000).

Input (CSV): a header naming the columns t,tb,x,y,z,qw,qx,qy,qz in any order, then one
waypoint per line. '#' starts a comment line; blank lines are skipped.
  t      waypoint time (s), strictly increasing
  tb     blend time (s), > 0; blends of neighbours must not overlap:
         t_j + tb_j/2 <= t_k - tb_k/2 (the first and last blends lie wholly inside [t0, tn])
  x,y,z  tool position in the world frame (m)
  qw..qz tool orientation, unit Hamilton quaternion (normalised if within 1e-6 of unit norm)

Output (CSV, full double precision), one row per sample:
  t,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,ax,ay,az,dwx,dwy,dwz,region,index
  v: linear velocity (m/s); w: angular velocity, world frame (rad/s); a: linear acceleration
  (m/s^2); dw: angular acceleration (rad/s^2); region: blend, linear or hold; index: the
  waypoint the blend is around, or the first waypoint of the linear segment.

Options:
  --rate HZ     samples per second (default 1000)
  -o FILE       write the samples to FILE instead of standard output
  --summary     print a short summary instead of the samples (unless -o is given)

Exit status: 0 success, 2 invalid input or usage (one line on stderr: FILE:LINE: problem),
1 output error.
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
};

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
      char* end = nullptr;
      o.rate = v != nullptr ? std::strtod(v, &end) : 0.0;
      if (v == nullptr || *end != '\0' || !std::isfinite(o.rate) || o.rate <= 0.0 || o.rate > 1e6) {
        return usage_error("--rate needs a rate in Hz, > 0 and <= 1e6");
      }
    } else if (arg == "-o") {
      const char* v = value();
      if (v == nullptr) return usage_error("-o needs a file name");
      o.output = v;
    } else if (arg == "--summary") {
      o.summary = true;
    } else if (!arg.empty() && arg[0] == '-') {
      return usage_error("unknown option '" + arg + "'");
    } else if (o.input.empty()) {
      o.input = arg;
    } else {
      return usage_error("more than one waypoint file given");
    }
  }
  if (o.input.empty()) return usage_error("no waypoint file given");
  return -1;
}

void write_row(std::FILE* out, double t, const Sample<double>& s) {
  std::fprintf(out,
               "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,"
               "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%s,%d\n",
               t, s.x.x(), s.x.y(), s.x.z(), s.q.w(), s.q.x(), s.q.y(), s.q.z(), s.v.x(), s.v.y(),
               s.v.z(), s.omega.x(), s.omega.y(), s.omega.z(), s.a.x(), s.a.y(), s.a.z(),
               s.alpha.x(), s.alpha.y(), s.alpha.z(), region_name(s.region), static_cast<int>(s.index));
}

}  // namespace

int plan_main(int argc, char** argv) {
  PlanOptions opt;
  if (const int status = parse_options(argc, argv, opt); status >= 0) return status;

  WaypointFile file;
  InputError error;
  if (!read_waypoint_csv(opt.input, file, error)) {
    std::fprintf(stderr, "%s\n", error.to_string().c_str());
    return 2;
  }
  if (!file.has_times) {
    std::fprintf(stderr, "%s: the file has no t and tb columns\n", opt.input.c_str());
    return 2;
  }
  auto trajectory = std::make_unique<PlanTrajectory>();
  if (const Status s = trajectory->generate(file.waypoints); !s.ok()) {
    std::fprintf(stderr, "%s\n", describe_status(file, s).to_string().c_str());
    return 2;
  }

  const double t0 = trajectory->start_time();
  const double tn = trajectory->end_time();
  const double dt = 1.0 / opt.rate;
  const auto steps = static_cast<long long>(std::floor((tn - t0) * opt.rate + 1e-9));
  const bool write_samples = !opt.summary || !opt.output.empty();

  std::FILE* out = stdout;
  if (write_samples && !opt.output.empty()) {
    out = std::fopen(opt.output.c_str(), "w");
    if (out == nullptr) {
      std::fprintf(stderr, "spb plan: cannot write '%s': %s\n", opt.output.c_str(), std::strerror(errno));
      return 1;
    }
  }
  if (write_samples) {
    std::fputs("t,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,ax,ay,az,dwx,dwy,dwz,region,index\n", out);
  }

  double max_speed = 0, max_angular_speed = 0, max_accel = 0, max_angular_accel = 0, path = 0;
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
    path += (s.x - previous_x).norm();
    previous_x = s.x;
    ++rows;
    if (s.region == Region::Blend) ++blend_rows;
  };
  for (long long k = 0; k <= steps; ++k) emit(t0 + static_cast<double>(k) * dt);
  if (t0 + static_cast<double>(steps) * dt < tn - 1e-12) emit(tn);

  if (write_samples && out != stdout && std::fclose(out) != 0) {
    std::fprintf(stderr, "spb plan: error writing '%s'\n", opt.output.c_str());
    return 1;
  }
  if (write_samples && out == stdout && std::fflush(stdout) != 0) return 1;
  if (opt.summary) {
    std::FILE* s = out == stdout && write_samples ? stderr : stdout;
    std::fprintf(s, "spb plan: %s\n", opt.input.c_str());
    std::fprintf(s, "  waypoints        %d (plus 2 virtual end waypoints)\n", trajectory->size());
    std::fprintf(s, "  duration         %.3f s (t = %.3f .. %.3f)\n", tn - t0, t0, tn);
    std::fprintf(s, "  samples          %lld at %.0f Hz, %lld in blends\n", rows, opt.rate, blend_rows);
    std::fprintf(s, "  path length      %.4f m\n", path);
    std::fprintf(s, "  max speed        %.4f m/s, max acceleration %.4f m/s^2\n", max_speed, max_accel);
    std::fprintf(s, "  max angular      %.4f rad/s, max angular acceleration %.4f rad/s^2\n",
                 max_angular_speed, max_angular_accel);
  }
  return 0;
}

}  // namespace spb::app
