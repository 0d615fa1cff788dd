// Hardware-in-the-loop of `spb canopen` over vcan0 (in the test VM) against `spb virtual-arm`
// (seven PRL+-like CiA 402 nodes, ids 3..9), both as child processes: scan, typed SDO read and
// write with read-back (a segmented upload of 0x1008), dump by name, the CiA 402 state of a
// healthy and of a faulted drive, an absent node, SDO aborts with code and meaning, NMT
// commands seen in the heartbeats (on a raw socket of the test's own), and EMCY decoding.

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "hil_support.hpp"
#include "run_command.hpp"
#include "spb/hal/canopen/prl_objects.hpp"

namespace {

using namespace std::chrono_literals;
using spb::test::lines;
using spb::test::run_command;
using spb::test::spawn_process;
using spb::test::stop_process;

constexpr const char* kIface = "vcan0";
// The virtual arm's nodes (spb virtual-arm's defaults) and what each reports.
constexpr int kFirstNode = 3;
constexpr int kNodes = 7;
const std::string kDeviceName = "'Schunk PRL+ virtual drive'";

std::string spb() { return std::string(SPB_BINARY_DIR) + "/apps/spb"; }

// `spb canopen --if vcan0 ARGS` with a timeout generous for the emulated CPUs.
spb::test::CommandResult canopen(const std::string& args) {
  return run_command(spb() + " canopen --if " + kIface + " --timeout-ms 1000 " + args);
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

class CanopenCliHil : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!spb::test::has_interface(kIface)) GTEST_SKIP() << kIface << " absent (run through scripts/vm/hil-run)";
  }
  void TearDown() override {
    if (arm_ > 0) stop_process(arm_);
  }
  // Starts the virtual arm with `options` and waits until node 3 answers an SDO request.
  void start_arm(const std::vector<std::string>& options = {}) {
    std::vector<std::string> args = {spb(), "virtual-arm", "--iface", kIface, "--duration", "120"};
    args.insert(args.end(), options.begin(), options.end());
    arm_ = spawn_process(args);
    ASSERT_GT(arm_, 0);
    for (int i = 0; i < 50; ++i) {
      if (canopen("read 3 0x1000").exit_status == 0) return;
      std::this_thread::sleep_for(100ms);
    }
    FAIL() << "the virtual arm does not answer";
  }
  pid_t arm_ = -1;
};

TEST_F(CanopenCliHil, ScanFindsTheSevenNodesWithTypeAndSegmentedNameAndNoOthers) {
  start_arm();
  const auto r = canopen("scan");
  ASSERT_EQ(r.exit_status, 0) << r.err;
  std::set<int> found;
  for (const std::string& line : lines(r.out)) {
    int node = 0;
    if (std::sscanf(line.c_str(), "node %d:", &node) != 1) continue;
    found.insert(node);
    // VirtualPrlNode::kDeviceType: a CiA 402 servo drive.
    EXPECT_TRUE(contains(line, "device type 0x00020192 CiA 402 drive (servo drive)")) << line;
    EXPECT_TRUE(contains(line, "name " + kDeviceName)) << line;  // 25 bytes: a segmented upload
  }
  std::set<int> expected;
  for (int i = 0; i < kNodes; ++i) expected.insert(kFirstNode + i);
  EXPECT_EQ(found, expected) << r.out;
  EXPECT_TRUE(contains(r.out, "7 nodes found")) << r.out;
}

