// spb sim end to end: the tracking cycle against the kinematic LWA4D at 1 kHz, noise-free, on
// the built-in tasks, examples/fig5.csv, random reachable waypoint files, a path through a
// position limit, one near full reach and one out of reach. Every cycle: joint velocity commands
// within their limits, their change within the acceleration limit and the change of that within
// the jerk limit from the first cycle on (the arm starts at rest), no joint past its position
// limit; tracking within 1 mm and 0.01 rad wherever the path is reachable (the built-in tasks
// much tighter); an unreachable path stops on the path and says so (exit 1).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "run_command.hpp"
#include "spb/lwa4d.hpp"
#include "spb/quaternion.hpp"

namespace {

using spb::test::run_command;
using spb::test::spb_program;

std::vector<std::vector<double>> read_csv(const std::string& path) {
  std::vector<std::vector<double>> rows;
  std::istringstream in(spb::test::read_file(path));
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::istringstream cells(line);
    for (std::string cell; std::getline(cells, cell, ',');) row.push_back(std::strtod(cell.c_str(), nullptr));
    rows.push_back(row);
  }
  return rows;
}

struct SimRun {
  std::vector<std::vector<double>> trajectory;
  std::vector<std::vector<double>> joints;
  std::string summary;
};

SimRun simulate(const std::string& name, const std::string& args, int status = 0) {
  const std::string dir = spb::test::scratch_dir(name);
  const auto r = run_command(spb_program() + " sim " + args + " --out '" + dir + "'");
  EXPECT_EQ(r.exit_status, status) << r.out << r.err;
  return {read_csv(dir + "/trajectory.csv"), read_csv(dir + "/joints.csv"), r.out};
}

constexpr double kDt = 0.001;

// joints.csv: columns 1-7 positions, 8-14 velocity commands, 15-21 their accelerations, then
// tau, sigma, limit, limiting joint, state, smallest singular value. Every value finite;
// positions, velocities, the velocity change per cycle (acceleration) and its change (jerk)
// within the limits, from the first cycle on (before it the command is zero).
void expect_joints_within_limits(const SimRun& run) {
  const auto limits = spb::lwa4d_limits<double>();
  ASSERT_FALSE(run.joints.empty());
  std::vector<double> v(7, 0.0);
  std::vector<double> a(7, 0.0);
  for (const auto& row : run.joints) {
    ASSERT_EQ(row.size(), 28u);
    for (int i = 0; i < 7; ++i) {
      const auto c = static_cast<std::size_t>(i);
      const double phi = row[1 + c];
      const double dphi = row[8 + c];
      ASSERT_TRUE(std::isfinite(phi) && std::isfinite(dphi));
      ASSERT_LE(phi, limits.upper(i) + 1e-9) << "t = " << row[0] << " joint " << i + 1;
      ASSERT_GE(phi, limits.lower(i) - 1e-9) << "t = " << row[0] << " joint " << i + 1;
      ASSERT_LE(std::abs(dphi), limits.velocity(i) * (1 + 1e-9)) << "t = " << row[0] << " joint " << i + 1;
      // Written with 12 significant digits: allow that round-off in the differences.
      const double accel = (dphi - v[c]) / kDt;
      ASSERT_LE(std::abs(accel), limits.acceleration(i) * (1 + 1e-6) + 1e-8) << "t = " << row[0] << " joint " << i + 1;
      ASSERT_LE(std::abs(accel - a[c]) / kDt, limits.jerk(i) * (1 + 1e-6) + 1e-5) << "t = " << row[0] << " joint " << i + 1;
      v[c] = dphi;
      a[c] = accel;
    }
  }
}

// The smallest speed factor while the trajectory clock is inside the trajectory.
double min_sigma(const SimRun& run) {
  double m = 1.0;
  for (const auto& row : run.joints) {
    if (row[26] == 0.0) m = std::min(m, row[23]);  // state Running
  }
  return m;
}

void expect_tracking(const SimRun& run, double position_bound, double orientation_bound) {
  ASSERT_FALSE(run.trajectory.empty());
  double max_p = 0.0;
  double max_o = 0.0;
  double travelled = 0.0;
  for (std::size_t k = 0; k < run.trajectory.size(); ++k) {
    const auto& row = run.trajectory[k];
    ASSERT_EQ(row.size(), 29u);
    // Recompute the errors from the written poses, not only the written error columns.
    const double dp = std::hypot(row[14] - row[1], row[15] - row[2], row[16] - row[3]);
    const double dot = row[4] * row[17] + row[5] * row[18] + row[6] * row[19] + row[7] * row[20];
    const double sign = dot < 0.0 ? -1.0 : 1.0;
    double diff2 = 0.0;
    double sum2 = 0.0;
    for (std::size_t c = 0; c < 4; ++c) {
      diff2 += (row[4 + c] - sign * row[17 + c]) * (row[4 + c] - sign * row[17 + c]);
      sum2 += (row[4 + c] + sign * row[17 + c]) * (row[4 + c] + sign * row[17 + c]);
    }
    const double angle = 4.0 * std::atan2(std::sqrt(diff2), std::sqrt(sum2));  // rotation angle
    EXPECT_NEAR(dp, row[27], 1e-9);
    EXPECT_NEAR(angle, row[28], 1e-9);
    max_p = std::max(max_p, dp);
    max_o = std::max(max_o, row[28]);
    if (k > 0) {
      const auto& prev = run.trajectory[k - 1];
      travelled += std::hypot(row[1] - prev[1], row[2] - prev[2], row[3] - prev[3]);
    }
  }
  EXPECT_LT(max_p, position_bound);
  EXPECT_LT(max_o, orientation_bound);
  EXPECT_GT(travelled, 0.1);  // the task really moves
}

