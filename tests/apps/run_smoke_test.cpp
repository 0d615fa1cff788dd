// spb run in real time on Linux (2 s at 1 kHz against the simulated arm). Behaviour only, never
// latency: cycles counted, one telemetry line per executed cycle, nothing dropped silently,
// the safe stop disables the drives, SIGTERM stops cleanly, bad usage is exit 2.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "support/run_command.hpp"

namespace {

using spb::test::run_command;
using spb::test::spb_program;

std::uint64_t number_after(const std::string& text, const std::string& key) {
  const auto at = text.find(key);
  if (at == std::string::npos) return UINT64_MAX;
  return std::strtoull(text.c_str() + at + key.size(), nullptr, 10);
}

std::size_t line_count(const std::string& text) {
  std::size_t n = 0;
  for (char c : text) n += c == '\n' ? 1U : 0U;
  return n;
}

TEST(RunSmoke, TwoSecondsAtOneKilohertzCompleteWithFullTelemetry) {
  const std::string dir = spb::test::scratch_dir("run_smoke");
  const std::string log = dir + "/run.csv";
  const auto r = run_command(spb_program() + " run --task screw --drives sim --duration 2 --late-cycles 1000 --log " + log);
  ASSERT_EQ(r.exit_status, 0) << r.out << r.err;
  // Completed at cycle 2000, or at the first release after it when an overrun skipped that one.
  const std::uint64_t end_cycle = number_after(r.out, "ended: completed at cycle ");
  EXPECT_GE(end_cycle, 2000U) << r.out;
  EXPECT_LT(end_cycle, 2100U) << r.out;
  EXPECT_NE(r.out.find("drives disabled"), std::string::npos) << r.out;
  const std::uint64_t cycles = number_after(r.out, "cycles: ");
  const std::uint64_t skipped = number_after(r.out, " run, ");
  // 2000 control cycles plus the safe-stop ramp, minus releases skipped by overruns.
  ASSERT_NE(cycles, UINT64_MAX) << r.out;
  EXPECT_GT(cycles + skipped, 2000U);
  const std::uint64_t written = number_after(r.out, "telemetry: ");
  EXPECT_EQ(written, cycles) << r.out;
  EXPECT_NE(r.out.find("written to " + log + ", 0 dropped"), std::string::npos) << r.out;
  const std::string csv = spb::test::read_file(log);
  ASSERT_EQ(line_count(csv), cycles + 1) << "header + one line per executed cycle";
  EXPECT_EQ(csv.rfind("cycle,t,jitter_us", 0), 0U);
  // The last line is the stopped state (TrackingState::Stopped, 3).
  const auto last = csv.rfind('\n', csv.size() - 2);
  const std::string tail = csv.substr(last + 1);
  int field = 0;
  std::size_t pos = 0;
  for (; field < 4; ++field) pos = tail.find(',', pos) + 1;
  EXPECT_EQ(tail[pos], '3') << tail;
  // Progress line only on a terminal: never when piped.
  EXPECT_EQ(r.out.find('\r'), std::string::npos);
}

TEST(RunSmoke, SigtermEntersTheSafeStopAndExitsCleanly) {
  const std::string dir = spb::test::scratch_dir("run_sigterm");
  const std::string log = dir + "/run.csv";
  const std::string out = dir + "/out.txt";
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    std::FILE* f = std::freopen(out.c_str(), "w", stdout);
    (void)f;
    // exec: the shell becomes spb (or its emulator), so the signal below reaches it.
    const std::string command = "exec " + spb_program() + " run --task screw --drives sim --duration 30 --rt --late-cycles 1000 --max-error 0.05,0.5 --log '" +
                                log + "'";
    execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  // Let it start (start-up includes finding the start configuration), then ask it to stop.
  for (int i = 0; i < 600; ++i) {
    usleep(50 * 1000);
    if (line_count(spb::test::read_file(log)) > 300) break;
  }
  ASSERT_EQ(kill(child, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status)) << "killed instead of a clean exit";
  EXPECT_EQ(WEXITSTATUS(status), 0);
  const std::string text = spb::test::read_file(out);
  EXPECT_NE(text.find("ended: stop requested (SIGTERM)"), std::string::npos) << text;
  EXPECT_NE(text.find("drives disabled"), std::string::npos) << text;
  const std::uint64_t cycles = number_after(text, "cycles: ");
  EXPECT_LT(cycles, 30000U);
  EXPECT_EQ(line_count(spb::test::read_file(log)), cycles + 1);
}

// Forks `spb run ARGS` with stdout to `out`; returns the child's pid.
pid_t start_run(const std::string& args, const std::string& out) {
  const pid_t child = fork();
  if (child == 0) {
    std::FILE* f = std::freopen(out.c_str(), "w", stdout);
    (void)f;
    const std::string command = "exec " + spb_program() + " run " + args;
    execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return child;
}

TEST(RunSmoke, AHalfSecondStallEndsInTheSafeStopWithItsReason) {
  const std::string dir = spb::test::scratch_dir("run_stall");
  // A stall of the loaded ASan build before the deliberate one is not the subject: a wide
  // tracking bound, so only the 0.5 s SIGSTOP can end the run (as "late cycle").
  const std::string log = dir + "/run.csv";
  const std::string out = dir + "/out.txt";
  const pid_t child = start_run("--task screw --drives sim --duration 30 --late-cycles 100 --max-error 0.05,0.5 --log '" + log + "' < /dev/null", out);
  ASSERT_GT(child, 0);
  for (int i = 0; i < 600 && line_count(spb::test::read_file(log)) <= 1500; ++i) usleep(50 * 1000);
  ASSERT_EQ(kill(child, SIGSTOP), 0);
  usleep(500 * 1000);
  ASSERT_EQ(kill(child, SIGCONT), 0);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1) << "a stall is a fault";
  const std::string text = spb::test::read_file(out);
  EXPECT_NE(text.find("ended: late cycle"), std::string::npos) << text;
  EXPECT_NE(text.find("drives disabled"), std::string::npos) << text;
  // The reference (trajectory clock, column tau) never jumps: at most one period per release
  // since the last logged cycle (column cycle), and never the 0.5 s of the stall.
  const std::vector<std::string> rows = spb::test::lines(spb::test::read_file(log));
  // A row's tau is the clock before that cycle's advance, so row i+1's step belongs to row
  // i's gap.
  double last_tau = -1.0;
  double last_gap = 1.0;
  double last_cycle = -1.0;
  double worst = 0.0;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const std::vector<double> v = spb::test::numbers(rows[i]);
    ASSERT_GE(v.size(), 31U);
    if (last_tau >= 0.0) worst = std::max(worst, (v[28] - last_tau) - 0.001 * last_gap);
    last_gap = last_cycle < 0.0 ? 1.0 : v[0] - last_cycle;
    last_tau = v[28];
    last_cycle = v[0];
  }
  EXPECT_LE(worst, 1e-6);  // tau written with 9 significant digits
}

