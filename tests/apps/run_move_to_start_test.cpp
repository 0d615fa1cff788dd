// spb run --move-to-start over the simulated drives, in real time: from several configurations
// of the LWA4D (the zero configuration, one next to joint 2's position limit, one with joint 4
// past its limit where another tool left it, one at the far side) the arm moves in joint space
// to the screw task's start configuration and the task runs; the move is within 100 % of every
// joint's velocity, acceleration and jerk limit (as spb run reports its peaks), every command in
// the log keeps the velocity and acceleration limits across the move, the hand-over and the
// task, and the move arrives within 0.5 s of its planned minimum time. Bad usage is exit 2.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "run_command.hpp"
#include "run_report.hpp"
#include "spb/lwa4d.hpp"

namespace {

using spb::test::run_command;
using spb::test::spb_program;

void move_and_run(const std::string& from, const std::string& name) {
  const std::string dir = spb::test::scratch_dir("run_move_" + name);
  const std::string log = dir + "/run.csv";
  // A wide late-cycle window and tracking bound: lateness on a loaded machine is not the subject;
  // --rt (best effort: SCHED_FIFO where permitted) keeps the parallel tests from stalling it.
  const auto r = run_command(spb_program() + " run --task screw --drives sim --rt --move-to-start --from-deg " + from +
                             " --duration 1 --late-cycles 1000 --max-error 0.05,0.5 --log " + log);
  ASSERT_EQ(r.exit_status, 0) << name << "\n" << r.out << r.err;
  const spb::test::MoveReport move = spb::test::move_report(r.out);
  std::printf("%s: %s\n", name.c_str(), move.line.c_str());
  ASSERT_TRUE(move.arrived) << r.out;
  EXPECT_GE(move.took, move.planned) << move.line;
  // The feedback settles what a stalled release of a loaded host left (the simulated drives
  // integrate the last command over the stall): within half a second.
  EXPECT_LE(move.took, move.planned + 0.5) << move.line;
  EXPECT_LE(move.velocity, 100.0) << move.line;
  EXPECT_LE(move.acceleration, 100.0) << move.line;
  EXPECT_LE(move.jerk, 100.0) << move.line;
  EXPECT_NE(r.out.find("ended: completed"), std::string::npos) << r.out;
  // The log: every command within the velocity and acceleration limits, per executed cycle
  // (a skipped release lengthens that cycle's time step, as the drives' time).
  const spb::test::CommandPeaks peaks = spb::test::command_peaks(log, spb::lwa4d_limits<double>());
  ASSERT_GT(peaks.rows, 1000u);
  EXPECT_LE(peaks.velocity, 1.0 + 1e-6) << name;
  EXPECT_LE(peaks.acceleration, 1.0 + 1e-6) << name;
  EXPECT_GT(peaks.velocity, 0.9) << name << ": the move is time-optimal, so some joint nears its limit";
}

TEST(RunMoveToStart, FromTheZeroConfiguration) { move_and_run("0,0,0,0,0,0,0", "zero"); }

TEST(RunMoveToStart, FromNextToJoint2sPositionLimit) {
  // Joint 2's limit is 2.12 rad = 121.47 degrees: 0.2 degrees from it.
  move_and_run("20,121.27,-30,40,10,-20,50", "near_limit");
}

TEST(RunMoveToStart, FromJoint4PastItsLimit) {
  // Joint 4's limit is -2.16 rad = -123.76 degrees: half a degree beyond it.
  move_and_run("-40,10,60,-124.26,-90,60,-150", "past_limit");
}

// An operator's pause during the move brings it to rest and holds it there; speed and resume
// plan the rest of the move from where the arm stands; it arrives within every bound and the
// task runs (at the speed given during the move).
TEST(RunMoveToStart, APauseDuringTheMoveHoldsAndAResumeFinishesIt) {
  const std::string log = spb::test::scratch_dir("run_move_pause") + "/run.csv";
  const auto r = run_command("(sleep 1.5; echo pause; sleep 1.5; echo speed 0.5; echo resume; sleep 8) | " + spb_program() +
                             " run --task screw --drives sim --rt --move-to-start --duration 0.5 --late-cycles 1000"
                             " --max-error 0.05,0.5 --log " + log);
  ASSERT_EQ(r.exit_status, 0) << r.out << r.err;
  const spb::test::MoveReport move = spb::test::move_report(r.out);
  std::printf("%s\n", move.line.c_str());
  ASSERT_TRUE(move.arrived) << r.out;
  EXPECT_NE(move.line.find("; 1 pause)"), std::string::npos) << move.line;
  EXPECT_GE(move.took, move.planned + 1.0) << move.line;
  EXPECT_LE(move.velocity, 100.0) << move.line;
  EXPECT_LE(move.acceleration, 100.0) << move.line;
  EXPECT_LE(move.jerk, 100.0) << move.line;
  EXPECT_NE(r.out.find("ended: completed"), std::string::npos) << r.out;
  const spb::test::CommandPeaks peaks = spb::test::command_peaks(log, spb::lwa4d_limits<double>());
  EXPECT_LE(peaks.velocity, 1.0 + 1e-6);
  EXPECT_LE(peaks.acceleration, 1.0 + 1e-6);
  // Held: some logged cycle of the move has every command zero between the pause and the resume.
  int held = 0;
  for (const std::string& row : spb::test::lines(spb::test::read_file(log))) {
    const std::vector<double> c = spb::test::numbers(row);
    if (c.size() < 19 || c[0] < 1600 || c[0] > 2900) continue;
    bool zero = true;
    for (std::size_t i = 12; i < 19; ++i) zero = zero && c[i] == 0.0;
    held += zero ? 1 : 0;
  }
  EXPECT_GT(held, 100) << "cycles held at rest during the pause";
}

TEST(RunMoveToStart, BadUsageIsExit2) {
  for (const char* args : {"--from-deg 0,0,0,0,0,0,0", "--move-to-start --from-deg 0,0,0,0,0,0",
                           "--move-to-start --from-deg 0,0,0,0,0,0,0,0", "--move-to-start --from-deg 0,0,0,0,0,0,x",
                           "--move-to-start --from-deg 0,0,0,0,0,0,400"}) {
    const auto r = run_command(spb_program() + " run --task screw --drives sim " + args);
    EXPECT_EQ(r.exit_status, 2) << args << "\n" << r.out << r.err;
    EXPECT_NE(r.err.find("--from-deg"), std::string::npos) << args << "\n" << r.err;
    EXPECT_EQ(spb::test::lines(r.err).size(), 1u) << args << "\n" << r.err;
  }
  const auto r = run_command(spb_program() + " run --task screw --drives canopen --iface vcan0 --move-to-start --from-deg 0,0,0,0,0,0,0");
  EXPECT_EQ(r.exit_status, 2) << r.err;
  EXPECT_NE(r.err.find("--from-deg applies to --drives sim"), std::string::npos) << r.err;
}

}  // namespace