TEST(SimClosedLoop, ScrewTaskTracksWithinBounds) {
  const SimRun run = simulate("sim_screw", "--task screw");
  expect_tracking(run, 1e-4, 1e-3);
  expect_joints_within_limits(run);
  EXPECT_NE(run.summary.find("none crossed"), std::string::npos) << run.summary;
  // The turn about the screw axis must use more than joint 7 (the axis is offset).
  double j1_min = 1e9;
  double j1_max = -1e9;
  for (const auto& row : run.joints) {
    j1_min = std::min(j1_min, row[1]);
    j1_max = std::max(j1_max, row[1]);
  }
  EXPECT_GT(j1_max - j1_min, 0.05);
}

TEST(SimClosedLoop, Fig5TaskTracksWithinBounds) {
  // The jerk-bounded commands lag the parabolic blends' acceleration steps a little: 0.13 mm
  // and 1.3 mrad at most here (noise-free), against 1 mm and 0.01 rad for any reachable path.
  const SimRun run = simulate("sim_fig5", "--task fig5");
  expect_tracking(run, 5e-4, 5e-3);
  expect_joints_within_limits(run);
  EXPECT_NE(run.summary.find("none crossed"), std::string::npos) << run.summary;
}

TEST(SimClosedLoop, OutOfReachTargetStopsOnThePathAndSaysWhichWaypoint) {
  const std::string dir = spb::test::scratch_dir("sim_reach");
  spb::test::write_file(dir + "/far.csv",
                        "t,tb,x,y,z,qw,qx,qy,qz\n"
                        "0,0.5,0.45,0.0,0.45,0,0,1,0\n"
                        "4,0.5,1.60,0.3,0.45,0,0,1,0\n"
                        "8,0.5,1.60,0.3,0.45,0,0,1,0\n");
  const SimRun run = simulate("sim_reach_out", "'" + dir + "/far.csv' --duration 10", 1);
  expect_joints_within_limits(run);
  ASSERT_FALSE(run.trajectory.empty());
  for (const auto& row : run.trajectory) {
    for (const double v : row) ASSERT_TRUE(std::isfinite(v));
  }
  EXPECT_NE(run.summary.find("ended                target out of reach (waypoint "), std::string::npos) << run.summary;
  // Reach is 0.733 m from the shoulder at (0, 0, 0.38): the reference stopped near its edge,
  // not at the target 0.9 m beyond it, and the arm held there.
  EXPECT_LT(run.trajectory.back()[27], 0.05);
  EXPECT_LT(std::abs(run.joints.back()[8]), 1e-2);
}

TEST(SimClosedLoop, TheFig5FileCompletesOnThePathBySlowingDown) {
  const SimRun run = simulate("sim_fig5_file", "'" SPB_SOURCE_DIR "/examples/fig5.csv'");
  expect_tracking(run, 1e-3, 0.01);
  expect_joints_within_limits(run);
  EXPECT_LT(min_sigma(run), 0.9);
  EXPECT_NE(run.summary.find("duration             "), std::string::npos) << run.summary;
  EXPECT_NE(run.summary.find("planned 8.000 s (+"), std::string::npos) << run.summary;
}

TEST(SimClosedLoop, RandomReachableWaypointFilesCompleteOnThePath) {
  const auto chain = spb::lwa4d_chain<double>();
  std::mt19937 rng(2026);
  std::uniform_real_distribution<double> joint(-0.6, 0.6);
  std::uniform_real_distribution<double> spacing(1.0, 3.0);
  for (int trial = 0; trial < 3; ++trial) {
    std::string csv = "t,tb,x,y,z,qw,qx,qy,qz\n";
    double t = 0.0;
    for (int i = 0; i < 4; ++i) {
      Eigen::Matrix<double, 7, 1> phi = spb::lwa4d_nominal<double>();
      for (int j = 0; j < 7; ++j) phi(j) += joint(rng);
      const spb::Pose<double> p = chain.forward_kinematics(phi);
      char line[256];
      std::snprintf(line, sizeof line, "%.3f,0.4,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", t, p.x.x(), p.x.y(),
                    p.x.z(), p.q.w(), p.q.x(), p.q.y(), p.q.z());
      csv += line;
      t += spacing(rng);
    }
    const std::string dir = spb::test::scratch_dir("sim_random_" + std::to_string(trial));
    spb::test::write_file(dir + "/w.csv", csv);
    SCOPED_TRACE(csv);
    const SimRun run = simulate("sim_random_out_" + std::to_string(trial), "'" + dir + "/w.csv'");
    expect_tracking(run, 1e-3, 0.01);
    expect_joints_within_limits(run);
  }
}