TEST(RunSmoke, OperatorCommandsOnStandardInputPauseResumeAndStop) {
  const std::string dir = spb::test::scratch_dir("run_stdin");
  const std::string log = dir + "/run.csv";
  // Commands once the loop has run for a second (start-up first finds the start configuration).
  // Lateness and tracking under a loaded host are not the subject (a 47 ms stall in a parallel
  // ctest run once ended it as out of reach): a wide late-cycle window and tracking bound, and
  // --rt (best effort).
  const std::string wait = "for i in $(seq 600); do [ \"$(wc -l < '" + log +
                           "' 2>/dev/null || echo 0)\" -ge 1000 ] && break; sleep 0.05; done";
  const auto r = run_command("(" + wait + "; echo pause; sleep 1; echo 'speed 0.5'; echo resume; sleep 1; echo nonsense; "
                             "echo stop) | " + spb_program() + " run --task screw --drives sim --duration 30 --rt --late-cycles 1000 --max-error 0.05,0.5 --log '" +
                             log + "'");
  EXPECT_EQ(r.exit_status, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("ended: stop requested at cycle "), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("spb run: unknown command"), std::string::npos) << r.err;
  // Paused: state 1 with sigma 0 for a while; the stop ends well before 30 s.
  int paused_at_rest = 0;
  double max_sigma_after_resume = 0.0;
  for (const std::string& row : spb::test::lines(spb::test::read_file(log))) {
    const std::vector<double> v = spb::test::numbers(row);
    if (v.size() < 31U) continue;
    if (v[4] == 1.0 && v[29] == 0.0) ++paused_at_rest;
    if (paused_at_rest > 0 && v[4] == 0.0) max_sigma_after_resume = std::max(max_sigma_after_resume, v[29]);
  }
  EXPECT_GT(paused_at_rest, 100);
  // sigma arrives at the speed under a jerk budget that can shrink meanwhile: < 0.1 % over.
  EXPECT_LE(max_sigma_after_resume, 0.5 + 1e-3) << "speed 0.5 caps sigma after the resume";
  EXPECT_LT(number_after(r.out, "ended: stop requested at cycle "), 10000U) << r.out;
}

