// spb sim end to end: trajectory -> workspace controller -> kinematic LWA4D at 1 kHz on the
// built-in tasks, noise-free. Bounds (stated in the report): position error < 1e-4 m,
// orientation error < 1e-3 rad at every cycle, joint velocity commands within their limits,
// no joint past its position limit. An out-of-reach target stays finite and bounded.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "run_command.hpp"
#include "spb/lwa4d.hpp"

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

SimRun simulate(const std::string& name, const std::string& args) {
  const std::string dir = spb::test::scratch_dir(name);
  const auto r = run_command(spb_program() + " sim " + args + " --out '" + dir + "'");
  EXPECT_EQ(r.exit_status, 0) << r.err;
  return {read_csv(dir + "/trajectory.csv"), read_csv(dir + "/joints.csv"), r.out};
}

// Joint columns 1-7 positions, 8-14 velocity commands; every value finite and within limits.
void expect_joints_within_limits(const SimRun& run) {
  const auto limits = spb::lwa4d_limits<double>();
  ASSERT_FALSE(run.joints.empty());
  for (const auto& row : run.joints) {
    ASSERT_EQ(row.size(), 17u);
    for (int i = 0; i < 7; ++i) {
      const double phi = row[static_cast<std::size_t>(1 + i)];
      const double dphi = row[static_cast<std::size_t>(8 + i)];
      ASSERT_TRUE(std::isfinite(phi) && std::isfinite(dphi));
      EXPECT_LE(phi, limits.upper(i) + 1e-9) << "t = " << row[0] << " joint " << i + 1;
      EXPECT_GE(phi, limits.lower(i) - 1e-9) << "t = " << row[0] << " joint " << i + 1;
      EXPECT_LE(std::abs(dphi), limits.velocity(i) * (1 + 1e-9)) << "t = " << row[0] << " joint " << i + 1;
    }
  }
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
  const SimRun run = simulate("sim_fig5", "--task fig5");
  expect_tracking(run, 1e-4, 1e-3);
  expect_joints_within_limits(run);
  EXPECT_NE(run.summary.find("none crossed"), std::string::npos) << run.summary;
}

TEST(SimClosedLoop, OutOfReachTargetStaysFiniteAndBounded) {
  const std::string dir = spb::test::scratch_dir("sim_reach");
  spb::test::write_file(dir + "/far.csv",
                        "t,tb,x,y,z,qw,qx,qy,qz\n"
                        "0,0.5,0.45,0.0,0.45,0,0,1,0\n"
                        "4,0.5,1.60,0.3,0.45,0,0,1,0\n"
                        "8,0.5,1.60,0.3,0.45,0,0,1,0\n");
  const SimRun run = simulate("sim_reach_out", "'" + dir + "/far.csv' --duration 10");
  expect_joints_within_limits(run);
  ASSERT_FALSE(run.trajectory.empty());
  for (const auto& row : run.trajectory) {
    for (const double v : row) ASSERT_TRUE(std::isfinite(v));
    EXPECT_LT(row[27], 1.5);  // never further off than the target is from the reachable sphere
  }
  // Reach is 0.733 m from the shoulder at (0, 0, 0.38): the last error is at least 0.9 m.
  EXPECT_GT(run.trajectory.back()[27], 0.8);
}

TEST(SimClosedLoop, UsageErrorsExitWithStatus2) {
  EXPECT_EQ(run_command(spb_program() + " sim").exit_status, 2);
  EXPECT_EQ(run_command(spb_program() + " sim --task nope").exit_status, 2);
  EXPECT_EQ(run_command(spb_program() + " sim --task screw --duration -1").exit_status, 2);
  EXPECT_EQ(run_command(spb_program() + " sim /nonexistent.csv").exit_status, 2);
}

}  // namespace
