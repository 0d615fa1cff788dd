// Streamed waypoints end to end. spb sim --stream with every waypoint ahead gives the offline
// run's summary (the same tracking, to the printed digits); a late arrival makes the stream run
// dry, which the summary reports, and the run still completes, later; a bad arrival schedule
// is refused. spb run --stream reads the waypoints from a FIFO and from a pipe on standard
// input while a producer writes them with a pause, skips a bad line with PATH:LINE: on stderr
// and completes.

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "run_command.hpp"

namespace {

using spb::test::run_command;
using spb::test::shell_quoted;
using spb::test::spb_program;

const std::string kFig5 = SPB_SOURCE_DIR "/examples/fig5.csv";

// The summary without what differs from run to run or between the modes: the compute time and
// the stream line.
std::string comparable(const std::string& summary) {
  std::string kept;
  for (const std::string& line : spb::test::lines(summary)) {
    if (line.find("compute per cycle") != std::string::npos || line.find("  stream ") == 0) continue;
    kept += line + "\n";
  }
  return kept;
}

std::string line_with(const std::string& text, const std::string& key) {
  for (const std::string& line : spb::test::lines(text)) {
    if (line.find(key) != std::string::npos) return line;
  }
  return "";
}

// The number printed right after `key` in `text` (-1 when the key is missing).
double number_after(const std::string& text, const std::string& key) {
  const std::size_t at = text.find(key);
  return at == std::string::npos ? -1.0 : std::strtod(text.c_str() + at + key.size(), nullptr);
}

TEST(SimStream, EveryWaypointAheadGivesTheOfflineSummary) {
  const auto offline = run_command(spb_program() + " sim " + shell_quoted(kFig5));
  const auto streamed = run_command(spb_program() + " sim --stream " + shell_quoted(kFig5) + " --arrivals ahead");
  ASSERT_EQ(offline.exit_status, 0) << offline.out << offline.err;
  ASSERT_EQ(streamed.exit_status, 0) << streamed.out << streamed.err;
  EXPECT_EQ(comparable(streamed.out), comparable(offline.out));
  EXPECT_NE(line_with(streamed.out, "  stream ").find("never starved"), std::string::npos) << streamed.out;
  EXPECT_NE(line_with(streamed.out, "  stream ").find("5 waypoints through 16 knots, 0 refused"), std::string::npos)
      << streamed.out;
  EXPECT_EQ(line_with(offline.out, "  stream "), "");
}

TEST(SimStream, ALateWaypointMakesTheStreamRunDryAndTheRunStillCompletes) {
  const auto offline = run_command(spb_program() + " sim " + shell_quoted(kFig5));
  // Waypoint 3 (t = 4 s) and the rest arrive at 3.5 s of simulated time: too late for the
  // blend at waypoint 2 (t = 2 s, slowed by the joints to about 2.3 s).
  const auto late = run_command(spb_program() + " sim --stream " + shell_quoted(kFig5) + " --arrivals 3@3.5");
  ASSERT_EQ(late.exit_status, 0) << late.out << late.err;
  const std::string stream = line_with(late.out, "  stream ");
  EXPECT_NE(stream.find("starved 1 time, first at t = "), std::string::npos) << late.out;
  EXPECT_NE(stream.find("on waypoint 2;"), std::string::npos) << late.out;
  EXPECT_NE(line_with(late.out, "  ended ").find("completed"), std::string::npos) << late.out;
  // The wait at rest makes the run longer than the offline one.
  const double rest = number_after(stream, "on waypoint 2; ");
  EXPECT_GT(rest, 0.1) << stream;
  const double duration = number_after(late.out, "  duration ");
  EXPECT_GT(duration, number_after(offline.out, "  duration ") + 0.5 * rest) << late.out << offline.out;
  EXPECT_EQ(line_with(late.out, "joint limits").find("CROSSED"), std::string::npos) << late.out;
}

TEST(SimStream, BadArrivalSchedulesAreRefused) {
  for (const char* spec : {"", "soon", "1@2", "3@", "3@-1", "9@1", "3@1,3@2", "3@1;4@2"}) {
    const auto r = run_command(spb_program() + " sim --stream " + shell_quoted(kFig5) + " --arrivals " +
                               shell_quoted(spec));
    EXPECT_EQ(r.exit_status, 2) << spec << "\n" << r.out << r.err;
    EXPECT_NE(r.err.find("--arrivals"), std::string::npos) << spec << "\n" << r.err;
  }
  const auto without_stream = run_command(spb_program() + " sim " + shell_quoted(kFig5) + " --arrivals 3@1");
  EXPECT_EQ(without_stream.exit_status, 2);
  EXPECT_NE(without_stream.err.find("--arrivals needs --stream"), std::string::npos) << without_stream.err;
}

// The header and the first three waypoints of examples/fig5.csv, with a bad line between
// waypoints 2 and 3 and a pause of a second before waypoint 3; `out` gets the shell commands
// that write it.
std::string producer() {
  const std::string rows = "grep -v '^#' " + shell_quoted(kFig5);
  return "{ " + rows + " | head -3; echo '3,0.5,1,2'; sleep 1; " + rows + " | sed -n 4p; }";
}

void expect_streamed_run(const spb::test::CommandResult& r, const std::string& path) {
  EXPECT_EQ(r.exit_status, 0) << r.out << r.err;
  EXPECT_NE(line_with(r.out, "ended:").find("completed"), std::string::npos) << r.out;
  const std::string stream = line_with(r.out, "stream:");
  EXPECT_NE(stream.find("3 waypoints read from " + path + ", 1 bad lines skipped, 0 refused"), std::string::npos)
      << r.out;
  // The bad line is line 4 of the input (the header is line 1).
  EXPECT_NE(r.err.find(path + ":4: expected 9 values, found 4; skipped"), std::string::npos) << r.err;
}

TEST(RunStream, WaypointsFromAFifoWithADelayedProducerComplete) {
  const std::string dir = spb::test::scratch_dir("run_stream_fifo");
  const std::string fifo = dir + "/waypoints";
  const auto r = run_command("mkfifo " + shell_quoted(fifo) + " && (" + producer() + " > " + shell_quoted(fifo) +
                             " &) && " + spb_program() + " run --stream " + shell_quoted(fifo) +
                             " --drives sim --rt --late-cycles 1000 --max-error 0.05,0.5 < /dev/null");
  expect_streamed_run(r, fifo);
}

TEST(RunStream, WaypointsFromStandardInputComplete) {
  const auto r = run_command(producer() + " | " + spb_program() +
                             " run --stream - --drives sim --rt --late-cycles 1000 --max-error 0.05,0.5");
  expect_streamed_run(r, "-");
}

TEST(RunStream, AnInputWithoutTwoWaypointsOrAHeaderIsRefused) {
  const auto one = run_command("grep -v '^#' " + shell_quoted(kFig5) + " | head -2 | " + spb_program() +
                               " run --stream - --drives sim");
  EXPECT_EQ(one.exit_status, 2) << one.out << one.err;
  EXPECT_NE(one.err.find("-: the input ended before two waypoints"), std::string::npos) << one.err;
  const auto no_times = run_command("echo x,y,z,qw,qx,qy,qz | " + spb_program() + " run --stream - --drives sim");
  EXPECT_EQ(no_times.exit_status, 2) << no_times.err;
  EXPECT_NE(no_times.err.find("-:1: the header has no t and tb columns"), std::string::npos) << no_times.err;
  const auto both = run_command(spb_program() + " run --task screw --stream - --drives sim < /dev/null");
  EXPECT_EQ(both.exit_status, 2) << both.err;
}

}  // namespace
