// Hardware-in-the-loop over vcan0 (in the test VM): the CANopen master (CanopenDrives over
// SocketCanBus, this process, 1 kHz on the monotonic clock) against `spb virtual-arm` (a
// separate process), with `candump -L` recording the bus. The normal run's log is checked by
// an independent script (tests/hil/check_canopen_candump.py) for the NMT/SDO start-up
// sequence, the SYNC period and the PDO contents. Fault runs, each ending in the group's
// Fault state (every joint sent to Quick Stop) and, where recovery is defined, re-enabled
// through a full re-initialisation: EMCY, fault bit, node reset, silent drive, wrong TPDO length,
// missed TPDOs, bus-off, loss of the master's heartbeat (the drives stop on their own), and
// an SDO timeout or abort at start-up (no recovery: the node stays unusable).
// Timeouts are generous (hil_config): the VM is QEMU without KVM, with millisecond stalls.

#include <gtest/gtest.h>
#include <time.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "hil_support.hpp"
#include "run_command.hpp"
#include "spb/hal/canopen/canopen_drives.hpp"
#include "spb/port/linux/socket_can_bus.hpp"

namespace {

using namespace std::chrono_literals;
using spb::hal::DriveState;
using spb::hal::Nanoseconds;
namespace co = spb::hal::canopen;

constexpr int kDofs = 7;
constexpr const char* kIface = "vcan0";

using spb::test::spawn_process;
using spb::test::stop_process;

// Generous timeouts: QEMU without KVM has millisecond-scale scheduling jitter.
co::CanopenConfig<kDofs> hil_config() {
  auto c = co::consecutive_nodes<kDofs>(3);
  c.exchange_period = 4ms;
  c.master_heartbeat = 20ms;
  c.joint.boot_timeout = 2000ms;
  c.joint.sdo_timeout = 300ms;
  c.joint.node_heartbeat = 50ms;
  c.joint.node_heartbeat_timeout = 600ms;
  c.joint.master_heartbeat_timeout = 400ms;
  // 250 interpolation periods (1 s): the drives' set-point watchdog must not trip on the VM's
  // scheduling (a non-RT process in QEMU stalls for hundreds of ms on a loaded host); the
  // master-heartbeat consumer (400 ms) still stops them when the master hangs.
  c.joint.sync_timeout_factor = 250;
  c.joint.stale_limit = 25;
  c.joint.enable_timeout_cycles = 1000;
  return c;
}

struct Master {
  explicit Master(const char* iface = kIface, co::CanopenConfig<kDofs> config = hil_config())
      : drives(bus, config) {
    spb::port::linux_::SocketCanConfig cfg;
    cfg.interface = iface;
    open_status = bus.open(cfg);
  }
  // Runs the 1 kHz loop for `duration`, calling `each` after every update.
  template <class Each>
  void run(Nanoseconds duration, Each each) {
    timespec next{};
    clock_gettime(CLOCK_MONOTONIC, &next);
    const Nanoseconds end = now() + duration;
    while (now() < end) {
      (void)drives.update(now());
      if (each()) return;
      next.tv_nsec += 1'000'000;
      if (next.tv_nsec >= 1'000'000'000) {
        next.tv_nsec -= 1'000'000'000;
        ++next.tv_sec;
      }
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
    }
  }
  void run(Nanoseconds duration) {
    run(duration, [] { return false; });
  }
  Nanoseconds now() const {
    return std::chrono::duration_cast<Nanoseconds>(std::chrono::steady_clock::now() - start);
  }
  // The next measurement that is valid (every joint's TPDOs of one exchange arrived), with the
  // loop still running: a read at an arbitrary instant can catch one stale exchange in the VM
  // (issue 16 item 7). Waits at most `budget` (a stall guard; the caller asserts validity).
  spb::hal::JointDrives<kDofs, double>::Measurement next_valid_read(Nanoseconds budget = 500ms) {
    auto m = drives.read();
    run(budget, [&] {
      m = drives.read();
      return m.valid;
    });
    return m;
  }
  bool enable(Nanoseconds budget) {
    EXPECT_TRUE(drives.enable().ok());
    run(budget, [&] { return drives.status().state == DriveState::Enabled; });
    return drives.status().state == DriveState::Enabled;
  }