TEST_F(CanopenCliHil, TypedWritesReadBackAndAStringIsReadInSegments) {
  start_arm();
  auto w = canopen("write 5 0x1017:0 u16 150");
  ASSERT_EQ(w.exit_status, 0) << w.err;
  EXPECT_EQ(w.out, "node 5, 0x1017:00 producer heartbeat time (u16): written 150 (0x0096)\n");
  auto r = canopen("read 5 1017");
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_EQ(r.out, "node 5, 0x1017:00 producer heartbeat time (u16): 150 (0x0096)\n");
  // A signed value, and the other nodes keep theirs.
  w = canopen("write 7 0x607D:01 i32 -123456");
  ASSERT_EQ(w.exit_status, 0) << w.err;
  r = canopen("read 7 0x607d:1");
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_EQ(r.out, "node 7, 0x607D:01 software position limit: min (i32): -123456 (0xfffe1dc0)\n");
  r = canopen("read 6 0x607D:01");
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_EQ(r.out, "node 6, 0x607D:01 software position limit: min (i32): -180000 (0xfffd40e0)\n");
  // An i8 written as a hex bit pattern, read back as the table's type.
  w = canopen("write 7 0x60C2:02 i8 0xfe");
  ASSERT_EQ(w.exit_status, 0) << w.err;
  r = canopen("read 7 0x60C2:02");
  EXPECT_EQ(r.out, "node 7, 0x60C2:02 interpolation time period: index (i8): -2 (0xfe)\n") << r.err;
  // The device name: 25 bytes, more than an expedited transfer's 4.
  r = canopen("read 4 0x1008 str");
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_EQ(r.out, "node 4, 0x1008:00 manufacturer device name (str): " + kDeviceName + "\n");
  r = canopen("read 4 0x1008 hex");
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "(hex): 53 63 68 75 6e 6b 20")) << r.out;  // "Schunk "
  // A type that does not fit what the node sent: one line, exit 1.
  r = canopen("read 4 0x6041 u32");
  EXPECT_EQ(r.exit_status, 1);
  EXPECT_EQ(lines(r.err).size(), 1U) << r.err;
  EXPECT_TRUE(contains(r.err, "node 4, 0x6041:00: u32 needs 4 bytes, the node sent 2")) << r.err;
}

TEST_F(CanopenCliHil, SdoAbortsAreShownWithCodeAndMeaning) {
  start_arm({"--sdo-abort", "1:2050"});  // node 4 aborts every request for 0x2050
  auto r = canopen("read 5 0x2345");
  EXPECT_EQ(r.exit_status, 1);
  EXPECT_EQ(r.err,
            "spb canopen: node 5, 0x2345:00: SDO abort 0x06020000 (object does not exist in the object dictionary)\n");
  EXPECT_EQ(r.out, "");
  r = canopen("write 5 0x1017 u32 100");  // a 2-byte object
  EXPECT_EQ(r.exit_status, 1);
  EXPECT_EQ(r.err,
            "spb canopen: node 5, 0x1017:00: SDO abort 0x06070010 (data type does not match, length of service "
            "parameter does not match)\n");
  r = canopen("write 5 0x6041 u16 6");
  EXPECT_EQ(r.exit_status, 1);
  EXPECT_EQ(r.err, "spb canopen: node 5, 0x6041:00: SDO abort 0x06010002 (attempt to write a read only object)\n");
  r = canopen("read 4 0x2050");
  EXPECT_EQ(r.exit_status, 1);
  EXPECT_EQ(r.err, "spb canopen: node 4, 0x2050:00: SDO abort 0x08000000 (general error)\n");
  r = canopen("read 5 0x2050");
  EXPECT_EQ(r.exit_status, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "extended status (Schunk) (u8): 3 (0x03)")) << r.out;
}

TEST_F(CanopenCliHil, DumpShowsEveryPrlObjectByNameAndTheAbortsOfMissingOnes) {
  start_arm({"--sdo-abort", "1:2050"});
  const auto r = canopen("dump 4");
  ASSERT_EQ(r.exit_status, 0) << r.err;
  const auto objects = spb::hal::canopen::prl_objects();
  const std::vector<std::string> rows = lines(r.out);
  ASSERT_EQ(rows.size(), objects.size() + 2) << r.out;  // a header, one row per object, a summary
  for (std::size_t i = 0; i < objects.size(); ++i) {
    char address[16];
    std::snprintf(address, sizeof address, "0x%04X:%02X", objects[i].index, objects[i].sub);
    EXPECT_EQ(rows[i + 1].rfind(std::string(address) + "  " + objects[i].name, 0), 0U) << rows[i + 1];
  }
  EXPECT_TRUE(contains(r.out, kDeviceName)) << r.out;
  EXPECT_TRUE(contains(r.out, "0x2050:00  extended status (Schunk)")) << r.out;
  EXPECT_TRUE(contains(r.out, "SDO abort 0x08000000 (general error)")) << r.out;
  EXPECT_TRUE(contains(r.out, "0x6502:00  supported drive modes")) << r.out;
  EXPECT_TRUE(contains(r.out, "67 (0x00000043)")) << r.out;  // pp, vl, ip
  EXPECT_TRUE(contains(r.out, "node 4: " + std::to_string(objects.size() - 1) + " read, 1 not")) << r.out;
}

