// spb plan with timing from limits: a waypoint file without t/tb columns, limits from options
// or from a "# limits:" comment line, the timed waypoints written with --emit-waypoints and
// read back, the sampled output within the limits, and clear errors for missing or bad limits.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "run_command.hpp"

namespace {

using spb::test::run_command;
using spb::test::spb_program;

using spb::test::lines;
using spb::test::numbers;

// A square with a turn of the tool at each corner; no t or tb columns.
const std::string kUntimed =
    "x,y,z,qw,qx,qy,qz\n"
    "0.4,0.0,0.5,1,0,0,0\n"
    "0.6,0.0,0.5,0.9238795325112867,0,0,0.3826834323650898\n"
    "0.6,0.2,0.5,0.7071067811865476,0,0,0.7071067811865476\n"
    "0.4,0.2,0.6,0.7071067811865476,0.7071067811865476,0,0\n"
    "0.4,0.0,0.5,1,0,0,0\n";

const std::string kLimitOptions =
    "--max-speed 0.25 --max-accel 0.5 --max-angular-speed 0.8 --max-angular-accel 2";

struct PlanRun {
  spb::test::CommandResult result;
  std::string dir;
};

PlanRun plan(const std::string& text, const std::string& args) {
  PlanRun r;
  r.dir = spb::test::scratch_dir("plan_limits");
  spb::test::write_file(r.dir + "/w.csv", text);
  r.result = run_command(spb_program() + " plan '" + r.dir + "/w.csv' " + args);
  return r;
}

struct Peaks {
  double speed = 0, accel = 0, angular_speed = 0, angular_accel = 0, duration = 0;
};

Peaks peaks(const std::string& samples) {
  Peaks p;
  const auto rows = lines(samples);
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto v = numbers(rows[i]);
    if (v.size() < 20) continue;
    auto norm = [&](std::size_t c) { return std::sqrt(v[c] * v[c] + v[c + 1] * v[c + 1] + v[c + 2] * v[c + 2]); };
    p.speed = std::max(p.speed, norm(8));
    p.angular_speed = std::max(p.angular_speed, norm(11));
    p.accel = std::max(p.accel, norm(14));
    p.angular_accel = std::max(p.angular_accel, norm(17));
    p.duration = v[0];
  }
  return p;
}

// jerk_limited: the jerk limits may be the binding ones, so no speed or acceleration needs
// to be reached.
void expect_within(const Peaks& p, double v, double a, double w, double b, bool jerk_limited = false) {
  EXPECT_LE(p.speed, v * (1 + 1e-9));
  EXPECT_LE(p.accel, a * (1 + 1e-9));
  EXPECT_LE(p.angular_speed, w * (1 + 1e-9));
  EXPECT_LE(p.angular_accel, b * (1 + 1e-9));
  // Tight: at least one limit is reached to within the 1 kHz sampling resolution.
  if (!jerk_limited) {
    EXPECT_GT(std::max({p.speed / v, p.accel / a, p.angular_speed / w, p.angular_accel / b}), 0.98);
  }
}

TEST(PlanLimits, OptionsTimeAFileWithoutTimes) {
  const PlanRun r = plan(kUntimed, kLimitOptions + " --emit-waypoints '" + spb::test::scratch_dir("plan_limits_emit") +
                                   "/timed.csv'");
  ASSERT_EQ(r.result.exit_status, 0) << r.result.err;
  expect_within(peaks(r.result.out), 0.25, 0.5, 0.8, 2.0);
}

TEST(PlanLimits, EmittedWaypointsReproduceTheSameSamples) {
  const std::string dir = spb::test::scratch_dir("plan_limits_roundtrip");
  const PlanRun r = plan(kUntimed, kLimitOptions + " --emit-waypoints '" + dir + "/timed.csv'");
  ASSERT_EQ(r.result.exit_status, 0) << r.result.err;
  const std::string timed = spb::test::read_file(dir + "/timed.csv");
  const auto rows = lines(timed);
  ASSERT_EQ(rows.size(), 6U) << timed;
  EXPECT_EQ(rows[0], "t,tb,x,y,z,qw,qx,qy,qz");
  double previous = -1;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto v = numbers(rows[i]);
    ASSERT_EQ(v.size(), 9U) << rows[i];
    EXPECT_GT(v[0], previous);
    EXPECT_GT(v[1], 0.0);
    previous = v[0];
  }
  EXPECT_EQ(numbers(rows[1])[0], 0.0);
  const auto again = run_command(spb_program() + " plan '" + dir + "/timed.csv'");
  ASSERT_EQ(again.exit_status, 0) << again.err;
  EXPECT_EQ(again.out, r.result.out);
}