TEST(SimClosedLoop, NearFullReachTracksOrStopsOnThePath) {
  // 0.72 m from the shoulder (reach 0.733 m), flange pointing outwards.
  const std::string dir = spb::test::scratch_dir("sim_full_reach");
  spb::test::write_file(dir + "/reach.csv",
                        "t,tb,x,y,z,qw,qx,qy,qz\n"
                        "0,0.5,0.45,0.0,0.45,0,0,1,0\n"
                        "4,0.5,0.70,0.0,0.30,0.70710678118654757,0,0.70710678118654757,0\n"
                        "8,0.5,0.45,0.0,0.45,0,0,1,0\n");
  const std::string args = "'" + dir + "/reach.csv'";
  const std::string out = spb::test::scratch_dir("sim_full_reach_out");
  const auto r = run_command(spb_program() + " sim " + args + " --out '" + out + "'");
  ASSERT_TRUE(r.exit_status == 0 || r.exit_status == 1) << r.err;
  const SimRun run{read_csv(out + "/trajectory.csv"), read_csv(out + "/joints.csv"), r.out};
  expect_joints_within_limits(run);
  if (r.exit_status == 0) expect_tracking(run, 1e-3, 0.01);
}

TEST(SimClosedLoop, APathThroughAPositionLimitBrakesAheadOfIt) {
  // The flange turned about its own axis by 2 + 2 rad from the nominal pose: joint 7 would
  // have to pass its 2.94 rad limit.
  const auto chain = spb::lwa4d_chain<double>();
  const spb::Pose<double> p0 = chain.forward_kinematics(spb::lwa4d_nominal<double>());
  std::string csv = "t,tb,x,y,z,qw,qx,qy,qz\n";
  for (int i = 0; i < 3; ++i) {
    const Eigen::Quaterniond q = Eigen::Quaterniond(Eigen::AngleAxisd(2.0 * i, p0.q * Eigen::Vector3d::UnitZ())) * p0.q;
    char line[256];
    std::snprintf(line, sizeof line, "%d,0.5,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", 8 * i, p0.x.x(), p0.x.y(),
                  p0.x.z(), q.w(), q.x(), q.y(), q.z());
    csv += line;
  }
  const std::string dir = spb::test::scratch_dir("sim_limit");
  spb::test::write_file(dir + "/turn.csv", csv);
  const SimRun run = simulate("sim_limit_out", "'" + dir + "/turn.csv'", 1);
  expect_joints_within_limits(run);
  EXPECT_TRUE(run.summary.find("joint position limit (joint ") != std::string::npos ||
              run.summary.find("target out of reach") != std::string::npos)
      << run.summary;
}

TEST(SimClosedLoop, PauseResumeAndStopEventsStayOnThePath) {
  const SimRun paused = simulate("sim_pause", "--task fig5 --events '4:pause,6:resume,9:speed 0.5'");
  expect_tracking(paused, 1e-3, 0.01);
  expect_joints_within_limits(paused);
  bool held = false;
  for (const auto& row : paused.joints) held = held || (row[0] > 5.5 && row[0] < 6.0 && row[26] == 1.0 && row[23] == 0.0);
  EXPECT_TRUE(held) << "paused with sigma 0 between the pause and the resume";
  const SimRun stopped = simulate("sim_stop", "--task fig5 --events 5:stop");
  expect_tracking(stopped, 1e-3, 0.01);
  expect_joints_within_limits(stopped);
  EXPECT_NE(stopped.summary.find("ended                stop requested"), std::string::npos) << stopped.summary;
  EXPECT_LT(stopped.joints.back()[0], 7.0);
}

TEST(SimClosedLoop, UsageErrorsExitWithStatus2) {
  EXPECT_EQ(run_command(spb_program() + " sim").exit_status, 2);
  EXPECT_EQ(run_command(spb_program() + " sim --task nope").exit_status, 2);
  EXPECT_EQ(run_command(spb_program() + " sim --task screw --duration -1").exit_status, 2);
  EXPECT_EQ(run_command(spb_program() + " sim /nonexistent.csv").exit_status, 2);
  EXPECT_EQ(run_command(spb_program() + " sim --task screw --speed 1.5").exit_status, 2);
  EXPECT_EQ(run_command(spb_program() + " sim --task screw --events 3:jump").exit_status, 2);
  EXPECT_EQ(run_command(spb_program() + " sim --task screw --events '4:pause,3:resume'").exit_status, 2);
}

}  // namespace