TEST(RunSmoke, UsageErrorsExitTwoWithOneLine) {
  for (const char* args : {" run --task screw", " run --task screw --drives warp", " run --drives sim",
                           " run --task screw --drives sim --duration -1", " run --task screw --drives canopen",
                           " run --task screw --drives sim --iface vcan0",
                           " run --task screw --drives canopen --iface vcan0 --mode cst",
                           " run --task screw --drives canopen --iface vcan0 --exchange-ms 0",
                           " run --task screw --drives canopen --iface vcan0 --stale-exchanges 0",
                           " run --task screw --drives canopen --iface vcan0 --setpoint-timeout-ms 0.5",
                           " run --task screw --drives canopen --iface vcan0 --setpoint-timeout-ms 7",
                           " run --task screw --drives canopen --iface vcan0 --exchange-ms 2 --setpoint-timeout-ms 600",
                           " run --task screw --drives canopen --iface vcan0 --first-node 122",
                           " run --task screw --drives sim --speed 2", " run --task screw --drives sim --late-cycles 0"}) {
    const auto r = run_command(spb_program() + args);
    EXPECT_EQ(r.exit_status, 2) << args;
    EXPECT_EQ(line_count(r.err), 1U) << args << ": " << r.err;
  }
  const auto unknown = run_command(spb_program() + " run --task screw --drives warp");
  EXPECT_NE(unknown.err.find("unknown drives 'warp' (available: sim, canopen)"), std::string::npos) << unknown.err;
}

TEST(RunCanopenOptions, ABusLoadOverTheLimitIsRefusedBeforeTouchingTheBus) {
  // SYNC + 7 RPDOs + 14 TPDOs every millisecond do not fit 1 Mbit/s.
  const auto r = run_command(spb_program() + " run --task screw --drives canopen --iface nosuchcan0 --exchange-ms 1");
  EXPECT_EQ(r.exit_status, 2) << r.err;
  EXPECT_NE(r.err.find("--exchange-ms 1: the CAN bus would be"), std::string::npos) << r.err;
  EXPECT_EQ(line_count(r.err), 1U) << r.err;
}

TEST(RunCanopenOptions, AMissingInterfaceIsARuntimeErrorNamingIt) {
  const auto r = run_command(spb_program() + " run --task screw --drives canopen --iface nosuchcan0");
  EXPECT_EQ(r.exit_status, 1) << r.err;
  EXPECT_NE(r.err.find("spb run: --iface nosuchcan0: "), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find("ended:"), std::string::npos) << "the loop never started";
}

TEST(RunCanopenOptions, PrintStartGivesSevenJointAnglesInDegreesOnOneLine) {
  const auto r = run_command(spb_program() + " run --task screw --print-start");
  ASSERT_EQ(r.exit_status, 0) << r.err;
  ASSERT_FALSE(spb::test::lines(r.out).empty());
  const std::vector<double> deg = spb::test::numbers(spb::test::lines(r.out)[0]);
  ASSERT_EQ(deg.size(), 7U) << r.out;
  for (double d : deg) EXPECT_LT(std::abs(d), 170.0) << r.out;
  EXPECT_EQ(line_count(r.out), 1U);
}

}  // namespace
