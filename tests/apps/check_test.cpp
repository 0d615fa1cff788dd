// spb check, the pre-flight: examples/fig5.csv is too fast for the LWA4D and the check says so,
// naming the joint, the time and the waypoint (exit 1); every built-in task passes (exit 0); a
// path out of reach is infeasible; bad input is exit 2 with one line on stderr naming it.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>

#include "run_command.hpp"

namespace {

using spb::test::run_command;
using spb::test::shell_quoted;
using spb::test::spb_program;


std::string line_with(const std::string& text, const std::string& key) {
  const auto at = text.find(key);
  if (at == std::string::npos) return "";
  return text.substr(at, text.find('\n', at) - at);
}

TEST(Check, Fig5AsTimedIsInfeasibleAndTheFirstProblemNamesJointTimeAndWaypoint) {
  const auto r = run_command(spb_program() + " check '" SPB_SOURCE_DIR "/examples/fig5.csv'");
  ASSERT_EQ(r.exit_status, 1) << r.out << r.err;
  const std::string first = line_with(r.out, "first problem");
  EXPECT_NE(first.find("joint 5 acceleration"), std::string::npos) << first;
  EXPECT_NE(first.find("at t = 3.9"), std::string::npos) << first;
  EXPECT_NE(first.find("blend at waypoint 3"), std::string::npos) << first;
  EXPECT_NE(r.out.find("NOT feasible as timed"), std::string::npos) << r.out;
  // The need is reported per joint against its limit; joint 5 asks for 168 % of its velocity.
  const std::string j5 = line_with(r.out, "  5    ");
  EXPECT_NE(j5.find("167.6 %"), std::string::npos) << r.out;
  const std::string speed = line_with(r.out, "speed factor");
  EXPECT_NE(speed.find("the timing needs 0.597"), std::string::npos) << speed;
  EXPECT_NE(line_with(r.out, "smallest singular").find(" at "), std::string::npos) << r.out;
  EXPECT_NE(line_with(r.out, "path ").find("reachable"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("nan"), std::string::npos) << r.out;
}

TEST(Check, OutWritesTheNeedsPerCycleAndThePlots) {
  const std::string dir = spb::test::scratch_dir("check_out");
  const auto r = run_command(spb_program() + " check --task fig5 --out " + shell_quoted(dir));
  ASSERT_EQ(r.exit_status, 0) << r.out << r.err;
  const auto rows = spb::test::lines(spb::test::read_file(dir + "/check.csv"));
  ASSERT_GT(rows.size(), 10000u);
  EXPECT_EQ(rows[0], "t,tau,sigma,v1,v2,v3,v4,v5,v6,v7,a1,a2,a3,a4,a5,a6,a7,m1,m2,m3,m4,m5,m6,m7,min_singular");
  double largest = 0;
  for (std::size_t k = 1; k < rows.size(); ++k) {
    const auto c = spb::test::numbers(rows[k]);
    ASSERT_EQ(c.size(), 25u) << rows[k];
    for (std::size_t i = 3; i < 17; ++i) largest = std::max(largest, c[i]);
    for (std::size_t i = 17; i < 24; ++i) EXPECT_GT(c[i], 0.0) << rows[k];
  }
  // The same largest share as the report's table (joint 5's velocity, 83.9 %).
  EXPECT_NEAR(largest, 0.839, 0.001);
  if (spb::test::gnuplot_available()) {
    for (const char* png : {"joint_velocity_need.png", "joint_acceleration_need.png", "position_margin.png",
                            "singular_value.png", "speed_factor.png"}) {
      EXPECT_GT(spb::test::read_file(dir + "/" + png).size(), 1000u) << png;
    }
  }
}

TEST(Check, EveryBuiltInTaskIsFeasible) {
  for (const char* task : {"screw", "fig5"}) {
    const auto r = run_command(spb_program() + " check --task " + task);
    EXPECT_EQ(r.exit_status, 0) << task << "\n" << r.out << r.err;
    EXPECT_NE(r.out.find("first problem        none"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("feasible as timed"), std::string::npos) << r.out;
  }
}

TEST(Check, APathOutOfReachIsInfeasible) {
  const std::string dir = spb::test::scratch_dir("check_reach");
  // The second waypoint 1.5 m from the base: beyond the arm's 1.1 m reach.
  spb::test::write_file(dir + "/far.csv",
                        "t,tb,x,y,z,qw,qx,qy,qz\n"
                        "0,0.5,0.45,0,0.55,0,0,1,0\n"
                        "6,0.5,1.5,0,0.55,0,0,1,0\n");
  auto r = run_command(spb_program() + " check '" + dir + "/far.csv'");
  EXPECT_EQ(r.exit_status, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("NOT feasible as timed"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("out of reach"), std::string::npos) << r.out;
  spb::test::write_file(dir + "/start.csv",
                        "t,tb,x,y,z,qw,qx,qy,qz\n"
                        "0,0.5,1.5,0,0.55,0,0,1,0\n"
                        "6,0.5,0.45,0,0.55,0,0,1,0\n");
  r = run_command(spb_program() + " check '" + dir + "/start.csv'");
  EXPECT_EQ(r.exit_status, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("waypoint 1 is out of reach"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("not checked"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("inf"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("nan"), std::string::npos) << r.out;
}

TEST(Check, BadInputIsOneLineNamingTheInput) {
  const std::string dir = spb::test::scratch_dir("check_bad");
  spb::test::write_file(dir + "/untimed.csv", "x,y,z,qw,qx,qy,qz\n0.45,0,0.55,0,0,1,0\n0.45,0.1,0.55,0,0,1,0\n");
  spb::test::write_file(dir + "/nan.csv", "t,tb,x,y,z,qw,qx,qy,qz\n0,0.5,nan,0,0.55,0,0,1,0\n2,0.5,0.45,0,0.55,0,0,1,0\n");
  spb::test::write_file(dir + "/late.csv", "t,tb,x,y,z,qw,qx,qy,qz\n0,0.5,0.45,0,0.55,0,0,1,0\n0,0.5,0.45,0.1,0.55,0,0,1,0\n");
  const struct {
    std::string args;
    std::string names;
  } cases[] = {
      {"", "spb check: give either"},
      {shell_quoted(dir + "/missing.csv"), "missing.csv"},
      {shell_quoted(dir + "/untimed.csv"), "untimed.csv"},
      {shell_quoted(dir + "/nan.csv"), "nan.csv:2"},
      {shell_quoted(dir + "/late.csv"), "late.csv:3"},
      {"--task nosuch", "nosuch"},
      {"--task screw " + shell_quoted(dir + "/untimed.csv"), "unexpected argument"},
      {"--task screw --profile cubic", "--profile"},
      {"--task screw --min-singular -1", "--min-singular"},
      {"--task screw --frobnicate", "--frobnicate"},
  };
  for (const auto& c : cases) {
    const auto r = run_command(spb_program() + " check " + c.args);
    EXPECT_EQ(r.exit_status, 2) << c.args << "\n" << r.out << r.err;
    EXPECT_NE(r.err.find(c.names), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_EQ(spb::test::lines(r.err).size(), 1u) << c.args << "\n" << r.err;
    EXPECT_EQ(r.out, "") << c.args;
  }
  const auto help = run_command(spb_program() + " check --help");
  EXPECT_EQ(help.exit_status, 0);
  EXPECT_NE(help.out.find("usage: spb check"), std::string::npos);
}

}  // namespace