  // Joint i's phase, fault and configuration step, for failure messages.
  std::string describe(int i) const {
    const co::CanopenJoint& j = drives.joint(i);
    char text[160];
    std::snprintf(text, sizeof text, "joint %d: %s, fault %s, configuration step %zu, statusword 0x%04X", i,
                  co::to_string(j.phase()), co::to_string(j.fault_cause()), j.config_step(),
                  static_cast<unsigned>(j.statusword()));
    return text;
  }

  spb::port::linux_::SocketCanBus bus;
  spb::Status open_status;
  co::CanopenDrives<kDofs> drives;
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
};

struct Arm {
  explicit Arm(std::vector<std::string> faults, const char* iface = kIface) {
    std::vector<std::string> args = {std::string(SPB_BINARY_DIR) + "/apps/spb", "virtual-arm", "--iface", iface,
                                     "--duration", "60"};
    args.insert(args.end(), faults.begin(), faults.end());
    pid = spawn_process(args);
    std::this_thread::sleep_for(300ms);
  }
  ~Arm() { stop_process(pid); }
  pid_t pid;
};

class CanopenHil : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!spb::test::has_interface(kIface)) GTEST_SKIP() << kIface << " absent (run through scripts/vm/hil-run)";
  }
};

Eigen::Matrix<double, kDofs, 1> command() {
  Eigen::Matrix<double, kDofs, 1> v;
  v << 0.1, -0.2, 0.05, 0.3, -0.1, 0.2, -0.05;
  return v;
}

TEST_F(CanopenHil, StartsTracksAndTheCandumpLogPassesTheIndependentCheck) {
  const std::string log = spb::test::vm_out_dir() + "/canopen_normal.log";
  spb::test::CandumpRecorder dump(kIface, log);
  {
    Arm arm({});
    Master m;
    ASSERT_TRUE(m.open_status.ok()) << m.bus.error_message();
    const Nanoseconds t0 = m.now();
    ASSERT_TRUE(m.enable(5s)) << m.describe(0);
    std::printf("start-up to Operation Enabled: %.1f ms\n", static_cast<double>((m.now() - t0).count()) * 1e-6);
    m.run(50ms);
    const auto before = m.next_valid_read();
    ASSERT_TRUE(before.valid);
    ASSERT_TRUE(m.drives.command_velocity(command()).ok());
    const Nanoseconds t1 = m.now();
    int invalid = 0;
    m.run(2s, [&] {
      invalid += m.drives.read().valid ? 0 : 1;
      return m.drives.status().state != DriveState::Enabled;
    });
    ASSERT_EQ(m.drives.status().state, DriveState::Enabled) << m.describe(0);
    const auto after = m.next_valid_read();
    ASSERT_TRUE(after.valid) << "no complete exchange in 500 ms while enabled";
    const double elapsed = static_cast<double>((m.now() - t1).count()) * 1e-9;
    for (int i = 0; i < kDofs; ++i) {
      // One or two exchange periods of latency at either end, on a jittery emulated clock.
      EXPECT_NEAR(after.position(i) - before.position(i), command()(i) * elapsed, std::abs(command()(i)) * 0.03 + 2e-3)
          << "joint " << i;
    }
    std::printf("stale reads in 2 s at 1 kHz: %d, SYNCs sent %u\n", invalid, m.drives.diagnostics().syncs_sent);
    m.drives.disable();
    m.run(50ms);
  }
  ASSERT_TRUE(dump.stop()) << "no candump log";
  // The drives' set-point timeout is 1 s here (hil_config); the SYNC is held to 100 ms.
  EXPECT_EQ(spb::test::run_candump_check(log, "--nodes 3-9 --sync-period-ms 4 --max-sync-gap-ms 100").exit_status, 0);
}