TEST_F(CanopenCliHil, AnAbsentNodeIsOneLineAndExitOne) {
  start_arm({"--sdo-mute", "2"});  // node 5 is there but never answers SDO
  for (const char* args : {"read 12 0x1000", "dump 12", "state 12"}) {
    const auto r = run_command(spb() + " canopen --if vcan0 --timeout-ms 300 " + args);
    EXPECT_EQ(r.exit_status, 1) << args;
    EXPECT_EQ(lines(r.err).size(), 1U) << r.err;
    EXPECT_TRUE(contains(r.err, "spb canopen: node 12, 0x")) << r.err;
    EXPECT_TRUE(contains(r.err, ": no answer within 300 ms")) << r.err;
  }
  const auto r = run_command(spb() + " canopen --if vcan0 --timeout-ms 300 state 5");
  EXPECT_EQ(r.exit_status, 1);
  EXPECT_EQ(r.err, "spb canopen: node 5, 0x6041:00: no answer within 300 ms\n");
  const auto bad = canopen("read 128 0x1000");
  EXPECT_EQ(bad.exit_status, 2);
  EXPECT_EQ(lines(bad.err).size(), 1U) << bad.err;
}

TEST_F(CanopenCliHil, EmcyAndStateOfAFaultedDriveAreDecoded) {
  // The listener first, so the EMCY cannot come before it listens.
  const std::string out = spb::test::vm_out_dir() + "/canopen_cli_emcy.txt";
  const pid_t listener = spawn_process({"/bin/sh", "-c",
                                        "exec " + spb() + " canopen --if vcan0 emcy --count 1 --seconds 30 > " + out});
  ASSERT_GT(listener, 0);
  for (int i = 0; i < 100 && !contains(spb::test::read_file(out), "listening"); ++i) std::this_thread::sleep_for(50ms);
  ASSERT_TRUE(contains(spb::test::read_file(out), "listening for EMCY on vcan0")) << spb::test::read_file(out);
  start_arm({"--emcy", "2@2.0:7121"});  // node 5, motor blocked, 2 s after the arm starts

  auto healthy = canopen("state 4");
  ASSERT_EQ(healthy.exit_status, 0) << healthy.err;
  EXPECT_TRUE(contains(healthy.out, "node 4: statusword 0x0640: switch on disabled; remote, target reached"))
      << healthy.out;
  EXPECT_TRUE(contains(healthy.out, "node 4: mode of operation (0x6061): 2, velocity (vl)")) << healthy.out;
  EXPECT_TRUE(contains(healthy.out, "node 4: error code (0x603F): 0x0000, error reset or no error")) << healthy.out;
  EXPECT_TRUE(contains(healthy.out, "node 4: error register (0x1001): 0x00, none")) << healthy.out;

  int status = 0;
  ASSERT_EQ(waitpid(listener, &status, 0), listener);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  const std::string heard = spb::test::read_file(out);
  EXPECT_TRUE(contains(heard,
                       "node 5: EMCY 0x7121 motor blocked, error register 0x01 (generic error), vendor 00 00 00 00 00"))
      << heard;
  EXPECT_TRUE(contains(heard, "1 EMCY frame\n")) << heard;

  const auto faulted = canopen("state 5");
  ASSERT_EQ(faulted.exit_status, 0) << faulted.err;
  EXPECT_TRUE(contains(faulted.out, "node 5: statusword 0x0608: fault; remote, target reached")) << faulted.out;
  EXPECT_TRUE(contains(faulted.out, "node 5: error code (0x603F): 0x7121, motor blocked")) << faulted.out;
  EXPECT_TRUE(contains(faulted.out, "node 5: error register (0x1001): 0x01, generic error")) << faulted.out;
}