TEST(PlanLimits, LimitsCommentLineAndOptionsOverrideIt) {
  const std::string text = "# limits: max-speed=0.25 max-accel=0.5 max-angular-speed=0.8 max-angular-accel=2\n" + kUntimed;
  const PlanRun from_file = plan(text, "");
  ASSERT_EQ(from_file.result.exit_status, 0) << from_file.result.err;
  const PlanRun from_options = plan(kUntimed, kLimitOptions);
  ASSERT_EQ(from_options.result.exit_status, 0) << from_options.result.err;
  EXPECT_EQ(from_file.result.out, from_options.result.out);
  const PlanRun slower = plan(text, "--max-speed 0.1");
  ASSERT_EQ(slower.result.exit_status, 0) << slower.result.err;
  const Peaks p = peaks(slower.result.out);
  expect_within(p, 0.1, 0.5, 0.8, 2.0);
  EXPECT_GT(p.duration, peaks(from_file.result.out).duration);
}

// --profile c2 with jerk limits: the jerk columns (after the existing ones) stay within
// them, some limit is reached, and the motion starts and ends at rest with zero acceleration.
TEST(PlanLimits, C2ProfileKeepsJerkLimits) {
  const PlanRun r = plan(kUntimed, kLimitOptions + " --profile c2 --max-jerk 2 --max-angular-jerk 6");
  ASSERT_EQ(r.result.exit_status, 0) << r.result.err;
  expect_within(peaks(r.result.out), 0.25, 0.5, 0.8, 2.0, true);
  const auto rows = lines(r.result.out);
  double jerk = 0, angular_jerk = 0;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto v = numbers(rows[i]);
    ASSERT_EQ(v.size(), 27U) << rows[i];
    jerk = std::max(jerk, std::sqrt(v[21] * v[21] + v[22] * v[22] + v[23] * v[23]));
    angular_jerk = std::max(angular_jerk, std::sqrt(v[24] * v[24] + v[25] * v[25] + v[26] * v[26]));
  }
  EXPECT_LE(jerk, 2 * (1 + 1e-9));
  EXPECT_LE(angular_jerk, 6 * (1 + 1e-9));
  EXPECT_GT(std::max(jerk / 2, angular_jerk / 6), 0.9) << "the jerk limits bind on this path";
  for (const std::size_t row : {std::size_t(1), rows.size() - 1}) {
    const auto v = numbers(rows[row]);
    for (std::size_t c = 8; c < 20; ++c) EXPECT_NEAR(v[c], 0.0, 1e-9) << "row " << row << " column " << c;
  }
}

TEST(PlanLimits, MissingOrBadLimitsAreInputErrors) {
  auto expect_error = [](const PlanRun& r, const std::string& fragment) {
    EXPECT_EQ(r.result.exit_status, 2) << r.result.err;
    EXPECT_TRUE(r.result.out.empty());
    const auto err = lines(r.result.err);
    ASSERT_EQ(err.size(), 1U) << r.result.err;
    EXPECT_NE(err[0].find(fragment), std::string::npos) << err[0];
  };
  expect_error(plan(kUntimed, "--max-speed 0.25 --max-accel 0.5 --max-angular-speed 0.8"), "max-angular-accel");
  expect_error(plan(kUntimed, "--max-speed 0 --max-accel 0.5 --max-angular-speed 0.8 --max-angular-accel 2"),
               "--max-speed");
  expect_error(plan(kUntimed, "--max-speed fast"), "--max-speed");
  expect_error(plan("# limits: max-speed=0.25 max-snap=3\n" + kUntimed, ""), "w.csv:1: limits");
  // Jerk limits need the C2 profile (the parabolic one's acceleration steps).
  expect_error(plan("# limits: max-jerk=3\n" + kUntimed, kLimitOptions), "max-jerk needs --profile c2");
  expect_error(plan(kUntimed, kLimitOptions + " --max-angular-jerk 3"), "--max-angular-jerk needs --profile c2");
  expect_error(plan(kUntimed, kLimitOptions + " --profile cubic"), "--profile needs parabolic or c2");
  expect_error(plan("# limits: max-speed=-1\n" + kUntimed, ""), "w.csv:1: limits");
  // A repeated waypoint cannot be timed: named by its line.
  const std::string repeated = kUntimed + "0.4,0.0,0.5,1,0,0,0\n";
  expect_error(plan(repeated, kLimitOptions), "w.csv:7: waypoint 5: zero-length segment");
}

}  // namespace
