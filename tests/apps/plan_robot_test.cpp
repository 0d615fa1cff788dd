// spb plan --robot lwa4d: examples/fig5.csv, too fast for the LWA4D as given, is retimed so that
// spb check passes it, with every waypoint where it was; seeded random reachable waypoint files
// retimed the same way keep every joint within 100 % of its velocity and acceleration limits
// (as spb check measures them, on the tracking cycle's model) and reach at least 90 % of one of
// them; untimed files are timed; bad input is exit 2 with one line on stderr.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "run_command.hpp"
#include "spb/lwa4d.hpp"

namespace {

using spb::test::run_command;
using spb::test::shell_quoted;
using spb::test::spb_program;


std::string fig5() { return std::string(SPB_SOURCE_DIR) + "/examples/fig5.csv"; }

struct Shares {
  double velocity[7] = {};
  double acceleration[7] = {};
  int rows = 0;
};

// The per-joint need lines of spb check: "  J  V rad/s  P % at T s  A rad/s^2  Q % at U s ...".
Shares shares_of(const std::string& report) {
  Shares s;
  for (const std::string& line : spb::test::lines(report)) {
    int joint = 0;
    double v = 0, pv = 0, tv = 0, a = 0, pa = 0;
    if (std::sscanf(line.c_str(), " %d %lf rad/s %lf %% at %lf s %lf rad/s^2 %lf %%", &joint, &v, &pv, &tv, &a, &pa) == 6 &&
        joint >= 1 && joint <= 7) {
      s.velocity[joint - 1] = pv / 100.0;
      s.acceleration[joint - 1] = pa / 100.0;
      ++s.rows;
    }
  }
  return s;
}

// The t,tb,x,...,qz rows of a waypoint file written by --emit-waypoints or by write_waypoints().
std::vector<std::vector<double>> rows_of(const std::string& text) {
  std::vector<std::vector<double>> rows;
  for (const std::string& line : spb::test::lines(text)) {
    if (line.empty() || line[0] == '#' || line[0] == 't' || line[0] == 'x') continue;
    rows.push_back(spb::test::numbers(line));
  }
  return rows;
}

std::string write_waypoints(const std::string& path, const std::vector<std::vector<double>>& rows) {
  std::string text = "t,tb,x,y,z,qw,qx,qy,qz\n";
  for (const auto& r : rows) {
    char line[400];
    std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", r[0], r[1], r[2], r[3],
                  r[4], r[5], r[6], r[7], r[8]);
    text += line;
  }
  spb::test::write_file(path, text);
  return path;
}

// Retimes `input` into DIR/retimed.csv, checks that the geometry is kept, runs spb check on it
// and returns its need shares.
Shares retime_and_check(const std::string& input, const std::string& dir, const std::string& name) {
  const std::string out = dir + "/retimed.csv";
  const auto plan = run_command(spb_program() + " plan '" + input + "' --robot lwa4d --summary --emit-waypoints '" + out + "'");
  EXPECT_EQ(plan.exit_status, 0) << name << "\n" << plan.out << plan.err;
  std::printf("%s:\n%s", name.c_str(), plan.out.c_str());
  const auto given = rows_of(spb::test::read_file(input));
  const auto retimed = rows_of(spb::test::read_file(out));
  EXPECT_EQ(given.size(), retimed.size()) << name;
  for (std::size_t k = 0; k < std::min(given.size(), retimed.size()); ++k) {
    // An untimed file has only x..qz.
    const std::size_t offset = given[k].size() == 7 ? 2 : 0;
    EXPECT_EQ(given[k].size() + offset, 9u) << name;
    if (given[k].size() + offset != 9u || retimed[k].size() != 9u) return {};
    for (std::size_t c = 2; c < 5; ++c) {
      EXPECT_EQ(retimed[k][c], given[k][c - offset]) << name << ": waypoint " << k + 1 << " moved";
    }
    // The same rotation (timing an untimed file may write q as -q, the same rotation).
    double dot = 0;
    for (std::size_t c = 5; c < 9; ++c) dot += retimed[k][c] * given[k][c - offset];
    EXPECT_NEAR(std::abs(dot), 1.0, 1e-12) << name << ": waypoint " << k + 1 << " turned";
    EXPECT_GT(retimed[k][1], 0.0) << name;
  }
  const auto check = run_command(spb_program() + " check '" + out + "'");
  EXPECT_EQ(check.exit_status, 0) << name << "\n" << check.out << check.err;
  const Shares s = shares_of(check.out);
  EXPECT_EQ(s.rows, 7) << check.out;
  double largest = 0;
  for (int i = 0; i < 7; ++i) {
    EXPECT_LE(s.velocity[i], 1.0) << name << " joint " << i + 1 << "\n" << check.out;
    EXPECT_LE(s.acceleration[i], 1.0) << name << " joint " << i + 1 << "\n" << check.out;
    largest = std::max({largest, s.velocity[i], s.acceleration[i]});
  }
  EXPECT_GE(largest, 0.9) << name << "\n" << check.out;
  std::printf("  spb check: largest need %.1f %%\n", 100 * largest);
  return s;
}

