// The tracking cycle on a virtual clock: an ideal velocity-commanded LWA4D (phi += v dt) driven
// by update() once per simulated millisecond. Checked every cycle: the command is bounded in
// velocity, acceleration and jerk from the first cycle on and keeps the position limits; the
// reference is the path at the clock time, with sigma-scaled derivatives; tracking stays on the
// path through slow-downs, pauses and stops; faults end in the joint-space stop with their
// reason.

#include "spb/tracking_cycle.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include "spb/lwa4d.hpp"
#include "tracking_cycle_checks.hpp"

namespace {

using Vector7 = Eigen::Matrix<double, 7, 1>;
using Cycle = spb::TrackingCycle<7, double>;
using Traj = spb::Trajectory<spb::kDefaultTrajectoryCapacity, double>;

constexpr double kDt = 0.001;

// The examples/fig5.csv waypoints: 2 s apart, faster than the LWA4D's joints allow.
std::vector<spb::Waypoint<double>> fig5_file() {
  const double rows[5][9] = {
      {0, 0.5, 0.45, 0.00, 0.55, 0, 0, 0.70710678118654757, -0.70710678118654746},
      {2, 0.5, 0.45, 0.10, 0.55, -0.1106158710412371, -0.1106158710412372, 0.69840112333371041, -0.69840112333371029},
      {4, 0.5, 0.40, 0.10, 0.60, -0.1106158710412371, -0.1106158710412372, -0.69840112333371041, 0.69840112333371029},
      {6, 0.5, 0.40, -0.05, 0.60, 0.15643446504023087, 0, 0, -0.98768834059513777},
      {8, 0.5, 0.45, 0.00, 0.55, 0, 0, 0, 1}};
  std::vector<spb::Waypoint<double>> w;
  for (const auto& r : rows) {
    spb::Waypoint<double> p;
    p.t = r[0];
    p.tb = r[1];
    p.x = Eigen::Vector3d(r[2], r[3], r[4]);
    p.q = Eigen::Quaterniond(r[5], r[6], r[7], r[8]).normalized();
    w.push_back(p);
  }
  return w;
}

// Joint angles whose flange pose is `target` (damped least squares from the nominal pose).
Vector7 solve(const spb::Chain<7, double>& chain, const spb::Pose<double>& target) {
  spb::WorkspaceController<7, double> c(chain);
  EXPECT_TRUE(c.configure({}, spb::lwa4d_limits<double>(), spb::lwa4d_nominal<double>()).ok());
  Vector7 phi = spb::lwa4d_nominal<double>();
  spb::WorkspaceController<7, double>::Command cmd;
  for (int k = 0; k < 30000; ++k) {
    EXPECT_TRUE(c.step(spb::hold_reference(target), phi, cmd).ok());
    if (cmd.position_error < 1e-10 && cmd.orientation_error < 1e-10) break;
    phi += cmd.velocity * 1e-3;
  }
  return phi;
}

struct Record {
  std::vector<Cycle::Output> out;
  std::vector<Vector7> phi;  // true joint angles after each cycle's command
  spb::StopReason reason = spb::StopReason::None;
  double max_position_error = 0.0;      // while running, reference vs flange
  double max_orientation_error = 0.0;
  double end_time = 0.0;                // first real time the clock reached the end (-1: never)
};

// What happens at a cycle of a scripted run.
struct Script {
  long pause_at = -1, resume_at = -1, stop_at = -1, skip_at = -1, stale_from = -1, fault_at = -1;
  long skip = 0;
  long max_cycles = 60000;
  // > 1: a loaded host; about one cycle in ten comes 2 to max_gap periods after the last (a
  // fixed pseudo-random sequence), the arm holding the last command through the gap.
  int max_gap = 1;
};

Record simulate(const Traj& path, const Vector7& start, const Script& script = {}, double speed = 1.0) {
  static const spb::Chain<7, double> chain = spb::lwa4d_chain<double>();
  Cycle cycle(chain);
  EXPECT_TRUE(cycle.configure({}, {}, spb::lwa4d_limits<double>(), spb::lwa4d_nominal<double>()).ok());
  EXPECT_TRUE(cycle.start(path, speed).ok());
  Record run;
  run.end_time = -1.0;
  Vector7 phi = start;
  Cycle::Input in;
  std::uint64_t index = 0;
  std::int64_t stamp = 0;
  std::uint32_t seed = 12345;
  int gap = 1;
  for (long k = 0; k < script.max_cycles; ++k) {
    if (k == script.skip_at) index += static_cast<std::uint64_t>(script.skip);
    index += static_cast<std::uint64_t>(gap - 1);
    in.position = phi;
    in.valid = true;
    if (script.stale_from < 0 || k < script.stale_from) stamp = k;
    in.stamp = std::chrono::milliseconds(stamp);
    in.cycle = index++;
    in.drive_fault = k == script.fault_at;
    in.command = k == script.pause_at    ? spb::OperatorCommand::Pause
                 : k == script.resume_at ? spb::OperatorCommand::Resume
                 : k == script.stop_at   ? spb::OperatorCommand::Stop
                                         : spb::OperatorCommand::None;
    Cycle::Output out;
    if (!run.out.empty() && run.out.back().finished && script.stop_at < 0) {
      cycle.request_stop(spb::StopReason::Completed);
    }
    cycle.update(in, out);
    if (out.finished && run.end_time < 0.0) run.end_time = static_cast<double>(k) * kDt;
    if (out.state == spb::TrackingState::Running) {
      run.max_position_error = std::max(run.max_position_error, out.position_error);
      run.max_orientation_error = std::max(run.max_orientation_error, out.orientation_error);
    }
    gap = 1;
    if (script.max_gap > 1) {
      seed = seed * 1664525u + 1013904223u;
      if ((seed >> 8) % 10 == 0) gap = 2 + static_cast<int>((seed >> 16) % static_cast<std::uint32_t>(script.max_gap - 1));
    }
    if (!out.disable) phi += out.velocity * (kDt * gap);
    run.out.push_back(out);
    run.phi.push_back(phi);
    if (out.disable) break;
  }
  run.reason = cycle.reason();
  return run;
}

using spb::test::expect_bounded;

Traj make(const std::vector<spb::Waypoint<double>>& w) {
  Traj t;
  EXPECT_TRUE(t.generate(w).ok());
  return t;
}

spb::Pose<double> first_pose(const std::vector<spb::Waypoint<double>>& w) {
  return spb::Pose<double>{w[0].x, w[0].q};
}

// Random reachable waypoints, 3-6 of them, some spacings too short for the joints.
std::vector<spb::Waypoint<double>> random_waypoints(std::mt19937& rng, Vector7& start) {
  const int n = 3 + static_cast<int>(rng() % 4);
  return spb::test::reachable_waypoints(rng, n, 3.0, start);
}

TEST(TrackingCycle, RandomReachablePathsCompleteOnThePathWithBoundedCommands) {
  std::mt19937 rng(13);
  int slowed = 0;
  for (int trial = 0; trial < 6; ++trial) {
    Vector7 start;
    const auto w = random_waypoints(rng, start);
    const Traj path = make(w);
    const Record run = simulate(path, start);
    SCOPED_TRACE(trial);
    expect_bounded(run);
    EXPECT_EQ(run.reason, spb::StopReason::Completed);
    EXPECT_LE(run.max_position_error, 1e-3);
    EXPECT_LE(run.max_orientation_error, 0.01);
    ASSERT_GE(run.end_time, 0.0);
    if (run.end_time > path.end_time() + 0.01) ++slowed;
  }
  EXPECT_GT(slowed, 0) << "no trial needed slowing down: the test does not exercise the governor";
}

TEST(TrackingCycle, TheFig5FileSlowsDownAndStaysOnThePath) {
  const auto w = fig5_file();
  const Traj path = make(w);
  const Record run = simulate(path, solve(spb::lwa4d_chain<double>(), first_pose(w)));
  expect_bounded(run);
  EXPECT_EQ(run.reason, spb::StopReason::Completed);
  EXPECT_LE(run.max_position_error, 1e-3);
  EXPECT_LE(run.max_orientation_error, 0.01);
  EXPECT_GT(run.end_time, path.end_time() * 1.2) << "fig5 at 2 s spacing is too fast for the joints";
  double min_sigma = 1.0;
  for (const auto& o : run.out) {
    if (o.state == spb::TrackingState::Running && o.clock_time > 0.5 && o.clock_time < 7.5) {
      min_sigma = std::min(min_sigma, o.sigma);
    }
  }
  EXPECT_LT(min_sigma, 0.9);
}

TEST(TrackingCycle, TheReferenceIsThePathAtTheClockTimeWithSigmaScaledDerivatives) {
  const auto w = fig5_file();
  const Traj path = make(w);
  Script s;
  s.pause_at = 2500;
  s.resume_at = 4000;
  const Record run = simulate(path, solve(spb::lwa4d_chain<double>(), first_pose(w)), s);
  ASSERT_GT(run.out.size(), 5000U);
  double worst_v = 0.0;
  double worst_a = 0.0;
  for (std::size_t k = 1; k + 1 < run.out.size(); ++k) {
    const Cycle::Output& o = run.out[k];
    if (o.state != spb::TrackingState::Running && o.state != spb::TrackingState::Paused) continue;
    // On the path: the reference is the trajectory's own sample at the clock time.
    const spb::Sample<double> p = path.sample(o.clock_time);
    ASSERT_LT((p.x - o.reference.x).norm(), 1e-12);
    ASSERT_LT(std::abs(std::abs(p.q.dot(o.reference.q)) - 1.0), 1e-12);
    ASSERT_LT((o.sigma * p.v - o.reference.v).norm(), 1e-10);
    // Velocity and acceleration feed-forward against central differences in real time.
    const auto& prev = run.out[k - 1];
    const auto& next = run.out[k + 1];
    const Eigen::Vector3d v_fd = (next.reference.x - prev.reference.x) / (2 * kDt);
    const Eigen::Vector3d a_fd = (next.reference.v - prev.reference.v) / (2 * kDt);
    worst_v = std::max(worst_v, (v_fd - o.reference.v).norm());
    if (o.reference.region == prev.reference.region && o.reference.region == next.reference.region &&
        o.reference.index == prev.reference.index && o.reference.index == next.reference.index) {
      worst_a = std::max(worst_a, (a_fd - o.reference.a).norm());
    }
  }
  EXPECT_LT(worst_v, 1e-4);  // central differences: O(dt^2) error
  EXPECT_LT(worst_a, 2e-3);
}

TEST(TrackingCycle, APauseHoldsOnThePathAndResumeCompletes) {
  const auto w = fig5_file();
  const Traj path = make(w);
  Script s;
  s.pause_at = 3000;
  s.resume_at = 5000;
  const Record run = simulate(path, solve(spb::lwa4d_chain<double>(), first_pose(w)), s);
  expect_bounded(run);
  EXPECT_EQ(run.reason, spb::StopReason::Completed);
  const Cycle::Output& paused = run.out[4990];
  EXPECT_EQ(paused.state, spb::TrackingState::Paused);
  EXPECT_EQ(paused.sigma, 0.0);
  // The tool stands still (the joints may still move in the null space, toward phi0).
  const auto chain = spb::lwa4d_chain<double>();
  EXPECT_LT((chain.jacobian(run.phi[4990]) * paused.velocity).norm(), 1e-4);
  double worst = 0.0;
  for (long k = 3000; k < 5500; ++k) worst = std::max(worst, run.out[static_cast<std::size_t>(k)].position_error);
  EXPECT_LT(worst, 1e-3) << "the tool left the path while pausing or resuming";
}

TEST(TrackingCycle, AStopStaysOnThePathHoldsThenDisables) {
  const auto w = fig5_file();
  const Traj path = make(w);
  Script s;
  s.stop_at = 3000;
  const Record run = simulate(path, solve(spb::lwa4d_chain<double>(), first_pose(w)), s);
  expect_bounded(run);
  EXPECT_EQ(run.reason, spb::StopReason::Request);
  ASSERT_TRUE(run.out.back().disable);
  EXPECT_EQ(run.out.back().state, spb::TrackingState::Stopped);
  double worst_p = 0.0;
  double worst_o = 0.0;
  for (std::size_t k = 3000; k < run.out.size(); ++k) {
    worst_p = std::max(worst_p, run.out[k].position_error);
    worst_o = std::max(worst_o, run.out[k].orientation_error);
  }
  EXPECT_LT(worst_p, 1e-3);
  EXPECT_LT(worst_o, 0.01);
  // The last pose is on the path, where the clock stopped.
  const auto chain = spb::lwa4d_chain<double>();
  const spb::Pose<double> end = chain.forward_kinematics(run.phi.back());
  EXPECT_LT((end.x - path.sample(run.out.back().clock_time).x).norm(), 1e-3);
  EXPECT_LT(run.out.back().clock_time, path.end_time());
}

TEST(TrackingCycle, ALateReleaseStopsInJointSpaceAndTheReferenceDoesNotJump) {
  const auto w = fig5_file();
  const Traj path = make(w);
  Script s;
  s.skip_at = 3000;
  s.skip = 500;
  const Record run = simulate(path, solve(spb::lwa4d_chain<double>(), first_pose(w)), s);
  expect_bounded(run);
  EXPECT_EQ(run.reason, spb::StopReason::LateCycle);
  const double before = run.out[2999].clock_time;
  for (std::size_t k = 3000; k < run.out.size(); ++k) EXPECT_LE(run.out[k].clock_time, before + 2 * kDt);
  EXPECT_TRUE(run.out.back().disable);
}

// A loaded host that skips releases (gaps of up to 15 periods, inside the late window) while
// the fig5 file drives the joints to their velocity limits: no command passes a velocity limit
// (without the limiter's brake for the steps after a long one: 101.3 %).
TEST(TrackingCycle, SkippedReleasesKeepTheVelocityLimits) {
  const auto w = fig5_file();
  const Traj path = make(w);
  Script s;
  s.max_gap = 15;
  const Record run = simulate(path, solve(spb::lwa4d_chain<double>(), first_pose(w)), s);
  EXPECT_EQ(run.reason, spb::StopReason::Completed);
  const auto limits = spb::lwa4d_limits<double>();
  double worst = 0.0;
  for (const auto& o : run.out) {
    for (int i = 0; i < 7; ++i) worst = std::max(worst, std::abs(o.velocity(i)) / limits.velocity(i));
  }
  std::printf("peak command: %.4f %% of a velocity limit\n", 100.0 * worst);
  EXPECT_LE(worst, 1.0 + 1e-9);
  EXPECT_GT(worst, 0.9) << "the fig5 file is too fast for the joints: some joint runs at its limit";
}

TEST(TrackingCycle, StaleMeasurementsAndDriveFaultsStopWithTheirReason) {
  const auto w = fig5_file();
  const Traj path = make(w);
  const Vector7 start = solve(spb::lwa4d_chain<double>(), first_pose(w));
  Script stale;
  stale.stale_from = 2000;
  const Record a = simulate(path, start, stale);
  expect_bounded(a);
  EXPECT_EQ(a.reason, spb::StopReason::StaleMeasurement);
  EXPECT_LT(a.out.size(), 4000U);
  Script fault;
  fault.fault_at = 2000;
  const Record b = simulate(path, start, fault);
  EXPECT_EQ(b.reason, spb::StopReason::DriveFault);
  EXPECT_EQ(b.out.size(), 2001U) << "a faulted drive follows no ramp: disable at once";
}

TEST(TrackingCycle, AnUnreachableTargetHoldsWithoutChatterAndNamesTheWaypoint) {
  std::vector<spb::Waypoint<double>> w(3);
  const Eigen::Quaterniond down(0, 0, 1, 0);
  w[0] = {0.0, 0.5, Eigen::Vector3d(0.45, 0.0, 0.45), down};
  w[1] = {4.0, 0.5, Eigen::Vector3d(1.60, 0.3, 0.45), down};
  w[2] = {8.0, 0.5, Eigen::Vector3d(1.60, 0.3, 0.45), down};
  const Traj path = make(w);
  const Record run = simulate(path, solve(spb::lwa4d_chain<double>(), first_pose(w)));
  expect_bounded(run);
  EXPECT_EQ(run.reason, spb::StopReason::OutOfReach);
  EXPECT_GE(run.out.back().reason_index, 0);
  EXPECT_TRUE(run.out.back().disable);
  for (int i = 0; i < 7; ++i) {
    int flips = 0;
    for (std::size_t k = 1; k < run.out.size(); ++k) {
      const double a = run.out[k - 1].velocity(i);
      const double b = run.out[k].velocity(i);
      flips += (a > 1e-3 && b < -1e-3) || (a < -1e-3 && b > 1e-3) ? 1 : 0;
    }
    EXPECT_LE(flips, 4) << "joint " << i + 1;
  }
}

TEST(TrackingCycle, APathThroughAPositionLimitBrakesAheadAndStops) {
  // Turn the flange about the vertical far past joint 7's limit (2.94 rad).
  const auto chain = spb::lwa4d_chain<double>();
  const Vector7 start = spb::lwa4d_nominal<double>();
  const spb::Pose<double> p0 = chain.forward_kinematics(start);
  std::vector<spb::Waypoint<double>> w(3);
  const Eigen::Quaterniond turn(Eigen::AngleAxisd(2.0, p0.q * Eigen::Vector3d::UnitZ()));
  w[0] = {0.0, 0.5, p0.x, p0.q};
  w[1] = {8.0, 0.5, p0.x, turn * p0.q};
  w[2] = {16.0, 0.5, p0.x, turn * turn * p0.q};
  const Traj path = make(w);
  const Record run = simulate(path, start);
  expect_bounded(run);
  EXPECT_TRUE(run.reason == spb::StopReason::PositionLimit || run.reason == spb::StopReason::OutOfReach)
      << spb::to_string(run.reason);
  const auto limits = spb::lwa4d_limits<double>();
  double closest = 1e9;
  for (const auto& phi : run.phi) closest = std::min(closest, limits.upper(6) - std::abs(phi(6)));
  EXPECT_LT(closest, 0.05) << "joint 7 should have reached its limit";
}

TEST(TrackingCycle, FloatRunsTheSameCycle) {
  const auto chain = spb::lwa4d_chain<float>();
  spb::TrackingCycle<7, float> cycle(chain);
  ASSERT_TRUE(cycle.configure({}, {}, spb::lwa4d_limits<float>(), spb::lwa4d_nominal<float>()).ok());
  const Eigen::Matrix<float, 7, 1> start = spb::lwa4d_nominal<float>();
  const spb::Pose<float> p0 = chain.forward_kinematics(start);
  std::array<spb::Waypoint<float>, 2> w{};
  w[0] = {0.0F, 0.5F, p0.x, p0.q};
  w[1] = {2.0F, 0.5F, p0.x + Eigen::Vector3f(0.05F, 0.02F, -0.03F), p0.q};
  spb::Trajectory<spb::kDefaultTrajectoryCapacity, float> path;
  ASSERT_TRUE(path.generate(w).ok());
  ASSERT_TRUE(cycle.start(path).ok());
  spb::TrackingInput<7, float> in;
  spb::TrackingOutput<7, float> out;
  Eigen::Matrix<float, 7, 1> phi = start;
  float worst = 0.0F;
  for (int k = 0; k < 4000 && !out.disable; ++k) {
    in.position = phi;
    in.valid = true;
    in.stamp = std::chrono::milliseconds(k);
    in.cycle = static_cast<std::uint64_t>(k);
    if (out.finished) cycle.request_stop(spb::StopReason::Completed);
    cycle.update(in, out);
    phi += out.velocity * 1e-3F;
    worst = std::max(worst, out.position_error);
  }
  EXPECT_TRUE(out.disable);
  EXPECT_EQ(cycle.reason(), spb::StopReason::Completed);
  EXPECT_LT(worst, 1e-3F);
}

TEST(TrackingCycle, BadConfigurationAndStartAreRefused) {
  const auto chain = spb::lwa4d_chain<double>();
  Cycle cycle(chain);
  spb::TrackingCycleConfig<double> c;
  c.period = 0.0;
  EXPECT_EQ(cycle.configure(c, {}, spb::lwa4d_limits<double>(), spb::lwa4d_nominal<double>()).error(),
            spb::Error::InvalidArgument);
  c = {};
  c.velocity_share = std::nan("");
  EXPECT_EQ(cycle.configure(c, {}, spb::lwa4d_limits<double>(), spb::lwa4d_nominal<double>()).error(),
            spb::Error::NonFinite);
  auto limits = spb::lwa4d_limits<double>();
  limits.jerk(3) = 0.0;
  const spb::Status s = cycle.configure({}, {}, limits, spb::lwa4d_nominal<double>());
  EXPECT_EQ(s.error(), spb::Error::InfeasibleLimits);
  EXPECT_EQ(s.index(), 3);
  ASSERT_TRUE(cycle.configure({}, {}, spb::lwa4d_limits<double>(), spb::lwa4d_nominal<double>()).ok());
  Traj empty;
  EXPECT_EQ(cycle.start(empty).error(), spb::Error::TooFewWaypoints);
  const Traj path = make(fig5_file());
  EXPECT_EQ(cycle.start(path, 1.5).error(), spb::Error::InvalidArgument);
  // Before a successful start: a zero command with disable.
  Cycle idle(chain);
  Cycle::Output out;
  idle.update(Cycle::Input{}, out);
  EXPECT_TRUE(out.disable);
  EXPECT_TRUE(out.velocity.isZero());
}

}  // namespace
