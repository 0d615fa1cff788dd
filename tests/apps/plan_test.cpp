// spb plan through the command line: output format, sampling grid, and every input error
// reported as one "FILE:LINE: problem" line with exit status 2 and nothing on stdout.

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "run_command.hpp"

namespace {

using spb::test::run_command;
using spb::test::spb_program;

const std::string kHeader =
    "t,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,ax,ay,az,dwx,dwy,dwz,region,index,jx,jy,jz,ddwx,ddwy,ddwz";

std::string fig5() { return std::string(SPB_SOURCE_DIR) + "/examples/fig5.csv"; }

using spb::test::lines;
using spb::test::numbers;

// Writes a waypoint file and runs spb plan on it.
spb::test::CommandResult plan_text(const std::string& text, const std::string& args = "") {
  const std::string dir = spb::test::scratch_dir("plan");
  const std::string path = dir + "/w.csv";
  spb::test::write_file(path, text);
  return run_command(spb_program() + " plan '" + path + "' " + args);
}

void expect_input_error(const std::string& text, int line, const std::string& fragment) {
  const auto r = plan_text(text);
  EXPECT_EQ(r.exit_status, 2) << text;
  EXPECT_TRUE(r.out.empty()) << r.out;
  const auto err = lines(r.err);
  ASSERT_EQ(err.size(), 1U) << r.err;
  // line > 0: that line is named; 0: no line applies; < 0: not checked.
  if (line >= 0) {
    const std::string where = line > 0 ? "w.csv:" + std::to_string(line) + ": " : "w.csv: ";
    EXPECT_NE(err[0].find(where), std::string::npos) << err[0];
  }
  EXPECT_NE(err[0].find(fragment), std::string::npos) << err[0];
}

TEST(PlanCli, Fig5SamplesFromFirstToLastWaypointInclusive) {
  const auto r = run_command(spb_program() + " plan '" + fig5() + "' --rate 100");
  ASSERT_EQ(r.exit_status, 0) << r.err;
  const auto rows = lines(r.out);
  ASSERT_EQ(rows.front(), kHeader);
  ASSERT_EQ(rows.size(), 1U + 801U);  // 0..8 s at 100 Hz inclusive
  const auto first = numbers(rows[1]);
  const auto last = numbers(rows.back());
  ASSERT_EQ(first.size(), 27U);  // 20 numeric columns, the index (region is a word), 6 jerks
  EXPECT_EQ(first[0], 0.0);
  EXPECT_DOUBLE_EQ(last[0], 8.0);
  EXPECT_DOUBLE_EQ(first[1], 0.45);
  EXPECT_DOUBLE_EQ(first[3], 0.55);
  for (int c = 8; c < 14; ++c) EXPECT_EQ(first[static_cast<std::size_t>(c)], 0.0) << "at rest at t0, column " << c;
  for (int c = 8; c < 14; ++c) EXPECT_NEAR(last[static_cast<std::size_t>(c)], 0.0, 1e-12) << "at rest at tn";
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto v = numbers(rows[i]);
    ASSERT_EQ(v.size(), 27U) << rows[i];
    const double norm = std::sqrt(v[4] * v[4] + v[5] * v[5] + v[6] * v[6] + v[7] * v[7]);
    EXPECT_NEAR(norm, 1.0, 1e-12) << rows[i];
    const bool region_ok = rows[i].find(",blend,") != std::string::npos ||
                           rows[i].find(",linear,") != std::string::npos;
    EXPECT_TRUE(region_ok) << rows[i];
  }
}

TEST(PlanCli, WritesFileWithFullPrecisionAndSummary) {
  const std::string dir = spb::test::scratch_dir("plan-out");
  const auto r = run_command(spb_program() + " plan '" + fig5() + "' -o '" + dir + "/out.csv' --summary");
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_NE(r.out.find("waypoints        5"), std::string::npos) << r.out;
  const auto rows = lines(spb::test::read_file(dir + "/out.csv"));
  ASSERT_EQ(rows.size(), 1U + 8001U);
  // %.17g: a quaternion component of a linear-region row has many significant digits.
  EXPECT_GT(rows[3000].size(), 200U) << rows[3000];
}

