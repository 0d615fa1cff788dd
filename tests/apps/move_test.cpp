// spb move: a move of the simulated LWA4D ends on its target within every limit, in the closed-
// form minimum time of its slowest joint; bad usage and targets outside the limits are exit 2.
// With --drives sim the move runs in spb run's real-time loop (spb run --move-to) and arrives
// within every bound; over CANopen the hil tests run it against spb virtual-arm.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>

#include "support/run_command.hpp"
#include "support/run_report.hpp"

namespace {

using spb::test::run_command;
using spb::test::spb_program;

double number_after(const std::string& text, const std::string& key) {
  const auto at = text.find(key);
  return at == std::string::npos ? std::nan("") : std::strtod(text.c_str() + at + key.size(), nullptr);
}

TEST(Move, TheSimulatedArmArrivesWithinItsLimitsInTheMinimumTime) {
  // Joint 3 over 90 degrees is the slowest and reaches its velocity and acceleration bounds
  // (V J >= A^2 with the LWA4D's jerk default J = A / 0.05 s): T = D / V + V / A + A / J.
  const auto r = run_command(spb_program() + " move --from-deg 10,20,-45,30,0,0,5 --deg 10,-5,45,60,20,30,-40");
  ASSERT_EQ(r.exit_status, 0) << r.out << r.err;
  const double v = 0.419;
  const double a = 2.65;
  const double expected = (M_PI / 2) / v + v / a + a / (a / 0.05);
  EXPECT_NEAR(number_after(r.out, "spb move: "), expected, 1e-3) << r.out;
  EXPECT_NE(r.out.find("set by joint 3"), std::string::npos) << r.out;
  EXPECT_LT(number_after(r.out, "final position error "), 1e-9) << r.out;
  for (int j = 1; j <= 7; ++j) {
    const std::string line = r.out.substr(r.out.find("joint " + std::to_string(j) + " "));
    EXPECT_LE(number_after(line, "velocity "), 100.0) << line;
    EXPECT_LE(number_after(line, "acceleration "), 100.0) << line;
  }
}

TEST(Move, BadUsageAndTargetsOutsideTheLimitsAreRefused) {
  for (const char* args : {"", "--deg 1,2,3", "--deg 1,2,3,4,5,6,x", "--deg 0,0,0,0,0,0,0 --speed 2",
                           "--deg 0,0,0,0,0,0,0,0", "--from-deg 1,2 --deg 0,0,0,0,0,0,0"}) {
    const auto r = run_command(spb_program() + " move " + args);
    EXPECT_EQ(r.exit_status, 2) << args << r.err;
    EXPECT_NE(r.err.find("spb move: "), std::string::npos) << args << r.err;
  }
  const auto r = run_command(spb_program() + " move --deg 0,0,0,130,0,0,0");
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("joint 4 at 130.000 deg is outside its limits"), std::string::npos) << r.err;
}

TEST(Move, AgainstTheSimulatedDrivesInRealTimeItArrivesWithinEveryBound) {
  const auto r = run_command(spb_program() + " move --from-deg 10,20,-45,30,0,0,5 --deg 10,-5,45,60,20,30,-40 "
                                             "--drives sim --rt --late-cycles 1000");
  ASSERT_EQ(r.exit_status, 0) << r.out << r.err;
  const spb::test::MoveReport move = spb::test::move_report(r.out);
  ASSERT_TRUE(move.arrived) << r.out;
  EXPECT_EQ(move.line.find("move: arrived after "), 0u) << move.line;
  EXPECT_GE(move.took, move.planned);
  EXPECT_LE(move.velocity, 100.0) << move.line;
  EXPECT_LE(move.acceleration, 100.0) << move.line;
  EXPECT_LE(move.jerk, 100.0) << move.line;
  EXPECT_NE(r.out.find("ended: completed"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("drives disabled"), std::string::npos) << r.out;
  const auto outside = run_command(spb_program() + " move --deg 0,0,0,130,0,0,0 --drives sim");
  EXPECT_EQ(outside.exit_status, 2);
  EXPECT_NE(outside.err.find("joint 4 at 130.000 deg is outside its limits"), std::string::npos) << outside.err;
}

}  // namespace
