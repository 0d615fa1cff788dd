// spb move: a synchronised joint-space move of the LWA4D (spb::JointMove) to a configuration
// given in degrees, run in simulated time at 1 kHz on the kinematic arm of port/sim; with
// --drives, spb run --move-to does it against drives in real time.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <numbers>
#include <vector>

#include "spb/commands.hpp"
#include "spb/joint_move.hpp"
#include "spb/lwa4d.hpp"
#include "spb/port/sim/kinematic_arm.hpp"

namespace spb::app {
namespace {

using Vector = Eigen::Matrix<double, kLwa4dDofs, 1>;
constexpr double kPeriod = 0.001;
constexpr long long kPeriodNs = 1'000'000;
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kPositionGain = 20.0;  // 1/s, pulls the measured joints back onto the move

constexpr const char* kMoveHelp = R"(usage: spb move --deg A,B,C,D,E,F,G [--from-deg A,B,C,D,E,F,G]
       spb move --deg A,B,C,D,E,F,G --drives sim|canopen [spb run's drive and loop options]

Moves the seven joints of a simulated Schunk LWA4D from --from-deg (default all 0) to --deg
(degrees, joint 1 first) at rest to rest: all joints start and stop together, each within its
velocity limit (0.436, 0.436, 0.419, 0.419, 0.436, 1.257, 1.257 rad/s), acceleration limit
(2.79, 2.79, 2.65, 2.65, 2.79, 8.73, 8.73 rad/s^2) and jerk limit (acceleration / 0.2 s), in
the shortest time those bounds allow. Runs at 1 kHz of simulated time on the kinematic arm.

Prints: the duration, the joint that sets it, each joint's peak velocity and acceleration as a
share of its limit, and the final position error.

With --drives the move runs against drives, in spb run's real-time loop (spb run --move-to,
the move of --move-to-start: jerk-bounded too, with position feedback, operator commands and
the stops), from wherever the arm stands: --drives sim [--from-deg ...], or --drives canopen
--iface IFACE [--mode ...] [--exchange-ms N] ... for commissioning an arm over its bus.

Exit status: 0 success, 2 invalid input or usage (a target outside the joint limits names the
joint), 1 runtime failure.
)";

// Seven comma-separated degrees within +-360 into radians; false on anything else.
bool parse_degrees(const char* text, Vector& out) {
  const char* p = text;
  for (int i = 0; i < kLwa4dDofs; ++i) {
    char* end = nullptr;
    const double deg = std::strtod(p, &end);
    if (end == p || !std::isfinite(deg) || std::abs(deg) > 360.0) return false;
    out(i) = deg * kDeg;
    if (*end != (i + 1 < kLwa4dDofs ? ',' : '\0')) return false;
    p = end + 1;
  }
  return true;
}

int usage_error(const char* what) {
  std::fprintf(stderr, "spb move: %s (see spb move --help)\n", what);
  return 2;
}

}  // namespace

int move_main(int argc, char** argv) {
  // Against drives (--drives sim|canopen ...): the move in the real-time loop of spb run.
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--drives") != 0) continue;
    std::vector<char*> args{const_cast<char*>("run")};
    static char move_to[] = "--move-to";
    for (int j = 1; j < argc; ++j) {
      if (std::strcmp(argv[j], "--deg") == 0) {
        args.push_back(move_to);
      } else {
        args.push_back(argv[j]);
      }
    }
    args.push_back(nullptr);
    return run_main(static_cast<int>(args.size()) - 1, args.data());
  }
  Vector from = Vector::Zero();
  Vector to = Vector::Zero();
  bool has_target = false;
  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    if (std::strcmp(a, "--help") == 0 || std::strcmp(a, "-h") == 0) {
      std::fputs(kMoveHelp, stdout);
      return 0;
    }
    const bool deg = std::strcmp(a, "--deg") == 0;
    if (deg || std::strcmp(a, "--from-deg") == 0) {
      if (i + 1 >= argc || !parse_degrees(argv[++i], deg ? to : from)) {
        return usage_error(deg ? "--deg: expected 7 comma-separated degrees" : "--from-deg: expected 7 comma-separated degrees");
      }
      has_target = has_target || deg;
      continue;
    }
    std::fprintf(stderr, "spb move: unknown option '%s' (see spb move --help)\n", a);
    return 2;
  }
  if (!has_target) return usage_error("--deg is required");

  const JointLimits<kLwa4dDofs, double> limits = lwa4d_limits<double>();
  const Vector acceleration = lwa4d_move_acceleration_limits<double>();
  JointMove<kLwa4dDofs, double> move;
  if (const Status s = move.plan(from, to, limits, acceleration, lwa4d_move_jerk_limits<double>()); !s.ok()) {
    const int j = s.index();
    if (s.error() == Error::JointLimit && j >= 0) {
      std::fprintf(stderr, "spb move: --deg: joint %d at %.3f deg is outside its limits [%.3f, %.3f] deg\n", j + 1,
                   to(j) / kDeg, limits.lower(j) / kDeg, limits.upper(j) / kDeg);
    } else {
      std::fprintf(stderr, "spb move: %s (joint %d)\n", to_string(s.error()), j + 1);
    }
    return 2;
  }

  port::sim::KinematicArm arm(from);
  if (const Status s = arm.enable(); !s.ok()) return 1;
  Vector peak_velocity = Vector::Zero();
  Vector peak_acceleration = Vector::Zero();
  Vector previous = Vector::Zero();
  const auto cycles = static_cast<long>(std::ceil(move.duration() / kPeriod)) + 1;
  for (long k = 0; k <= cycles; ++k) {
    if (const Status s = arm.update(hal::Nanoseconds(k * kPeriodNs)); !s.ok()) {
      std::fprintf(stderr, "spb move: arm update: %s\n", to_string(s.error()));
      return 1;
    }
    // The mean velocity of the move over the next period, plus a correction of what the drives
    // did not follow.
    const Vector now = move.sample(static_cast<double>(k) * kPeriod).position;
    const Vector next = move.sample(static_cast<double>(k + 1) * kPeriod).position;
    const Vector command = (next - now) / kPeriod + kPositionGain * (now - arm.read().position);
    if (const Status s = arm.command_velocity(command); !s.ok()) {
      std::fprintf(stderr, "spb move: command: %s\n", to_string(s.error()));
      return 1;
    }
    peak_velocity = peak_velocity.cwiseMax(command.cwiseAbs().cwiseQuotient(limits.velocity));
    peak_acceleration =
        peak_acceleration.cwiseMax((command - previous).cwiseAbs().cwiseQuotient(acceleration) / kPeriod);
    previous = command;
  }
  std::printf("spb move: %.3f s at 1 kHz simulated, set by joint %d\n", move.duration(), move.slowest_joint() + 1);
  for (int i = 0; i < kLwa4dDofs; ++i) {
    std::printf("  joint %d  %9.3f -> %9.3f deg  velocity %5.1f %%  acceleration %5.1f %% of its limit\n", i + 1,
                from(i) / kDeg, to(i) / kDeg, 100.0 * peak_velocity(i), 100.0 * peak_acceleration(i));
  }
  std::printf("  final position error %.3g rad\n", (arm.true_position() - to).cwiseAbs().maxCoeff());
  return 0;
}

}  // namespace spb::app