// Enables the group and commands command(): the start of every mid-run fault scenario.
void enable_and_move(Master& m) {
  ASSERT_TRUE(m.open_status.ok()) << m.bus.error_message();
  ASSERT_TRUE(m.enable(5s)) << m.describe(0);
  ASSERT_TRUE(m.drives.command_velocity(command()).ok());
}

// Re-enables a faulted group (a full re-initialisation) and checks that it runs again.
void expect_recovery(Master& m, int joint) {
  ASSERT_TRUE(m.enable(5s)) << m.describe(joint);
  ASSERT_TRUE(m.drives.command_velocity(command()).ok());
  m.run(200ms);
  EXPECT_EQ(m.drives.status().state, DriveState::Enabled) << m.describe(joint);
}

// Waits for the group to fault on `joint` with `cause` and the fault code `code`, checks that
// the fault stays latched for `latched` (the injected fault is over by then), then re-enables
// the group and checks that it runs again.
void expect_fault_then_recover(Master& m, int joint, co::JointFault cause, std::uint32_t code, Nanoseconds fault_within,
                               Nanoseconds latched = 300ms) {
  m.run(fault_within, [&] { return m.drives.status().state == DriveState::Fault; });
  ASSERT_EQ(m.drives.status().state, DriveState::Fault);
  std::printf("fault %s (code 0x%X) on joint %d, %.1f ms after its last TPDO\n",
              co::to_string(m.drives.joint(joint).fault_cause()), static_cast<unsigned>(m.drives.status().fault_code),
              joint, static_cast<double>((m.now() - m.drives.joint(joint).stamp()).count()) * 1e-6);
  EXPECT_EQ(m.drives.status().fault_joint, joint);
  EXPECT_EQ(m.drives.joint(joint).fault_cause(), cause);
  EXPECT_EQ(m.drives.status().fault_code, code);
  m.run(latched);
  EXPECT_EQ(m.drives.status().state, DriveState::Fault) << "a fault stays latched until the group is re-enabled";
  expect_recovery(m, joint);
}

TEST_F(CanopenHil, EmcyFaultsAndRecovers) {
  Arm arm({"--emcy", "2@3.0:4310"});
  Master m;
  ASSERT_NO_FATAL_FAILURE(enable_and_move(m));
  expect_fault_then_recover(m, 2, co::JointFault::Emcy, 0x4310, 3s);
}

TEST_F(CanopenHil, NodeResetMidRunFaultsAndRecovers) {
  Arm arm({"--reset", "5@3.0"});
  Master m;
  ASSERT_NO_FATAL_FAILURE(enable_and_move(m));
  expect_fault_then_recover(m, 5, co::JointFault::UnexpectedBoot, co::emcy_code::kGeneric, 3s);
}

TEST_F(CanopenHil, AFaultBitWithoutEmcyFaultsAndRecoversThroughTheFaultReset) {
  Arm arm({"--fault-bit", "6@3.0"});  // the statusword reports Fault, no EMCY is sent
  Master m;
  ASSERT_NO_FATAL_FAILURE(enable_and_move(m));
  expect_fault_then_recover(m, 6, co::JointFault::FaultBit, co::emcy_code::kGeneric, 3s);
}

TEST_F(CanopenHil, WrongPdoLengthFaultsAndRecovers) {
  Arm arm({"--wrong-pdo-length", "3@3.0:0.2"});  // TPDO3 with 6 bytes instead of 8 for 0.2 s
  Master m;
  ASSERT_NO_FATAL_FAILURE(enable_and_move(m));
  expect_fault_then_recover(m, 3, co::JointFault::PdoLength, co::emcy_code::kPdoLength, 3s);
}

