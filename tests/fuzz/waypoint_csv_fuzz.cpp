// libFuzzer target for the waypoint file reader of the spb program (apps/spb/waypoint_csv.cpp)
// and the "# limits:" line, followed by what spb plan does with an accepted file: timing from
// the limits, trajectory generation and the sampling grid. It must never crash; a refusal is
// one printable line of bounded length; an accepted file holds only finite values within the
// reader's bounds; a trajectory that passes the sampling grid samples finite.
//
// Input: the first byte picks a prefix (so that fuzzing starts past the header), the rest is
// the file: 0 none, 1 the timed header, 2 the untimed header and a valid limits line, 3 the
// untimed header. ctest runs it for a few seconds (label fuzz). Longer, by hand:
//   cmake --build build/dev --target waypoint_csv_fuzz
//   mkdir -p build/fuzz-corpus-csv && build/dev/tests/fuzz/waypoint_csv_fuzz -max_total_time=1800 \
//     -max_len=4096 -dict=tests/fuzz/waypoint_csv.dict build/fuzz-corpus-csv

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "spb/sampling_grid.hpp"
#include "spb/time_parameterization.hpp"
#include "spb/trajectory.hpp"
#include "spb/waypoint_csv.hpp"

namespace {

namespace app = spb::app;

constexpr int kCapacity = 256;
constexpr std::size_t kMaxMessageBytes = 1200;

void check(bool condition) {
  if (!condition) std::abort();
}

void check_message(const app::InputError& error) {
  const std::string text = error.to_string();
  check(!error.message.empty() && text.size() <= kMaxMessageBytes);
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    check(u >= 0x20 && u != 0x7F);
  }
}

void check_file(const app::WaypointFile& file) {
  check(file.waypoints.size() == file.lines.size());
  for (std::size_t i = 0; i < file.waypoints.size(); ++i) {
    const auto& w = file.waypoints[i];
    check(i == 0 || file.lines[i] > file.lines[i - 1]);
    for (int k = 0; k < 3; ++k) check(std::isfinite(w.x(k)) && std::abs(w.x(k)) <= app::kMaxWaypointPosition);
    check(std::isfinite(w.q.w()) && std::isfinite(w.q.x()) && std::isfinite(w.q.y()) && std::isfinite(w.q.z()));
    if (file.has_times) {
      check(std::abs(w.t) <= app::kMaxWaypointTime && std::abs(w.tb) <= app::kMaxWaypointTime);
    }
  }
}

void check_samples(const spb::Trajectory<kCapacity, double>& trajectory, const app::SamplingGrid& grid) {
  const double times[] = {grid.t0, grid.time(grid.steps / 2), grid.time(grid.steps), grid.tn};
  for (const double t : times) {
    const spb::Sample<double> s = trajectory.sample(t);
    check(s.x.allFinite() && s.v.allFinite() && s.a.allFinite() && s.omega.allFinite() && s.alpha.allFinite());
    check(std::abs(s.q.norm() - 1.0) < 1e-6);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  static const std::string_view kPrefixes[] = {
      "", "t,tb,x,y,z,qw,qx,qy,qz\n",
      "x,y,z,qw,qx,qy,qz\n# limits: max-speed=0.25 max-accel=0.5 max-angular-speed=0.8 max-angular-accel=2\n",
      "x,y,z,qw,qx,qy,qz\n"};
  const std::string text =
      std::string(kPrefixes[data[0] % 4]) + std::string(reinterpret_cast<const char*>(data + 1), size - 1);

  app::WaypointFile file;
  app::InputError error;
  if (!app::parse_waypoint_csv(text, "fuzz.csv", file, error)) {
    check_message(error);
    return 0;
  }
  check_file(file);
  if (!file.has_times) {
    double limits[app::kLimitCount];
    for (double& l : limits) l = std::numeric_limits<double>::quiet_NaN();
    if (!app::limits_from_comments(file, limits, error)) {
      check_message(error);
      return 0;
    }
    for (int k = 0; k < app::kLimitCount; ++k) {
      if (std::isnan(limits[k])) {
        if (k < app::kRequiredLimits) return 0;
        continue;
      }
      check(limits[k] >= app::kMinLimit && limits[k] <= app::kMaxLimit);
    }
    if (file.waypoints.size() > static_cast<std::size_t>(kCapacity)) return 0;
    std::vector<spb::PoseWaypoint<double>> poses(file.waypoints.size());
    for (std::size_t i = 0; i < poses.size(); ++i) {
      poses[i].x = file.waypoints[i].x;
      poses[i].q = file.waypoints[i].q;
    }
    static auto timing = std::make_unique<spb::TimeParameterization<kCapacity, double>>();
    const spb::MotionLimits<double> motion{limits[0], limits[1], limits[2], limits[3]};
    if (const spb::Status s = timing->compute(poses, motion, file.waypoints); !s.ok()) {
      check_message(app::describe_status(file, s));
      return 0;
    }
  }
  static auto trajectory = std::make_unique<spb::Trajectory<kCapacity, double>>();
  if (const spb::Status s = trajectory->generate(file.waypoints); !s.ok()) {
    check_message(app::describe_status(file, s));
    return 0;
  }
  app::SamplingGrid grid;
  std::string problem;
  if (!app::make_sampling_grid(trajectory->start_time(), trajectory->end_time(), 1000.0, 100'000'000, grid, problem)) {
    check(!problem.empty() && problem.find('\n') == std::string::npos);
    return 0;
  }
  check(grid.samples() >= 1 && grid.samples() <= 100'000'000);
  check_samples(*trajectory, grid);
  return 0;
}