// The state byte of the next heartbeat (or boot-up) of `node` on `s` after `guard` at most;
// -1 when none came. Frames already queued are taken first.
int next_heartbeat(int s, int node, std::chrono::milliseconds guard) {
  const auto end = std::chrono::steady_clock::now() + guard;
  while (std::chrono::steady_clock::now() < end) {
    pollfd p{s, POLLIN, 0};
    if (poll(&p, 1, 50) <= 0) continue;
    can_frame f{};
    if (read(s, &f, sizeof f) != static_cast<ssize_t>(sizeof f)) continue;
    if (f.can_id == static_cast<canid_t>(0x700 + node) && f.len == 1) return f.data[0] & 0x7F;
  }
  return -1;
}

void drain(int s) {
  can_frame f{};
  pollfd p{s, POLLIN, 0};
  while (poll(&p, 1, 0) > 0 && read(s, &f, sizeof f) > 0) {
  }
}

TEST_F(CanopenCliHil, NmtCommandsChangeWhatTheHeartbeatShows) {
  start_arm();
  const int raw = spb::test::open_raw_peer(kIface);
  ASSERT_GE(raw, 0);
  ASSERT_EQ(canopen("write 6 0x1017 u16 50").exit_status, 0);
  EXPECT_EQ(next_heartbeat(raw, 6, 3000ms), 0x7F);  // pre-operational after power-on
  const struct {
    const char* command;
    int state;
    const char* shown;
  } steps[] = {{"start", 0x05, "operational"}, {"stop", 0x04, "stopped"}, {"preop", 0x7F, "pre-operational"}};
  for (const auto& step : steps) {
    const auto r = canopen(std::string("nmt ") + step.command + " 6 --seconds 3");
    EXPECT_EQ(r.exit_status, 0) << r.err;
    EXPECT_TRUE(contains(r.out, std::string("NMT ") + step.command + " sent to node 6")) << r.out;
    EXPECT_TRUE(contains(r.out, std::string("node 6: heartbeat ") + step.shown + "\n")) << r.out;
    drain(raw);
    EXPECT_EQ(next_heartbeat(raw, 6, 3000ms), step.state) << step.command;  // seen on our own socket
    if (step.state == 0x04) {  // a stopped node does not answer SDO
      const auto sdo = run_command(spb() + " canopen --if vcan0 --timeout-ms 300 read 6 0x1000");
      EXPECT_EQ(sdo.exit_status, 1);
      EXPECT_EQ(sdo.err, "spb canopen: node 6, 0x1000:00: no answer within 300 ms\n");
    }
  }
  // Reset: a boot-up (after the pre-operational heartbeats queued while the command started),
  // then no heartbeat (0x1017 is back to 0), and the node answers again.
  drain(raw);
  const auto r = canopen("nmt reset 6 --seconds 3");
  EXPECT_EQ(r.exit_status, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "node 6: heartbeat boot-up\n")) << r.out;
  int state = -1;
  for (int i = 0; i < 100 && state != 0x00; ++i) {
    state = next_heartbeat(raw, 6, 1000ms);
    if (state < 0) break;
    EXPECT_EQ(state == 0x7F || state == 0x00, true) << state;
  }
  EXPECT_EQ(state, 0x00);
  EXPECT_EQ(next_heartbeat(raw, 6, 500ms), -1);
  const auto back = canopen("read 6 0x1017");
  EXPECT_EQ(back.out, "node 6, 0x1017:00 producer heartbeat time (u16): 0 (0x0000)\n") << back.err;
  // A command to every node: each answers with its boot-up.
  const auto all = canopen("nmt reset-comm all --seconds 2");
  EXPECT_EQ(all.exit_status, 0) << all.err;
  for (int i = 0; i < kNodes; ++i) {
    EXPECT_TRUE(contains(all.out, "node " + std::to_string(kFirstNode + i) + ": heartbeat boot-up")) << all.out;
  }
  close(raw);
}

}  // namespace