TEST_F(CanopenHil, MissedPdosFaultAfterTheStaleLimitAndRecover) {
  // 40 SYNCs without TPDOs from joint 1: past the 25-cycle stale limit of hil_config().
  Arm arm({"--drop-pdos", "1@3.0:40"});
  Master m;
  ASSERT_NO_FATAL_FAILURE(enable_and_move(m));
  int stale = 0;
  m.run(3s, [&] {
    stale += m.drives.read().valid ? 0 : 1;
    return m.drives.status().state == DriveState::Fault;
  });
  // Stale from the first exchange that misses a TPDO, faulted at the 25th: 24 exchange
  // periods of 4 ms at 1 kHz (97 cycles measured on an idle host), less up to one period
  // when a late SYNC keeps its grid (the next comes early).
  EXPECT_GE(stale, (25 - 2) * 4) << "the measurement is marked stale before the fault";
  expect_fault_then_recover(m, 1, co::JointFault::PdoTimeout, co::emcy_code::kRpdoTimeout, 1s);
}

TEST_F(CanopenHil, BusOffFaultsEveryJointAndTheGroupRestartsAfterTheControllerDoes) {
  Arm arm({"--bus-off", "3.0:0.2"});  // error frame 'bus-off', then 'restarted' 0.2 s later
  Master m;
  ASSERT_NO_FATAL_FAILURE(enable_and_move(m));
  m.run(3s, [&] { return m.drives.status().state == DriveState::Fault; });
  ASSERT_EQ(m.drives.status().state, DriveState::Fault);
  EXPECT_EQ(m.drives.status().fault_code, co::emcy_code::kBusOffRecovered);
  for (int i = 0; i < kDofs; ++i) EXPECT_EQ(m.drives.joint(i).fault_cause(), co::JointFault::BusOff) << i;
  EXPECT_FALSE(m.drives.command_velocity(command()).ok()) << "no setpoint while bus-off";
  m.run(500ms);  // the controller restarts
  EXPECT_GE(m.bus.status().restart_count, 1U);
  expect_recovery(m, 0);
}

// Start-up against a node whose SDO server misbehaves: the group must end in Fault on that
// joint with the SDO's cause and code, and refuse setpoints.
void expect_start_up_fault(const std::vector<std::string>& arm_fault, int joint, co::JointFault cause,
                           std::uint32_t code) {
  Arm arm(arm_fault);
  Master m;
  ASSERT_TRUE(m.open_status.ok());
  EXPECT_FALSE(m.enable(5s));
  ASSERT_EQ(m.drives.status().state, DriveState::Fault) << m.describe(joint);
  EXPECT_EQ(m.drives.status().fault_joint, joint);
  EXPECT_EQ(m.drives.joint(joint).fault_cause(), cause);
  EXPECT_EQ(m.drives.status().fault_code, code);
  EXPECT_FALSE(m.drives.command_velocity(command()).ok());
}

TEST_F(CanopenHil, AnUnansweredSdoAtStartUpIsASdoTimeoutFault) {
  expect_start_up_fault({"--sdo-mute", "2"}, 2, co::JointFault::SdoTimeout, co::sdo_abort::kTimeout);
}

TEST_F(CanopenHil, AnAbortedSdoAtStartUpIsASdoAbortFaultWithTheAbortCode) {
  // The TPDO1 mapping object refused.
  expect_start_up_fault({"--sdo-abort", "4:1A00"}, 4, co::JointFault::SdoAbort, co::sdo_abort::kGeneral);
}

TEST_F(CanopenHil, SilentDriveFaultsAndRecoversWhenItReturns) {
  Arm arm({"--silent", "4@3.0:1.0"});
  Master m;
  ASSERT_NO_FATAL_FAILURE(enable_and_move(m));
  const Nanoseconds t = m.now();
  m.run(3500ms, [&] { return m.drives.status().state == DriveState::Fault; });
  ASSERT_EQ(m.drives.status().state, DriveState::Fault);
  const auto cause = m.drives.joint(4).fault_cause();
  EXPECT_TRUE(cause == co::JointFault::PdoTimeout || cause == co::JointFault::HeartbeatTimeout) << co::to_string(cause);
  std::printf("silent drive detected after %.1f ms\n", static_cast<double>((m.now() - t).count()) * 1e-6);
  m.run(1500ms);  // the node comes back after 1 s of silence
  ASSERT_TRUE(m.enable(5s));
}

