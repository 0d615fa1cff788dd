// Hostile and careless input to spb plan, the command dispatcher and spb virtual-arm (issue 17):
// every invalid input exits 2 with one short printable line on stderr and writes nothing;
// outputs appear whole or not at all; output errors are one line and exit 1.

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "run_command.hpp"

namespace {

using spb::test::lines;
using spb::test::read_file;
using spb::test::run_command;
using spb::test::scratch_dir;
using spb::test::spb_program;
using spb::test::write_file;

const std::string kHeader = "t,tb,x,y,z,qw,qx,qy,qz\n";
const std::string kTwo = kHeader + "0,0.5,0,0,0,1,0,0,0\n2,0.5,0.1,0,0,1,0,0,0\n";

std::string fig5() { return std::string(SPB_SOURCE_DIR) + "/examples/fig5.csv"; }

// The names in `dir`, hidden ones included.
std::vector<std::string> entries(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

// True when `line` has only printable ASCII or UTF-8 text bytes (no control bytes).
bool printable_line(const std::string& line) {
  return std::none_of(line.begin(), line.end(), [](char c) {
    const auto u = static_cast<unsigned char>(c);
    return u < 0x20 || u == 0x7F;
  });
}

// Exit status 2, nothing on stdout, one printable line on stderr containing `fragment`.
void expect_refused(const spb::test::CommandResult& r, const std::string& fragment, const std::string& what) {
  EXPECT_EQ(r.exit_status, 2) << what << ": " << r.err;
  EXPECT_TRUE(r.out.empty()) << what << ": " << r.out;
  const auto err = lines(r.err);
  ASSERT_EQ(err.size(), 1U) << what << ": " << r.err;
  EXPECT_TRUE(printable_line(err[0])) << what << ": " << err[0];
  EXPECT_NE(err[0].find(fragment), std::string::npos) << what << ": " << err[0];
}

// Runs spb plan in `dir` on w.csv holding `text`, with `args` after the file name.
spb::test::CommandResult plan_in(const std::string& dir, const std::string& text, const std::string& args = "") {
  write_file(dir + "/w.csv", text);
  return run_command("cd '" + dir + "' && " + spb_program() + " plan w.csv " + args);
}

// plan_in() in a fresh folder.
spb::test::CommandResult plan_text(const std::string& text, const std::string& args = "") {
  return plan_in(scratch_dir("hostile"), text, args);
}

// Case 4: a write that fails part-way (file-size limit) leaves the previous file and no temporary.
TEST(HostileInput, FailedWriteKeepsThePreviousOutput) {
  const std::string dir = scratch_dir("hostile-fsize");
  write_file(dir + "/out.csv", "OLD\n");
  const auto r = run_command("cd '" + dir + "' && ulimit -f 8 && " + spb_program() + " plan '" + fig5() + "' -o out.csv");
  EXPECT_EQ(r.exit_status, 1) << r.err;
  ASSERT_EQ(lines(r.err).size(), 1U) << r.err;
  EXPECT_NE(r.err.find("out.csv"), std::string::npos) << r.err;
  EXPECT_EQ(read_file(dir + "/out.csv"), "OLD\n");
  EXPECT_EQ(entries(dir), std::vector<std::string>{"out.csv"});
}

// Case 4: SIGINT while the samples are written removes the temporary, keeps the previous file.
TEST(HostileInput, InterruptedWriteKeepsThePreviousOutput) {
  const std::string dir = scratch_dir("hostile-sigint");
  write_file(dir + "/out.csv", "OLD\n");
  const auto r = run_command("cd '" + dir + "' && " + spb_program() + " plan '" + fig5() +
                             "' --rate 100000 -o out.csv & pid=$!; cd '" + dir +
                             "'; i=0; while [ $i -lt 300 ] && ! ls -A | grep -q '^[.]out[.]csv[.]'; do sleep 0.01; "
                             "i=$((i+1)); done; kill -INT $pid; wait $pid; echo status=$?");
  EXPECT_EQ(r.out, "status=130\n") << r.err;
  EXPECT_EQ(read_file(dir + "/out.csv"), "OLD\n");
  EXPECT_EQ(entries(dir), std::vector<std::string>{"out.csv"});
}

// Case 4: an output is written only after the whole input was validated.
TEST(HostileInput, InvalidInputWritesNoWaypointFile) {
  const std::string overlap = kHeader + "0,0.5,0,0,0,1,0,0,0\n1,0.5,0,0,0,1,0,0,0\n1.3,0.5,0,0,0,1,0,0,0\n";
  const std::string dir = scratch_dir("hostile-invalid");
  expect_refused(plan_in(dir, overlap, "--emit-waypoints e.csv -o out.csv"), "overlap", "blend overlap");
  EXPECT_EQ(entries(dir), std::vector<std::string>{"w.csv"});
}

// Case 4: a successful run leaves exactly the outputs, with the usual permissions.
TEST(HostileInput, OutputsAppearWholeWithNoTemporaries) {
  const std::string dir = scratch_dir("hostile-ok");
  write_file(dir + "/out.csv", "OLD\n");
  const auto r = run_command("cd '" + dir + "' && umask 022 && " + spb_program() + " plan '" + fig5() +
                             "' -o out.csv --emit-waypoints e.csv");
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_EQ(entries(dir), (std::vector<std::string>{"e.csv", "out.csv"}));
  EXPECT_EQ(lines(read_file(dir + "/out.csv")).size(), 8002U);
  const auto perms = std::filesystem::status(dir + "/out.csv").permissions();
  EXPECT_EQ(perms & std::filesystem::perms::all, std::filesystem::perms(0644));
  const auto devnull = run_command(spb_program() + " plan '" + fig5() + "' -o /dev/null");
  EXPECT_EQ(devnull.exit_status, 0) << devnull.err;
  EXPECT_TRUE(std::filesystem::is_character_file("/dev/null"));
}

// Case 5: every write error is one line and exit 1, with or without --summary.
TEST(HostileInput, StandardOutputErrorsAreReported) {
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  for (const std::string args : {"", "--summary"}) {
    const auto r = run_command(spb_program() + " plan '" + fig5() + "' " + args + " >/dev/full");
    EXPECT_EQ(r.exit_status, 1) << args;
    ASSERT_EQ(lines(r.err).size(), 1U) << args << ": " << r.err;
    EXPECT_NE(r.err.find("standard output"), std::string::npos) << r.err;
  }
  const auto file = run_command(spb_program() + " plan '" + fig5() + "' -o /dev/full");
  EXPECT_EQ(file.exit_status, 1);
  EXPECT_EQ(lines(file.err).size(), 1U) << file.err;
}

// Case 6: an output that is the input, or both outputs the same file, is refused.
TEST(HostileInput, OutputOverTheInputIsRefused) {
  const std::string dir = scratch_dir("hostile-same");
  write_file(dir + "/w.csv", kTwo);
  const std::pair<const char*, const char*> cases[] = {{"-o w.csv", "is the input"},
                                                        {"--emit-waypoints ./w.csv", "is the input"},
                                                        {"-o x.csv --emit-waypoints x.csv", "same file"}};
  for (const auto& [args, fragment] : cases) {
    const auto r = run_command("cd '" + dir + "' && " + spb_program() + " plan w.csv " + args);
    expect_refused(r, fragment, args);
    EXPECT_EQ(read_file(dir + "/w.csv"), kTwo);
  }
  EXPECT_EQ(entries(dir), std::vector<std::string>{"w.csv"});
}

// Case 7: a UTF-8 byte order mark and subnormal numbers, as spreadsheets write them.
TEST(HostileInput, AcceptsByteOrderMarkAndSubnormals) {
  const auto r = plan_text("\xEF\xBB\xBF" + kHeader + "0,0.5,1e-320,0,0,1,0,0,0\n2,0.5,0.1,0,4.9e-324,1,0,0,0\n",
                           "--rate 10");
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_EQ(lines(r.out).size(), 22U);
}

// Case 8: numbers that make no physical sense are refused, each with its own message.
TEST(HostileInput, RefusesPhysicallyAbsurdNumbers) {
  const std::string untimed = "x,y,z,qw,qx,qy,qz\n0,0,0,1,0,0,0\n1,0,0,1,0,0,0\n";
  expect_refused(plan_text("# limits: max-speed=1e-300 max-accel=1 max-angular-speed=1 max-angular-accel=1\n" + untimed),
                 "w.csv:1: limits:", "limits 1e-300");
  expect_refused(plan_text(untimed, "--max-speed 1e300 --max-accel 1 --max-angular-speed 1 --max-angular-accel 1"),
                 "--max-speed", "option 1e300");
  expect_refused(plan_text(kHeader + "1e15,0.5,0,0,0,1,0,0,0\n1000000000000002,0.5,0,0,0,1,0,0,0\n"),
                 "w.csv:2: column 't': '1e15' is beyond", "times 1e15");
  expect_refused(plan_text(kHeader + "1e8,0.5,0,0,0,1,0,0,0\n100000002,0.5,0,0,0,1,0,0,0\n"), "too large to sample",
                 "times 1e8 at 1 kHz");
  expect_refused(plan_text(kHeader + "0,0.5,0,0,0,1,0,0,0\n2,0.5,1e300,0,0,1,0,0,0\n"),
                 "w.csv:3: column 'x': '1e300' is beyond", "position 1e300");
  expect_refused(plan_text(kHeader + "0,0.5,0,0,0,1,0,0,0\n1e6,0.5,0,0,0,1,0,0,0\n"),
                 "more than the 100000000", "1e9 samples");
  expect_refused(plan_text(kHeader + "0,0.5,0,0,0,1,0,0,0\n2,0.5,0,0,0,1,0,0,0x1p3\n"), "is not a number", "hex float");
}

// Case 9: echoed input is escaped and cut; overlaps print with enough digits; what an input
// is, when it is not a file, is said at once.
TEST(HostileInput, MessagesAreShortPrintableAndPrecise) {
  const auto escapes = plan_text("t,tb,\x1B]0;owned\x07\x1B[31mred\r\xE2\x80\xAE,x\n");
  expect_refused(escapes, "unknown column '\\x1B]0;owned\\x07\\x1B[31mred\\r\\u{202E}'", "escapes");
  const auto huge = plan_text(std::string(1 << 20, 'h') + "\n");
  expect_refused(huge, "w.csv:1: line is longer than 4096 bytes", "1 MB header");
  EXPECT_LT(huge.err.size(), 200U);
  const auto cell = plan_text(kHeader + "0,0.5,0,0," + std::string(3000, '9') + "x,1,0,0,0\n");
  expect_refused(cell, "... (3001 bytes)' is not a number", "long cell");
  EXPECT_LT(cell.err.size(), 200U);
  const auto nul = plan_text(kHeader + std::string("0,0.5,0,0,0,1,0,0,0\0", 20) + "\n");
  expect_refused(nul, "w.csv:2: line contains a NUL byte", "NUL");
  const auto overlap = plan_text(kHeader + "0,0.5,0,0,0,1,0,0,0\n1,0.5,0,0,0,1,0,0,0\n1.75,0.5000001,0,0,0,1,0,0,0\n");
  expect_refused(overlap, "ends at 1.25 s, after 1.2499999000000002 s", "overlap of 1e-7 s");
  const std::string dir = scratch_dir("hostile-kinds");
  expect_refused(run_command(spb_program() + " plan '" + dir + "'"), "is a directory", "directory");
  expect_refused(run_command(spb_program() + " plan /dev/zero"), "/dev/zero: is a device", "/dev/zero");
  write_file(dir + "/big.csv", kHeader + std::string(17 << 20, '\n'));
  expect_refused(run_command(spb_program() + " plan '" + dir + "/big.csv'"), "larger than 16 MiB", "17 MiB file");
  const auto option = run_command(spb_program() + " plan w.csv --\x1B[2J" + std::string(500, 'o'));
  expect_refused(option, "unknown option '--\\x1B[2Jooo", "option echo");
  EXPECT_LT(option.err.size(), 200U);
}

// Every option value of spb plan is a plain decimal number or a non-empty name.
TEST(HostileInput, PlanOptionValuesAreStrict) {
  for (const std::string args : {"-o ''", "--emit-waypoints ''", "--rate 0x10", "--rate ' 5'", "--rate 5hz",
                                 "--rate 1e999", "--rate inf", "--max-speed 1,5"}) {
    expect_refused(plan_text(kTwo, args), "spb plan: ", args);
  }
}

// Case 11: the dispatcher's usage errors are one line.
TEST(HostileInput, DispatcherUsageErrorsAreOneLine) {
  expect_refused(run_command(spb_program()), "no command", "no command");
  expect_refused(run_command(spb_program() + " nonsense"), "unknown command 'nonsense'", "nonsense");
  const auto help = run_command(spb_program() + " --help");
  EXPECT_EQ(help.exit_status, 0);
  EXPECT_NE(help.out.find("exit status"), std::string::npos) << help.out;
}

// Case 11: spb virtual-arm refuses bad options with one line and exit 2 before touching a bus.
TEST(HostileInput, VirtualArmUsageErrorsAreOneLine) {
  const std::string va = spb_program() + " virtual-arm ";
  const std::pair<const char*, const char*> cases[] = {
      {"", "--iface is required"},
      {"--iface", "needs a value"},
      {"--iface vcan0 --bogus 1", "unknown option '--bogus'"},
      {"--iface 0123456789abcdef", "1 to 15 characters"},
      {"--iface vcan0 --initial-deg 1,2,3,4,5,6,7,8,9,10", "more values"},
      {"--iface vcan0 --nodes 3 --initial-deg 1,2,3,4", "only 3 nodes"},
      {"--iface vcan0 --silent 2147483648@1", "expected J@T"},
      {"--iface vcan0 --silent 7@1 --nodes 7", "joint 7"},
      {"--iface vcan0 --sdo-mute 7 --nodes 7", "joint 7"},
      {"--iface vcan0 --sdo-abort 9:6040", "expected J:INDEX"},
      {"--iface vcan0 --emcy 0@1:10000", "expected J@T"},
      {"--iface vcan0 --drop-pdos 0@1:1.5", "whole N"},
      {"--iface vcan0 --duration 1e400", "expected seconds"},
      {"--iface vcan0 --reset 0@inf", "expected J@T"},
      {"--iface vcan0 --nodes 0x7", "1..8"},
  };
  for (const auto& [args, fragment] : cases) expect_refused(run_command(va + args), fragment, args);
}

}  // namespace