TEST(PlanRobot, Fig5RetimedPassesTheCheckWithItsWaypointsKept) {
  const std::string dir = spb::test::scratch_dir("plan_robot_fig5");
  const auto before = run_command(spb_program() + " check '" + fig5() + "'");
  ASSERT_EQ(before.exit_status, 1) << before.out;
  retime_and_check(fig5(), dir, "fig5");
}

TEST(PlanRobot, RandomReachableFilesKeepEveryJointWithinItsLimitsAndReachNinetyPercentOfOne) {
  const auto chain = spb::lwa4d_chain<double>();
  std::mt19937_64 rng(1515);
  std::uniform_real_distribution<double> spread(-0.35, 0.35);
  std::uniform_real_distribution<double> gap(0.8, 2.5);
  for (int n = 0; n < 5; ++n) {
    const std::string dir = spb::test::scratch_dir("plan_robot_random_" + std::to_string(n));
    std::vector<std::vector<double>> rows;
    double t = 0;
    for (int k = 0; k < 3 + n; ++k) {
      Eigen::Matrix<double, 7, 1> phi = spb::lwa4d_nominal<double>();
      for (int i = 0; i < 7; ++i) phi(i) += spread(rng);
      const auto p = chain.forward_kinematics(phi);
      rows.push_back({t, 0.4, p.x.x(), p.x.y(), p.x.z(), p.q.w(), p.q.x(), p.q.y(), p.q.z()});
      t += gap(rng);
    }
    retime_and_check(write_waypoints(dir + "/random.csv", rows), dir, "random " + std::to_string(n));
  }
}

TEST(PlanRobot, AnUntimedFileIsTimedAndRetimed) {
  const std::string dir = spb::test::scratch_dir("plan_robot_untimed");
  spb::test::write_file(dir + "/untimed.csv",
                        "x,y,z,qw,qx,qy,qz\n"
                        "0.45,0,0.55,0,0,0.70710678118654757,-0.70710678118654746\n"
                        "0.45,0.1,0.55,-0.1106158710412371,-0.1106158710412372,0.69840112333371041,-0.69840112333371029\n"
                        "0.4,0.1,0.6,-0.1106158710412371,-0.1106158710412372,-0.69840112333371041,0.69840112333371029\n");
  retime_and_check(dir + "/untimed.csv", dir, "untimed");
}

TEST(PlanRobot, BadInputIsOneLineAndNothingWritten) {
  const std::string dir = spb::test::scratch_dir("plan_robot_bad");
  spb::test::write_file(dir + "/far_start.csv", "t,tb,x,y,z,qw,qx,qy,qz\n0,0.5,1.5,0,0.55,0,0,1,0\n6,0.5,0.45,0,0.55,0,0,1,0\n");
  spb::test::write_file(dir + "/far_end.csv", "t,tb,x,y,z,qw,qx,qy,qz\n0,0.5,0.45,0,0.55,0,0,1,0\n6,0.5,1.5,0,0.55,0,0,1,0\n");
  const struct {
    std::string args;
    std::string says;
  } cases[] = {
      {shell_quoted(fig5()) + " --robot ur5", "--robot needs lwa4d"},
      {shell_quoted(fig5()) + " --robot", "--robot needs lwa4d"},
      {shell_quoted(dir + "/far_start.csv") + " --robot lwa4d", "far_start.csv: waypoint 1 is out of reach"},
      {shell_quoted(dir + "/far_end.csv") + " --robot lwa4d", "far_end.csv:2: the LWA4D cannot follow the path"},
  };
  for (const auto& c : cases) {
    const auto r = run_command(spb_program() + " plan " + c.args + " --emit-waypoints '" + dir + "/out.csv'");
    EXPECT_EQ(r.exit_status, 2) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_EQ(spb::test::lines(r.err).size(), 1u) << c.args << "\n" << r.err;
    EXPECT_EQ(r.out, "") << c.args;
    EXPECT_EQ(spb::test::read_file(dir + "/out.csv"), "") << c.args;
  }
}

}  // namespace