TEST_F(CanopenHil, MasterHeartbeatLossStopsTheDrives) {
  Arm arm({});
  Master m;
  ASSERT_NO_FATAL_FAILURE(enable_and_move(m));
  m.run(200ms);
  std::this_thread::sleep_for(1500ms);  // the master hangs: no heartbeat, no SYNC
  // On return it finds the drives faulted by their heartbeat consumers (EMCY 0x8130).
  m.run(500ms, [&] { return m.drives.status().state == DriveState::Fault; });
  ASSERT_EQ(m.drives.status().state, DriveState::Fault);
  EXPECT_EQ(m.drives.status().fault_code, co::emcy_code::kHeartbeat);
  for (int i = 0; i < kDofs; ++i) EXPECT_EQ(m.drives.joint(i).last_emcy().error_code, co::emcy_code::kHeartbeat) << i;
  ASSERT_TRUE(m.enable(5s));
}

// The exchange period one bus sustains, measured over the two emulated SJA1000 controllers of
// the VM (can0: this master, can1: the virtual arm; a txqueue of 10 frames, ENOBUFS when
// full): per period, one second of tracking, and how many SYNCs went out of those due, how
// many reads were stale, how often the txqueue was full and how many frames were lost. The
// emulation has no bit timing (a frame is on the other controller at once), so this measures
// the host path (kernel queue, interrupts, both processes), not the 1 Mbit/s wire, which
// validate() bounds by its worst-case load. Reported, not judged: what one emulated bus
// sustains depends on how busy the host is (no timing assertions).
TEST(CanopenSja1000, ExchangePeriodOneBusSustains) {
  if (!spb::test::has_interface("can0") || !spb::test::has_interface("can1")) {
    GTEST_SKIP() << "no can0/can1: run through scripts/vm/hil-run (QEMU kvaser_pci)";
  }
  std::printf("period  SYNCs sent/due  stale reads  txqueue full  frames lost  faults\n");
  for (const int ms : {1, 2, 4}) {
    Arm arm({}, "can1");
    auto config = hil_config();
    config.exchange_period = std::chrono::milliseconds(ms);
    // The emulated bus has no bit rate: tell the load check 4 Mbit/s, so that it admits the
    // periods it refuses at the real 1 Mbit/s (1 and 2 ms), which is what is measured here.
    config.bitrate = 4'000'000;
    Master m("can0", config);
    ASSERT_TRUE(m.open_status.ok()) << m.bus.error_message();
    if (!m.enable(5s)) {
      std::printf("%4d ms  start-up failed: %s\n", ms, m.describe(0).c_str());
      continue;
    }
    ASSERT_TRUE(m.drives.command_velocity(command()).ok());
    const std::uint32_t syncs0 = m.drives.diagnostics().syncs_sent;
    const Nanoseconds t0 = m.now();
    int stale = 0;
    int cycles = 0;
    m.run(1s, [&] {
      ++cycles;
      stale += m.drives.read().valid ? 0 : 1;
      return m.drives.status().state == DriveState::Fault;
    });
    const double due = static_cast<double>((m.now() - t0).count()) / (ms * 1e6);
    const bool faulted = m.drives.status().state == DriveState::Fault;
    std::printf("%4d ms  %6u/%-6.0f  %5d/%-5d  %12u  %11u  %s\n", ms, m.drives.diagnostics().syncs_sent - syncs0, due,
                stale, cycles, m.bus.counters().tx_would_block, m.bus.status().tx_dropped,
                faulted ? m.describe(m.drives.status().fault_joint).c_str() : "none");
    m.drives.disable();
    m.run(50ms);
    EXPECT_TRUE(m.drives.release().ok());
  }
}

}  // namespace