TEST(PlanCli, AddsTheLastWaypointWhenOffTheGrid) {
  const auto r = plan_text("t,tb,x,y,z,qw,qx,qy,qz\n0,0.1,0,0,0,1,0,0,0\n1.0005,0.1,1,0,0,1,0,0,0\n");
  ASSERT_EQ(r.exit_status, 0) << r.err;
  const auto rows = lines(r.out);
  ASSERT_EQ(rows.size(), 1U + 1001U + 1U);
  EXPECT_DOUBLE_EQ(numbers(rows.back())[0], 1.0005);
  EXPECT_DOUBLE_EQ(numbers(rows.back())[1], 1.0);
}

TEST(PlanCli, ColumnsInAnyOrderWithCommentsAndBlankLines) {
  const auto r = plan_text(
      "# a comment\n\nqw,qx,qy,qz,x,y,z,tb,t\n1,0,0,0, 0,0,0, 0.2,0\n\n# mid\n1,0,0,0, 1,2,3, 0.2,2\n",
      "--rate 10");
  ASSERT_EQ(r.exit_status, 0) << r.err;
  const auto rows = lines(r.out);
  ASSERT_EQ(rows.size(), 1U + 21U);
  const auto last = numbers(rows.back());
  EXPECT_DOUBLE_EQ(last[1], 1.0);
  EXPECT_DOUBLE_EQ(last[2], 2.0);
  EXPECT_DOUBLE_EQ(last[3], 3.0);
}

TEST(PlanCli, SyntaxErrorsNameFileAndLine) {
  const std::string h = "t,tb,x,y,z,qw,qx,qy,qz\n";
  expect_input_error("t,tb,x,y,z,qw,qx,qy,QZ\n", 1, "unknown column 'QZ'");
  expect_input_error("t,tb,x,y,z,qw,qx,qy,qy\n", 1, "appears twice");
  expect_input_error("t,tb,x,y,z,qw,qx,qy\n", 1, "missing column 'qz'");
  expect_input_error("t,x,y,z,qw,qx,qy,qz\n", 1, "'tb' is missing");
  expect_input_error(h + "0,0.5,0,0,0,1,0,0,0\n1,0.5,0,0,0,1,0,0\n", 3, "expected 9 values, found 8");
  expect_input_error(h + "0,0.5,0,0,abc,1,0,0,0\n", 2, "'abc' is not a number");
  expect_input_error(h + "0,0.5,0,0,nan,1,0,0,0\n", 2, "not finite");
  expect_input_error(h + "0,0.5,0,0,1e999,1,0,0,0\n", 2, "too large");
}

TEST(PlanCli, TrajectoryErrorsNameTheWaypointLine) {
  const std::string h = "t,tb,x,y,z,qw,qx,qy,qz\n";
  expect_input_error(h + "0,0.5,0,0,0,1,0,0,0\n", 0, "too few waypoints");
  expect_input_error(h + "# c\n0,0.5,0,0,0,1,0,0,0\n0,0.5,0,0,0,1,0,0,0\n", 4, "not strictly increasing");
  expect_input_error(h + "0,0.5,0,0,0,1,0,0,0\n2,0,0,0,0,1,0,0,0\n", 3, "blend time must be > 0");
  expect_input_error(h + "0,0.5,0,0,0,1,0,0,0\n1,0.5,0,0,0,1,0,0,0\n1.3,0.5,0,0,0,1,0,0,0\n", -1, "overlap");
  expect_input_error(h + "0,0.5,0,0,0,1,0,0,0\n2,0.5,0,0,0,2,0,0,0\n", 3, "not unit norm");
}

TEST(PlanCli, UsageErrors) {
  for (const std::string args : {"", "--rate 0 x.csv", "--rate abc x.csv", "--bogus x.csv", "a.csv b.csv", "-o"}) {
    const auto r = run_command(spb_program() + " plan " + args);
    EXPECT_EQ(r.exit_status, 2) << args;
    EXPECT_TRUE(r.out.empty()) << args;
    EXPECT_EQ(lines(r.err).size(), 1U) << args << ": " << r.err;
  }
  const auto missing = run_command(spb_program() + " plan /nonexistent/w.csv");
  EXPECT_EQ(missing.exit_status, 2);
  EXPECT_NE(missing.err.find("/nonexistent/w.csv: cannot open file"), std::string::npos) << missing.err;
  const auto help = run_command(spb_program() + " plan --help");
  EXPECT_EQ(help.exit_status, 0);
  EXPECT_NE(help.out.find("t,x,y,z,qw,qx,qy,qz,vx"), std::string::npos);
}

}  // namespace
