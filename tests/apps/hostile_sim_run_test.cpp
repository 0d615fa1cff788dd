// Hostile and careless input to spb sim and spb run (issue 17): long simulations stream their
// records and absurd ones are refused; user strings never reach gnuplot as code; a plot that
// fails is an error; outputs are checked before the work starts; SIGHUP and an early SIGTERM
// end spb run through the safe stop; every refusal is exit 2 and one line.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "run_command.hpp"

namespace {

using spb::test::gnuplot_available;
using spb::test::lines;
using spb::test::read_file;
using spb::test::run_command;
using spb::test::shell_quoted;
using spb::test::scratch_dir;
using spb::test::spb_program;
using spb::test::write_file;

std::string fig5() { return std::string(SPB_SOURCE_DIR) + "/examples/fig5.csv"; }



// Exit status `status`, one printable line on stderr containing `fragment`.
void expect_one_line(const spb::test::CommandResult& r, int status, const std::string& fragment, const std::string& what) {
  EXPECT_EQ(r.exit_status, status) << what << ": " << r.out << r.err;
  const auto err = lines(r.err);
  ASSERT_EQ(err.size(), 1U) << what << ": " << r.err;
  EXPECT_TRUE(std::none_of(err[0].begin(), err[0].end(), [](char c) { return static_cast<unsigned char>(c) < 0x20; }))
      << what << ": " << err[0];
  EXPECT_NE(err[0].find(fragment), std::string::npos) << what << ": " << err[0];
}

// Largest resident set (KiB) of the children waited for so far.
long children_max_rss_kib() {
  rusage usage{};
  getrusage(RUSAGE_CHILDREN, &usage);
  return usage.ru_maxrss;
}

// Case 1 (first in this file: it measures the children's peak memory): a simulation seven
// times longer needs no more memory, its records are streamed.
TEST(HostileSim, LongSimulationsStreamTheirRecords) {
  const std::string dir = scratch_dir("hostile-stream");
  // PATH without gnuplot: its memory, which grows with the data it plots, would count too.
  const auto short_run = run_command("PATH=/nonexistent " + spb_program() + " sim --task fig5 --duration 10 --out '" +
                                     dir + "/a'");
  ASSERT_EQ(short_run.exit_status, 0) << short_run.err;
  const long short_rss = children_max_rss_kib();
  const auto long_run = run_command("PATH=/nonexistent " + spb_program() + " sim --task fig5 --duration 70 --out '" +
                                    dir + "/b'");
  ASSERT_EQ(long_run.exit_status, 0) << long_run.err;
  const long long_rss = children_max_rss_kib();
  EXPECT_LT(long_rss - short_rss, 8 * 1024) << "KiB: " << short_rss << " then " << long_rss;
  EXPECT_GT(lines(read_file(dir + "/b/trajectory.csv")).size(), 1U + 70000U);
}

// Cases 1 and 8: absurd durations and seeds are refused before anything runs.
TEST(HostileSim, AbsurdNumbersAreRefused) {
  for (const std::string args : {"--duration 86400000", "--duration 1e12", "--duration 1e300", "--seed 1e30",
                                 "--seed -1", "--lag 1e300", "--noise nan"}) {
    const auto r = run_command(spb_program() + " sim --task fig5 " + args);
    expect_one_line(r, 2, args.substr(0, args.find(' ')), args);
    EXPECT_TRUE(r.out.empty()) << args << ": " << r.out;
  }
  const std::string dir = scratch_dir("hostile-far");
  write_file(dir + "/w.csv", "t,tb,x,y,z,qw,qx,qy,qz\n0,0.5,1e300,0,0,1,0,0,0\n2,0.5,0,0,0,1,0,0,0\n");
  expect_one_line(run_command(spb_program() + " sim '" + dir + "/w.csv'"), 2, "w.csv:2: column 'x'", "1e300 m");
  write_file(dir + "/t.csv", "t,tb,x,y,z,qw,qx,qy,qz\n0,0.5,0,0,0,1,0,0,0\n2e6,0.5,0,0,0,1,0,0,0\n");
  expect_one_line(run_command(spb_program() + " sim '" + dir + "/t.csv'"), 2, "t.csv: ", "2e6 s");
}

// Case 3: a file name with quotes reaches gnuplot as text, never as code.
TEST(HostileSim, FileNamesNeverRunAsGnuplotCode) {
  if (!gnuplot_available()) GTEST_SKIP() << "no gnuplot";
  const std::string dir = scratch_dir("hostile-gnuplot");
  for (const std::string name : {"x'; system \"touch pwned\"; print '.csv", "bob's.csv", "new\nline.csv"}) {
    std::filesystem::copy_file(fig5(), dir + "/" + name, std::filesystem::copy_options::overwrite_existing);
    const auto r = run_command("cd '" + dir + "' && " + spb_program() + " sim " + shell_quoted(name) +
                               " --duration 1 --out out");
    EXPECT_EQ(r.exit_status, 0) << name << ": " << r.err;
    EXPECT_TRUE(std::filesystem::exists(dir + "/out/orientation.png")) << name << ": " << r.out;
    EXPECT_TRUE(std::filesystem::exists(dir + "/out/tracking_error.png")) << name;
    EXPECT_FALSE(std::filesystem::exists(dir + "/out/pwned")) << name;
    EXPECT_FALSE(std::filesystem::exists(dir + "/pwned")) << name;
    std::filesystem::remove_all(dir + "/out");
  }
}

// Case 3: a plot that fails is one line and exit 1, not a silent success.
TEST(HostileSim, AFailingPlotIsAnError) {
  const std::string dir = scratch_dir("hostile-plotfail");
  std::filesystem::create_directories(dir + "/bin");
  write_file(dir + "/bin/gnuplot", "#!/bin/sh\nexit 3\n");
  std::filesystem::permissions(dir + "/bin/gnuplot", std::filesystem::perms(0755));
  const auto r = run_command("PATH='" + dir + "/bin':\"$PATH\" " + spb_program() +
                             " sim --task fig5 --duration 1 --out '" + dir + "/out'");
  expect_one_line(r, 1, "gnuplot", "failing gnuplot");
}

// Case 10: an output folder that cannot be made is one line, before the simulation runs;
// a folder name that starts with '-' is a folder name.
TEST(HostileSim, OutputFolderIsCheckedFirst) {
  const auto r = run_command(spb_program() + " sim --task fig5 --out /dev/null/x");
  expect_one_line(r, 1, "/dev/null/x", "unwritable --out");
  EXPECT_EQ(r.out.find("position error"), std::string::npos) << "simulated before failing: " << r.out;
  const std::string dir = scratch_dir("hostile-dash");
  const auto dash = run_command("cd '" + dir + "' && " + spb_program() + " sim --task fig5 --duration 1 --out -dash");
  EXPECT_EQ(dash.exit_status, 0) << dash.err;
  EXPECT_TRUE(std::filesystem::exists(dir + "/-dash/trajectory.csv"));
}

// Case 6: an output over the input is refused.
TEST(HostileSim, OutputOverTheInputIsRefused) {
  const std::string dir = scratch_dir("hostile-sim-same");
  std::filesystem::copy_file(fig5(), dir + "/joints.csv");
  const std::string before = read_file(dir + "/joints.csv");
  expect_one_line(run_command(spb_program() + " sim '" + dir + "/joints.csv' --out '" + dir + "'"), 2, "input",
                  "sim --out over the input");
  EXPECT_EQ(read_file(dir + "/joints.csv"), before);
  std::filesystem::copy_file(fig5(), dir + "/w.csv");
  expect_one_line(run_command(spb_program() + " run '" + dir + "/w.csv' --drives sim --log '" + dir + "/w.csv'"), 2,
                  "input", "run --log over the input");
  EXPECT_EQ(read_file(dir + "/w.csv"), read_file(fig5()));
}

// Case 5: a log that cannot be written is one line and exit 1, and no count claims otherwise.
TEST(HostileRun, LogWriteErrorsAreReported) {
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  const auto r = run_command(spb_program() + " run --task screw --drives sim --duration 0.5 --log /dev/full");
  expect_one_line(r, 1, "/dev/full", "--log /dev/full");
  EXPECT_EQ(r.out.find("records written to /dev/full"), std::string::npos) << r.out;
}

// Case 11 (and 8): options of spb run are checked strictly.
TEST(HostileRun, OptionsAreCheckedStrictly) {
  const std::pair<const char*, const char*> cases[] = {
      {"--drives sim --cpu 1000000", "--cpu"},
      {"--drives sim --cpu 1e3", "--cpu"},
      {"--drives canopen --iface 0123456789abcdef", "--iface"},
      {"--drives sim --duration 1e300", "--duration"},
      {"--drives sim --stop-after-overruns 4294967296", "--stop-after-overruns"},
      {"--drives canopen --iface vcan0 --first-node 0x3", "--first-node"},
      {"--drives sim --\x1B[2J", "unexpected argument '--\\x1B[2J'"},
  };
  for (const auto& [args, fragment] : cases) {
    const auto r = run_command(spb_program() + " run --task screw " + args);
    expect_one_line(r, 2, fragment, args);
    EXPECT_TRUE(r.out.empty()) << args << ": " << r.out;
  }
}

// Starts `spb run` directly (no shell, so signals reach it), stdout to `out`.
pid_t start_run(const std::string& out, const std::string& log, const char* duration) {
  const pid_t child = fork();
  if (child == 0) {
    if (std::freopen(out.c_str(), "w", stdout) == nullptr) _exit(126);
    const std::string program = std::string(SPB_BINARY_DIR) + "/apps/spb";
    execl(program.c_str(), program.c_str(), "run", "--task", "screw", "--drives", "sim", "--duration", duration,
          "--late-cycles", "1000", "--log", log.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return child;
}

// True when process `pid` catches signal `sig` (its SigCgt mask in /proc).
bool catches(pid_t pid, int sig) {
  const std::string status = read_file("/proc/" + std::to_string(pid) + "/status");
  const auto at = status.find("SigCgt:");
  if (at == std::string::npos) return false;
  const unsigned long long mask = std::strtoull(status.c_str() + at + 7, nullptr, 16);
  return ((mask >> (sig - 1)) & 1ULL) != 0;
}

// Case 2: SIGHUP (a closed terminal) is handled like SIGTERM: safe stop, summary, whole log.
TEST(HostileRun, SighupEntersTheSafeStop) {
  if (spb_program() != std::string(SPB_BINARY_DIR) + "/apps/spb") GTEST_SKIP() << "signals need the program itself";
  const std::string dir = scratch_dir("hostile-sighup");
  const pid_t child = start_run(dir + "/out.txt", dir + "/run.csv", "30");
  ASSERT_GT(child, 0);
  for (int i = 0; i < 600 && lines(read_file(dir + "/out.txt")).empty(); ++i) usleep(50 * 1000);
  usleep(200 * 1000);
  ASSERT_EQ(kill(child, SIGHUP), 0);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 0);
  const std::string text = read_file(dir + "/out.txt");
  EXPECT_NE(text.find("ended: stop requested (SIGHUP)"), std::string::npos) << text;
  EXPECT_NE(text.find("drives disabled"), std::string::npos) << text;
  const std::string log = read_file(dir + "/run.csv");
  ASSERT_FALSE(log.empty());
  EXPECT_EQ(log.back(), '\n') << "last record cut";
}

// Case 2: the handlers are in place before the start-up, and a SIGTERM during the start-up
// still ends in the safe stop with a summary.
TEST(HostileRun, SigtermDuringStartUpEndsCleanly) {
  if (spb_program() != std::string(SPB_BINARY_DIR) + "/apps/spb") GTEST_SKIP() << "signals need the program itself";
  const std::string dir = scratch_dir("hostile-early");
  const pid_t child = start_run(dir + "/out.txt", dir + "/run.csv", "30");
  ASSERT_GT(child, 0);
  bool caught = false;
  for (int i = 0; i < 20000 && !(caught = catches(child, SIGTERM) && catches(child, SIGHUP)); ++i) usleep(500);
  const std::string at_install = read_file(dir + "/out.txt");
  ASSERT_EQ(kill(child, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  EXPECT_TRUE(caught) << "no SIGTERM and SIGHUP handlers";
  EXPECT_EQ(at_install.find("drives:"), std::string::npos) << "handlers installed only after the start-up";
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 0);
  const std::string text = read_file(dir + "/out.txt");
  EXPECT_NE(text.find("ended: stop requested (SIGTERM)"), std::string::npos) << text;
}

}  // namespace
