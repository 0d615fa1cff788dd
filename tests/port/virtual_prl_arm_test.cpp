// The CANopen master (CanopenDrives) against the virtual PRL+ arm over the in-process bus:
// start-up, motion, and every fault scenario of issue 7 ending in the safe state within a
// stated number of cycles, then recovering where recovery is defined.

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <string>
#include <memory>
#include <random>
#include <vector>

#include "spb/hal/canopen/canopen_drives.hpp"
#include "spb/hal/canopen/emcy.hpp"
#include "spb/hal/canopen/protocol.hpp"
#include "spb/hal/canopen/sdo_client.hpp"
#include "spb/port/sim/in_process_can_bus.hpp"
#include "spb/port/sim/virtual_prl_arm.hpp"
#include "support/alloc_counter.hpp"
#include "support/run_command.hpp"

namespace {

using namespace std::chrono_literals;
using spb::hal::DriveState;
using spb::hal::Nanoseconds;
namespace co = spb::hal::canopen;
using co::JointFault;
using co::JointPhase;
using spb::port::sim::InProcessCanBus;
using spb::port::sim::VirtualPrlArm;

constexpr int kDofs = 7;
constexpr auto kControlPeriod = 1ms;
constexpr auto kExchange = 4ms;  // SYNC period: 7 nodes do not fit 1 ms (see bus load test)
// Safe-state budget: a fault must be visible and every drive stopped within this many exchange
// cycles of its injection (detection takes at most stale_limit = 3 cycles, the quick stop one
// more on the drive's next SYNC, plus one cycle of PDO latency).
constexpr int kSafeStateCycles = 6;
// A drive that went silent cannot hear the quick stop: it stops on its own sync timeout
// (factor 5 of 0x200E) plus the cycle in which it notices, so one more cycle.
constexpr int kSilentSafeStateCycles = 7;
constexpr auto kStartupBudget = 1500ms;

co::CanopenConfig<kDofs> lwa4_config(co::OperationMode mode = co::OperationMode::Velocity) {
  auto c = co::consecutive_nodes<kDofs>(3);
  c.exchange_period = kExchange;
  c.joint.mode = mode;
  return c;
}

struct Rig {
  explicit Rig(co::CanopenConfig<kDofs> config = lwa4_config())
      : net(std::make_unique<InProcessCanBus>()),
        arm(std::make_unique<VirtualPrlArm>(net->endpoint(1), spb::port::sim::VirtualPrlConfig{})),
        drives(std::make_unique<co::CanopenDrives<kDofs>>(net->endpoint(0), config)) {
    arm->power_on(now);
  }

  void step(Nanoseconds duration) {
    const Nanoseconds end = now + duration;
    while (now < end) {
      now += kControlPeriod;
      net->set_now(now);
      last_update = drives->update(now);
      arm->update(now);
    }
  }

  // Steps until `pred` holds or `budget` elapses; returns the time it took (or budget + 1ms).
  template <class Pred>
  Nanoseconds step_until(Pred pred, Nanoseconds budget) {
    const Nanoseconds start = now;
    while (now - start <= budget) {
      if (pred()) return now - start;
      step(kControlPeriod);
    }
    return budget + kControlPeriod;
  }

  bool enable_and_wait() {
    EXPECT_TRUE(drives->enable().ok());
    step_until([&] { return drives->status().state == DriveState::Enabled; }, kStartupBudget);
    return drives->status().state == DriveState::Enabled;
  }

  bool all_drives_stopped() const {
    for (int i = 0; i < arm->nodes(); ++i) {
      const auto& n = arm->node(i);
      if (n.drive_state() == co::Cia402State::OperationEnabled && n.velocity_mdeg_s() != 0.0) return false;
    }
    return true;
  }

  bool safe() const { return drives->status().state == DriveState::Fault && all_drives_stopped(); }

  std::unique_ptr<InProcessCanBus> net;
  std::unique_ptr<VirtualPrlArm> arm;
  std::unique_ptr<co::CanopenDrives<kDofs>> drives;
  Nanoseconds now{0};
  spb::Status last_update{};
};

Eigen::Matrix<double, kDofs, 1> moving_command() {
  Eigen::Matrix<double, kDofs, 1> v;
  v << 0.1, -0.2, 0.05, 0.3, -0.1, 0.2, -0.05;
  return v;
}

TEST(VirtualPrlArm, StartsUpAndTracksCommandedVelocities) {
  Rig rig;
  ASSERT_TRUE(rig.drives->configuration_status().ok());
  EXPECT_EQ(rig.drives->status().state, DriveState::Disabled);
  ASSERT_TRUE(rig.enable_and_wait());
  for (int i = 0; i < kDofs; ++i) {
    EXPECT_EQ(rig.arm->node(i).nmt_state(), co::NmtState::Operational);
    EXPECT_EQ(rig.arm->node(i).drive_state(), co::Cia402State::OperationEnabled);
    EXPECT_EQ(rig.arm->node(i).mode(), 2);
    EXPECT_EQ(rig.arm->node(i).producer_heartbeat_ms(), 20);
    EXPECT_EQ(rig.arm->node(i).consumer_heartbeat(), (1U << 16) | 60U);
    EXPECT_EQ(rig.arm->node(i).sync_timeout_factor(), 5);
  }
  const auto v = moving_command();
  rig.step(8ms);
  const auto start = rig.drives->read();
  ASSERT_TRUE(start.valid);
  ASSERT_TRUE(rig.drives->command_velocity(v).ok());
  rig.step(1000ms);
  const auto end = rig.drives->read();
  ASSERT_TRUE(end.valid);
  for (int i = 0; i < kDofs; ++i) {
    // 1 s at v: one exchange of latency either side, rounding to 1 mdeg/s.
    EXPECT_NEAR(end.position(i) - start.position(i), v(i) * 1.0, std::abs(v(i)) * 0.02 + 1e-4) << "joint " << i;
    EXPECT_NEAR(end.velocity(i), v(i), 1e-4) << "joint " << i;
  }
  EXPECT_EQ(rig.drives->diagnostics().clamped_commands, 0U);
}

TEST(VirtualPrlArm, InterpolatedPositionModeTracksVelocities) {
  Rig rig(lwa4_config(co::OperationMode::InterpolatedPosition));
  ASSERT_TRUE(rig.enable_and_wait());
  for (int i = 0; i < kDofs; ++i) EXPECT_EQ(rig.arm->node(i).mode(), 7);
  const auto v = moving_command();
  rig.step(8ms);
  const auto start = rig.drives->read();
  ASSERT_TRUE(rig.drives->command_velocity(v).ok());
  rig.step(1000ms);
  const auto end = rig.drives->read();
  ASSERT_TRUE(end.valid);
  for (int i = 0; i < kDofs; ++i) {
    EXPECT_NEAR(end.position(i) - start.position(i), v(i), std::abs(v(i)) * 0.02 + 1e-4) << "joint " << i;
  }
}

TEST(VirtualPrlArm, InterpolatedPositionFollowsEachSetpointWithinTheExchange) {
  // 0x60C2 = the exchange period: the drive reaches each set-point as the next one comes. The
  // shipped 8 ms against the 4 ms SYNC would leave every joint 4 ms of motion behind.
  Rig rig(lwa4_config(co::OperationMode::InterpolatedPosition));
  ASSERT_TRUE(rig.enable_and_wait());
  ASSERT_TRUE(rig.drives->command_velocity(moving_command()).ok());
  rig.step(400ms);
  for (int i = 0; i < kDofs; ++i) {
    EXPECT_EQ(rig.arm->node(i).interpolation_period(), Nanoseconds{kExchange});
    EXPECT_EQ(rig.arm->node(i).controlword(), 0x001F) << "ip needs controlword bit 4";
    EXPECT_NE(rig.drives->joint(i).statusword() & co::statusword::kIpModeActive, 0) << i;
    EXPECT_NEAR(rig.arm->node(i).position_mdeg(), rig.drives->joint(i).ip_target(), 1.0) << "joint " << i;
  }
}

TEST(VirtualPrlArm, ALeftOverVlScalingIsRestoredAtStartUp) {
  // Another tool left 0x604C = 1/24000 (ipa's LWA4D setup): uncorrected, every vl command
  // would run 4 times too fast. Start-up writes the shipped 1/6000 back.
  Rig rig;
  spb::port::sim::VirtualPrlConfig left;
  left.left_over = true;
  rig.arm = std::make_unique<VirtualPrlArm>(rig.net->endpoint(1), left);
  rig.arm->power_on(rig.now);
  EXPECT_EQ(rig.arm->node(0).vl_factor_denominator(), 24000);
  ASSERT_TRUE(rig.enable_and_wait());
  ASSERT_TRUE(rig.drives->command_velocity(moving_command()).ok());
  rig.step(40ms);
  for (int i = 0; i < kDofs; ++i) {
    EXPECT_EQ(rig.arm->node(i).vl_factor_numerator(), 1);
    EXPECT_EQ(rig.arm->node(i).vl_factor_denominator(), 6000);
    EXPECT_EQ(rig.arm->node(i).controlword(), 0x007F) << "vl needs controlword bits 4-6";
    EXPECT_NEAR(rig.arm->node(i).velocity_mdeg_s(), moving_command()(i) * co::kMilliDegreesPerRadian<double>, 1.0) << i;
  }
}

TEST(VirtualPrlArm, VelocityBeyondInt16IsClampedAndReported) {
  Rig rig;
  ASSERT_TRUE(rig.enable_and_wait());
  Eigen::Matrix<double, kDofs, 1> v = Eigen::Matrix<double, kDofs, 1>::Zero();
  v(2) = 1.0;    // 57296 mdeg/s > 32767
  v(4) = -1.0;
  ASSERT_TRUE(rig.drives->command_velocity(v).ok());
  EXPECT_EQ(rig.drives->diagnostics().clamped_mask, (1U << 2) | (1U << 4));
  EXPECT_EQ(rig.drives->diagnostics().clamped_commands, 1U);
  rig.step(20ms);
  EXPECT_EQ(rig.arm->node(2).velocity_mdeg_s(), 32767.0);
  EXPECT_EQ(rig.arm->node(4).velocity_mdeg_s(), -32767.0);
}

TEST(VirtualPrlArm, HaltHoldsZeroVelocityWhileEnabled) {
  Rig rig;
  ASSERT_TRUE(rig.enable_and_wait());
  ASSERT_TRUE(rig.drives->command_velocity(moving_command()).ok());
  rig.step(20ms);
  rig.drives->set_halt(true);
  rig.step(20ms);
  EXPECT_EQ(rig.drives->status().state, DriveState::Enabled);
  for (int i = 0; i < kDofs; ++i) EXPECT_EQ(rig.arm->node(i).velocity_mdeg_s(), 0.0);
  rig.drives->set_halt(false);
  rig.step(20ms);
  EXPECT_NE(rig.arm->node(0).velocity_mdeg_s(), 0.0);
}

TEST(VirtualPrlArm, PositionLimitStopsTheJointAndTheMasterFaultsOnTheInternalLimitBit) {
  Rig rig;
  rig.arm->node(0).set_position_mdeg(179'900.0);
  ASSERT_TRUE(rig.enable_and_wait());
  Eigen::Matrix<double, kDofs, 1> v = Eigen::Matrix<double, kDofs, 1>::Zero();
  v(0) = 0.5;
  ASSERT_TRUE(rig.drives->command_velocity(v).ok());
  rig.step(200ms);
  EXPECT_EQ(rig.arm->node(0).position_mdeg(), 180'000.0);
  EXPECT_EQ(rig.drives->status().state, DriveState::Fault);
  EXPECT_EQ(rig.drives->joint(0).fault_cause(), JointFault::InternalLimit);
  EXPECT_TRUE(rig.all_drives_stopped());
}

TEST(VirtualPrlArm, DisableRemovesTorqueAndEnableResumesWithoutReinitialising) {
  Rig rig;
  ASSERT_TRUE(rig.enable_and_wait());
  rig.drives->disable();
  rig.step(20ms);
  EXPECT_EQ(rig.drives->status().state, DriveState::Disabled);
  for (int i = 0; i < kDofs; ++i) EXPECT_EQ(rig.arm->node(i).drive_state(), co::Cia402State::ReadyToSwitchOn);
  const auto steps_before = rig.net->log_size();
  ASSERT_TRUE(rig.enable_and_wait());
  // No SDO traffic on re-enable from Disabled.
  for (std::size_t i = steps_before; i < rig.net->log_size(); ++i) {
    EXPECT_NE(rig.net->logged(i).id & 0x780U, co::kSdoRxBase);
  }
}

// ---- Fault scenarios. Each: inject, expect the safe state within kSafeStateCycles exchange
// cycles, the right cause on the right joint, then recovery where it is defined.

struct Scenario {
  const char* name;
  int joint;
  JointFault cause;
  bool recovers;
};

void expect_safe_within_budget(Rig& rig, int joint, JointFault cause, int cycles = kSafeStateCycles,
                               bool others_fault_too = false) {
  const Nanoseconds budget = kExchange * cycles;
  const Nanoseconds took = rig.step_until([&] { return rig.safe(); }, budget);
  EXPECT_LE(took, budget) << "safe state not reached";
  const auto st = rig.drives->status();
  EXPECT_EQ(st.state, DriveState::Fault);
  EXPECT_EQ(st.fault_joint, joint);
  EXPECT_EQ(rig.drives->joint(joint).fault_cause(), cause) << co::to_string(rig.drives->joint(joint).fault_cause());
  // The others are quick-stopped; commands are refused.
  for (int i = 0; i < kDofs; ++i) {
    if (i != joint) {
      EXPECT_EQ(rig.drives->joint(i).phase(), others_fault_too ? JointPhase::Fault : JointPhase::QuickStop) << i;
    }
  }
  EXPECT_EQ(rig.drives->command_velocity(moving_command()).error(), spb::Error::DriveFault);
  rig.step(40ms);
  EXPECT_TRUE(rig.all_drives_stopped());
}

void expect_recovery(Rig& rig) {
  ASSERT_TRUE(rig.enable_and_wait()) << co::to_string(rig.drives->joint(0).fault_cause());
  // Re-initialised: the first setpoint after recovery is zero, not the one before the fault.
  for (int i = 0; i < kDofs; ++i) EXPECT_EQ(rig.arm->node(i).velocity_mdeg_s(), 0.0);
  ASSERT_TRUE(rig.drives->command_velocity(moving_command()).ok());
  rig.step(40ms);
  EXPECT_EQ(rig.drives->status().state, DriveState::Enabled);
  EXPECT_NE(rig.arm->node(3).velocity_mdeg_s(), 0.0);
}

Rig& moving(Rig& rig) {
  EXPECT_TRUE(rig.enable_and_wait());
  EXPECT_TRUE(rig.drives->command_velocity(moving_command()).ok());
  rig.step(40ms);
  return rig;
}

TEST(VirtualPrlArmFaults, DriveSilent) {
  Rig rig;
  moving(rig);
  rig.arm->node(2).set_silent(true);
  expect_safe_within_budget(rig, 2, JointFault::PdoTimeout, kSilentSafeStateCycles);
  rig.arm->node(2).set_silent(false);
  expect_recovery(rig);
}

TEST(VirtualPrlArmFaults, NodeResetMidRun) {
  Rig rig;
  moving(rig);
  rig.arm->node(5).reset(rig.now);
  expect_safe_within_budget(rig, 5, JointFault::UnexpectedBoot);
  expect_recovery(rig);
}

TEST(VirtualPrlArmFaults, Emcy) {
  Rig rig;
  moving(rig);
  rig.arm->node(1).inject_emcy(0x2310);
  expect_safe_within_budget(rig, 1, JointFault::Emcy);
  EXPECT_EQ(rig.drives->status().fault_code, 0x2310U);
  EXPECT_EQ(rig.drives->joint(1).last_emcy().error_code, 0x2310);
  expect_recovery(rig);
  // The fault reset needed the NMT start after the fault (PRL+ quirk); none was refused.
  EXPECT_EQ(rig.arm->node(1).refused_fault_resets(), 0);
}

// An SDO upload from node `node` through a master endpoint of its own, the drives not stepped.
std::uint32_t sdo_read(Rig& rig, std::uint8_t node, std::uint16_t index, std::uint8_t sub = 0) {
  co::SdoClient sdo;
  auto& master = rig.net->endpoint(2);
  spb::hal::CanFrame old;
  while (master.receive(old).value()) {
  }  // what the bus carried before this read (the drives' own SDO exchanges)
  EXPECT_TRUE(sdo.bind(master, node, 50ms).ok());
  EXPECT_TRUE(sdo.upload(index, sub, rig.now).ok());
  for (int i = 0; i < 20 && sdo.state() == co::SdoClient::State::Busy; ++i) {
    rig.now += 1ms;
    rig.arm->update(rig.now);
    spb::hal::CanFrame f;
    while (master.receive(f).value()) (void)sdo.handle(f, rig.now);
  }
  EXPECT_EQ(sdo.state(), co::SdoClient::State::Done) << std::hex << sdo.abort_code();
  return sdo.value();
}

TEST(VirtualPrlArmFaults, ErrorCodeHoldsTheLastFaultUntilItIsReset) {
  Rig rig;
  EXPECT_EQ(sdo_read(rig, 4, co::object::kErrorCode), 0U);
  moving(rig);
  rig.arm->node(1).inject_emcy(0x2310);
  expect_safe_within_budget(rig, 1, JointFault::Emcy);
  EXPECT_EQ(sdo_read(rig, 4, co::object::kErrorCode), 0x2310U);
  expect_recovery(rig);
  EXPECT_EQ(sdo_read(rig, 4, co::object::kErrorCode), 0U);
  rig.arm->node(2).inject_fault_bit();
  expect_safe_within_budget(rig, 2, JointFault::FaultBit);
  EXPECT_EQ(sdo_read(rig, 5, co::object::kErrorCode), co::emcy_code::kGeneric);
}

TEST(VirtualPrlArmFaults, FaultBitWithoutEmcy) {
  Rig rig;
  moving(rig);
  rig.arm->node(6).inject_fault_bit();
  expect_safe_within_budget(rig, 6, JointFault::FaultBit);
  expect_recovery(rig);
}

TEST(VirtualPrlArmFaults, MissedPdosBelowTheLimitOnlyMarkDataStale) {
  Rig rig;
  moving(rig);
  rig.arm->node(4).drop_tpdos(2);  // stale_limit is 3
  rig.step(kExchange * 1);
  bool saw_stale = false;
  for (int c = 0; c < 4; ++c) {
    saw_stale = saw_stale || !rig.drives->read().valid;
    rig.step(kExchange);
  }
  EXPECT_TRUE(saw_stale);
  EXPECT_EQ(rig.drives->status().state, DriveState::Enabled);
  EXPECT_TRUE(rig.drives->read().valid);
}

TEST(VirtualPrlArmFaults, MissedPdosAtTheLimitFault) {
  Rig rig;
  moving(rig);
  rig.arm->node(4).drop_tpdos(3);
  expect_safe_within_budget(rig, 4, JointFault::PdoTimeout);
  expect_recovery(rig);
}

TEST(VirtualPrlArmFaults, WrongPdoLength) {
  Rig rig;
  moving(rig);
  rig.arm->node(0).set_tpdo3_length(6);
  expect_safe_within_budget(rig, 0, JointFault::PdoLength);
  EXPECT_EQ(rig.drives->status().fault_code, co::emcy_code::kPdoLength);
  rig.arm->node(0).set_tpdo3_length(0);
  expect_recovery(rig);
}

TEST(VirtualPrlArmFaults, BusOffEndsInFaultAndRecoversWhenTheBusReturns) {
  Rig rig;
  moving(rig);
  rig.net->set_bus_off(true);
  rig.step(kExchange);
  EXPECT_EQ(rig.last_update.error(), spb::Error::BusOff);
  const auto st = rig.drives->status();
  EXPECT_EQ(st.state, DriveState::Fault);
  EXPECT_EQ(st.fault_joint, -1);
  EXPECT_EQ(st.fault_code, co::emcy_code::kBusOffRecovered);
  // The drives see no SYNC: they quick-stop on their own after the sync timeout factor (5).
  rig.step(kExchange * 6);
  EXPECT_TRUE(rig.all_drives_stopped());
  for (int i = 0; i < kDofs; ++i) EXPECT_GE(rig.arm->node(i).sync_timeouts(), 1);
  rig.net->set_bus_off(false);
  expect_recovery(rig);
}

TEST(VirtualPrlArmFaults, MasterHeartbeatLossStopsTheDrives) {
  Rig rig;
  moving(rig);
  // The master dies: no more updates, hence no heartbeat and no SYNC. The drives must stop
  // within the consumer time (60 ms) plus one heartbeat check.
  Nanoseconds t = rig.now;
  for (int ms = 0; ms < 80; ++ms) {
    t += 1ms;
    rig.arm->update(t);
  }
  for (int i = 0; i < kDofs; ++i) {
    EXPECT_TRUE(rig.arm->node(i).master_heartbeat_lost()) << i;
    EXPECT_NE(rig.arm->node(i).drive_state(), co::Cia402State::OperationEnabled) << i;
    EXPECT_EQ(rig.arm->node(i).velocity_mdeg_s(), 0.0) << i;
  }
  // When the master comes back it sees the EMCY 0x8130 and faults, then recovers.
  rig.now = t;
  expect_safe_within_budget(rig, 0, JointFault::Emcy, kSafeStateCycles, true);
  EXPECT_EQ(rig.drives->status().fault_code, co::emcy_code::kHeartbeat);
  expect_recovery(rig);
}

// The orderly end of a session, against the master dying above.
TEST(VirtualPrlArm, ReleaseHandsTheDrivesBackWithoutAHeartbeatLoss) {
  Rig rig;
  moving(rig);
  rig.drives->disable();
  rig.step(20ms);
  rig.net->clear_log();
  ASSERT_TRUE(rig.drives->release().ok());
  rig.step(200ms);  // updates go on; the master must send nothing more
  std::vector<std::uint8_t> reset_nodes;
  for (std::size_t i = 0; i < rig.net->log_size(); ++i) {
    if (rig.net->logged_sender(i) != 0) continue;
    const auto nmt = co::parse_nmt(rig.net->logged(i));
    ASSERT_TRUE(nmt.has_value()) << "master frame 0x" << std::hex << rig.net->logged(i).id << " after release";
    EXPECT_EQ(nmt->command, co::NmtCommand::ResetCommunication);
    reset_nodes.push_back(nmt->node);
  }
  EXPECT_EQ(reset_nodes, (std::vector<std::uint8_t>{3, 4, 5, 6, 7, 8, 9}));
  // The master is gone (no updates at all) for longer than the drives' consumer time.
  Nanoseconds t = rig.now;
  for (int ms = 0; ms < 200; ++ms) rig.arm->update(t += 1ms);
  for (int i = 0; i < kDofs; ++i) {
    EXPECT_FALSE(rig.arm->node(i).master_heartbeat_lost()) << i;
    EXPECT_EQ(rig.arm->node(i).consumer_heartbeat(), 0U) << i;
    EXPECT_EQ(rig.arm->node(i).sync_timeout_factor(), 5) << i << ": 0x200E is no communication object";
    EXPECT_EQ(rig.arm->node(i).nmt_state(), co::NmtState::PreOperational) << i;
    EXPECT_EQ(rig.arm->node(i).drive_state(), co::Cia402State::ReadyToSwitchOn) << i;
    EXPECT_EQ(rig.arm->node(i).velocity_mdeg_s(), 0.0) << i;
    EXPECT_EQ(rig.drives->joint(i).phase(), JointPhase::Idle) << i;
  }
  rig.now = t;
  EXPECT_EQ(rig.drives->status().state, DriveState::Disabled);
  EXPECT_EQ(rig.drives->command_velocity(moving_command()).error(), spb::Error::InvalidArgument);
  // enable() starts again from scratch: the drives are configured anew.
  rig.net->clear_log();
  ASSERT_TRUE(rig.enable_and_wait());
  bool configured = false;
  for (std::size_t i = 0; i < rig.net->log_size(); ++i) {
    configured = configured || (rig.net->logged(i).id & 0x780U) == co::kSdoRxBase;
  }
  EXPECT_TRUE(configured) << "no SDO configuration after release";
  ASSERT_TRUE(rig.drives->command_velocity(moving_command()).ok());
  rig.step(40ms);
  EXPECT_NE(rig.arm->node(3).velocity_mdeg_s(), 0.0);
}

TEST(VirtualPrlArm, ReleaseKeepsAFaultReported) {
  Rig rig;
  moving(rig);
  rig.arm->node(2).inject_emcy(0x7310);
  rig.step_until([&] { return rig.safe(); }, kExchange * kSafeStateCycles);
  ASSERT_EQ(rig.drives->status().state, DriveState::Fault);
  ASSERT_TRUE(rig.drives->release().ok());
  rig.step(100ms);
  EXPECT_EQ(rig.drives->status().state, DriveState::Fault);
  EXPECT_EQ(rig.drives->status().fault_joint, 2);
  EXPECT_EQ(rig.drives->joint(2).fault_cause(), JointFault::Emcy);
  EXPECT_EQ(rig.drives->status().fault_code, 0x7310U);
  EXPECT_TRUE(rig.all_drives_stopped());
}

TEST(VirtualPrlArmFaults, HeartbeatTimeoutOfANodeWhileDisabled) {
  Rig rig;
  ASSERT_TRUE(rig.enable_and_wait());
  rig.drives->disable();
  rig.step(20ms);
  rig.arm->node(3).set_silent(true);
  const Nanoseconds took = rig.step_until([&] { return rig.drives->status().state == DriveState::Fault; }, 100ms);
  EXPECT_LE(took, 80ms);  // 60 ms consumer timeout + one heartbeat period
  // Disabled drives do not fault on missing PDOs alone only until the limit: either cause is a
  // defined detection of the dead node.
  const JointFault cause = rig.drives->joint(3).fault_cause();
  EXPECT_TRUE(cause == JointFault::HeartbeatTimeout || cause == JointFault::PdoTimeout) << co::to_string(cause);
}

TEST(VirtualPrlArmFaults, SdoTimeoutAtStartup) {
  Rig rig;
  rig.arm->node(2).set_sdo_mute(true);
  ASSERT_TRUE(rig.drives->enable().ok());
  const Nanoseconds took = rig.step_until([&] { return rig.drives->status().state == DriveState::Fault; }, 500ms);
  EXPECT_LE(took, 160ms);  // the 50 ms SDO timeout, three attempts (two retries)
  EXPECT_GE(took, 150ms);
  EXPECT_EQ(rig.drives->status().fault_joint, 2);
  EXPECT_EQ(rig.drives->joint(2).fault_cause(), JointFault::SdoTimeout);
  EXPECT_EQ(rig.drives->status().fault_code, co::sdo_abort::kTimeout);
  EXPECT_TRUE(rig.all_drives_stopped());
  rig.arm->node(2).set_sdo_mute(false);
  expect_recovery(rig);
}

TEST(VirtualPrlArmFaults, SdoAbortAtStartup) {
  Rig rig;
  rig.arm->node(4).abort_sdo_index(co::object::kSyncTimeoutFactor);
  ASSERT_TRUE(rig.drives->enable().ok());
  rig.step_until([&] { return rig.drives->status().state == DriveState::Fault; }, 500ms);
  EXPECT_EQ(rig.drives->status().fault_joint, 4);
  EXPECT_EQ(rig.drives->joint(4).fault_cause(), JointFault::SdoAbort);
  EXPECT_EQ(rig.drives->status().fault_code, co::sdo_abort::kGeneral);
  rig.arm->node(4).abort_sdo_index(0);
  expect_recovery(rig);
}

TEST(VirtualPrlArmFaults, MissingNodeAtStartupIsABootTimeout) {
  Rig rig;
  rig.arm->node(6).set_silent(true);
  ASSERT_TRUE(rig.drives->enable().ok());
  const Nanoseconds took = rig.step_until([&] { return rig.drives->status().state == DriveState::Fault; }, 1000ms);
  EXPECT_LE(took, 510ms);  // 500 ms boot timeout
  EXPECT_EQ(rig.drives->joint(6).fault_cause(), JointFault::BootTimeout);
}

TEST(VirtualPrlArmFaults, RandomFaultSequencesAlwaysEndSafeAndRecover) {
  std::mt19937 rng(0x5eed'0007U);
  Rig rig;
  moving(rig);
  for (int round = 0; round < 12; ++round) {
    const int joint = static_cast<int>(rng() % kDofs);
    const int kind = static_cast<int>(rng() % 5);
    auto& node = rig.arm->node(joint);
    switch (kind) {
      case 0: node.inject_emcy(static_cast<std::uint16_t>(0x2000 + rng() % 0x1000)); break;
      case 1: node.inject_fault_bit(); break;
      case 2: node.reset(rig.now); break;
      case 3: node.drop_tpdos(3 + static_cast<int>(rng() % 5)); break;
      default: node.set_silent(true); break;
    }
    const Nanoseconds budget = kExchange * (kind == 4 ? kSilentSafeStateCycles : kSafeStateCycles);
    const Nanoseconds took = rig.step_until([&] { return rig.safe(); }, budget);
    ASSERT_LE(took, budget) << "round " << round << " kind " << kind;
    EXPECT_EQ(rig.drives->status().fault_joint, joint);
    node.set_silent(false);
    rig.step(40ms);
    ASSERT_TRUE(rig.enable_and_wait()) << "round " << round;
    ASSERT_TRUE(rig.drives->command_velocity(moving_command()).ok());
    rig.step(static_cast<Nanoseconds>(std::chrono::milliseconds{20 + rng() % 40}));
  }
}

// The virtual drive alone, driven frame by frame as a master would, to check that it is as
// strict as CiA 402 and Schunk's DCF.
struct RawDrive {
  RawDrive(spb::port::sim::VirtualPrlConfig config = {}) : arm(net.endpoint(1), one_node(config)) {
    arm.power_on(now);
    send(co::nmt_frame(co::NmtCommand::Start, kNode));
    step(1ms);
  }
  static spb::port::sim::VirtualPrlConfig one_node(spb::port::sim::VirtualPrlConfig c) {
    c.nodes = 1;
    c.first_node = kNode;
    return c;
  }
  void send(const spb::hal::CanFrame& f) { ASSERT_TRUE(net.endpoint(0).send(f).ok()); }
  void step(Nanoseconds d) {
    const Nanoseconds end = now + d;
    while (now < end) {
      now += 1ms;
      net.set_now(now);
      arm.update(now);
      spb::hal::CanFrame f;
      while (net.endpoint(0).receive(f).value()) {
        if (f.id == co::kSdoTxBase + kNode) sdo_answer = f;
      }
    }
  }
  void write(std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size) {
    spb::hal::CanFrame f = co::make_frame(co::kSdoRxBase + kNode, 8);
    f.data[0] = static_cast<std::uint8_t>(0x23U | ((4U - size) << 2));
    co::put_u16(&f.data[1], index);
    f.data[3] = sub;
    co::put_u32(&f.data[4], value);
    send(f);
    step(1ms);
  }
  // One exchange: the RPDO (controlword, vl target, ip target), then the SYNC, then 4 ms.
  void exchange(std::uint16_t cw, std::int16_t vl, std::int32_t ip) {
    spb::hal::CanFrame f = co::make_frame(co::kRpdo1Base + kNode, 8);
    co::put_u16(&f.data[0], cw);
    co::put_u16(&f.data[2], static_cast<std::uint16_t>(vl));
    co::put_u32(&f.data[4], static_cast<std::uint32_t>(ip));
    send(f);
    send(co::make_frame(co::kSyncCobId, 0));
    step(kExchange);
  }
  void enable(std::int8_t mode) {
    write(co::object::kModesOfOperation, 0, static_cast<std::uint8_t>(mode), 1);
    step(50ms);
    for (const int cw : {0x0006, 0x0007, 0x000F}) exchange(static_cast<std::uint16_t>(cw), 0, 0);
    ASSERT_EQ(node().drive_state(), co::Cia402State::OperationEnabled);
  }
  // RPDO1 remapped for csp by the CiA 301 sequence: controlword and target position 0x607A.
  void map_csp() {
    write(co::object::kRpdo1Communication, 1, co::kPdoInvalid | (co::kRpdo1Base + kNode), 4);
    write(co::object::kRpdo1Mapping, 0, 0, 1);
    write(co::object::kRpdo1Mapping, 1, co::pdo_mapping_entry(co::object::kControlword, 0, 16), 4);
    write(co::object::kRpdo1Mapping, 2, co::pdo_mapping_entry(co::object::kTargetPosition, 0, 32), 4);
    write(co::object::kRpdo1Mapping, 0, 2, 1);
    write(co::object::kRpdo1Communication, 1, co::kRpdo1Base + kNode, 4);
  }
  // One csp exchange: the 6-byte RPDO (controlword, target position), the SYNC, then 4 ms.
  void exchange_csp(std::uint16_t cw, std::int32_t target) {
    spb::hal::CanFrame f = co::make_frame(co::kRpdo1Base + kNode, 6);
    co::put_u16(&f.data[0], cw);
    co::put_u32(&f.data[2], static_cast<std::uint32_t>(target));
    send(f);
    send(co::make_frame(co::kSyncCobId, 0));
    step(kExchange);
  }
  void enable_csp(std::int32_t target) {
    map_csp();
    write(co::object::kIpTimePeriod, 1, 4, 1);
    write(co::object::kModesOfOperation, 0, 8, 1);
    step(50ms);
    for (const int cw : {0x0006, 0x0007, 0x000F}) exchange_csp(static_cast<std::uint16_t>(cw), target);
    ASSERT_EQ(node().drive_state(), co::Cia402State::OperationEnabled);
  }
  // The abort code of the last SDO answer, 0 when it was a confirmation.
  std::uint32_t sdo_abort() const { return sdo_answer.data[0] == 0x80 ? co::get_u32(&sdo_answer.data[4]) : 0U; }
  spb::port::sim::VirtualPrlNode& node() { return arm.node(0); }
  static constexpr std::uint8_t kNode = 3;
  spb::hal::CanFrame sdo_answer{};
  InProcessCanBus net;
  VirtualPrlArm arm;
  Nanoseconds now{0};
};

TEST(VirtualPrlDrive, IpMovesOnlyWithControlwordBit4AndReportsIpModeActive) {
  RawDrive d;
  d.write(co::object::kIpTimePeriod, 1, 4, 1);
  d.enable(7);
  for (int k = 0; k < 10; ++k) d.exchange(0x000F, 0, 200);
  EXPECT_EQ(d.node().position_mdeg(), 0.0) << "enabled without bit 4: set-points are not followed";
  EXPECT_EQ(d.node().statusword() & co::statusword::kIpModeActive, 0);
  d.exchange(0x001F, 0, 200);
  EXPECT_EQ(d.node().position_mdeg(), 200.0);
  EXPECT_NE(d.node().statusword() & co::statusword::kIpModeActive, 0);
}

TEST(VirtualPrlDrive, VlMovesOnlyWithControlwordBits4To6) {
  RawDrive d;
  d.enable(2);
  for (const int cw : {0x000F, 0x001F, 0x003F, 0x005F, 0x006F}) {
    d.exchange(static_cast<std::uint16_t>(cw), 1000, 0);
    EXPECT_EQ(d.node().velocity_mdeg_s(), 0.0) << "controlword 0x" << std::hex << cw << ": ramp input held at zero";
  }
  d.exchange(0x007F, 1000, 0);
  EXPECT_EQ(d.node().velocity_mdeg_s(), 1000.0);
}

TEST(VirtualPrlDrive, IpInterpolatesOverItsOwnPeriodNotTheSyncGap) {
  RawDrive d;  // 0x60C2 as shipped: 8 ms, against a 4 ms SYNC
  EXPECT_EQ(d.node().interpolation_period(), Nanoseconds{8ms});
  d.enable(7);
  d.exchange(0x001F, 0, 200);  // slow enough for the velocity cap of 100 degrees/s
  EXPECT_EQ(d.node().position_mdeg(), 100.0) << "half way after half its period";
  d.exchange(0x001F, 0, 200);
  EXPECT_EQ(d.node().position_mdeg(), 150.0);
  d.write(co::object::kIpTimePeriod, 1, 4, 1);  // the SYNC period
  d.exchange(0x001F, 0, 300);
  EXPECT_EQ(d.node().position_mdeg(), 300.0);
}

TEST(VirtualPrlDrive, ANewModeShowsInTheDisplayOnlyAfterTheConfiguredDelay) {
  spb::port::sim::VirtualPrlConfig c;
  c.mode_delay = 100ms;
  RawDrive d(c);
  d.write(co::object::kModesOfOperation, 0, 7, 1);
  d.step(90ms);
  EXPECT_EQ(d.node().mode(), 2);
  d.step(20ms);
  EXPECT_EQ(d.node().mode(), 7);
}

TEST(VirtualPrlDrive, StartsFromTheDcfDefaultsOrFromWhatAnotherToolLeft) {
  RawDrive shipped;
  EXPECT_EQ(shipped.node().sync_timeout_factor(), 6);
  EXPECT_EQ(shipped.node().interpolation_period(), Nanoseconds{8ms});
  EXPECT_EQ(shipped.node().vl_factor_numerator(), 1);
  EXPECT_EQ(shipped.node().vl_factor_denominator(), 6000);
  spb::port::sim::VirtualPrlConfig c;
  c.left_over = true;
  RawDrive left(c);
  EXPECT_EQ(left.node().vl_factor_denominator(), 24000);
  EXPECT_EQ(left.node().interpolation_period(), Nanoseconds{10ms});
  left.enable(2);
  left.exchange(0x007F, 1000, 0);
  EXPECT_EQ(left.node().velocity_mdeg_s(), 4000.0) << "1/24000 runs the shipped units 4 times faster";
}

TEST(VirtualPrlDrive, SetpointTimeout0x200ECountsInterpolationPeriodsWithoutANewSetpoint) {
  RawDrive d;
  d.write(co::object::kSyncTimeoutFactor, 0, 5, 1);
  d.write(co::object::kIpTimePeriod, 1, 4, 1);
  d.enable(7);
  for (int k = 0; k < 3; ++k) d.exchange(0x001F, 0, 0);
  // SYNC goes on, the set-points stop: quick stop after 5 periods of 4 ms.
  for (int k = 0; k < 4; ++k) {
    d.send(co::make_frame(co::kSyncCobId, 0));
    d.step(kExchange);
  }
  EXPECT_EQ(d.node().drive_state(), co::Cia402State::OperationEnabled);
  d.send(co::make_frame(co::kSyncCobId, 0));
  d.step(kExchange + 1ms);
  EXPECT_EQ(d.node().sync_timeouts(), 1);
  EXPECT_NE(d.node().drive_state(), co::Cia402State::OperationEnabled);
}

spb::port::sim::VirtualPrlConfig csp_drive() {
  spb::port::sim::VirtualPrlConfig c;
  c.csp = true;
  return c;
}

TEST(VirtualPrlDrive, CspIsRefusedUnlessConfiguredAndThenShownIn6502) {
  RawDrive prl;  // a PRL+: 0x6502 = 0x43, no csp
  prl.write(co::object::kModesOfOperation, 0, 8, 1);
  EXPECT_EQ(prl.sdo_abort(), co::sdo_abort::kValueRange);
  prl.write(co::object::kRpdo1Communication, 1, co::kPdoInvalid | (co::kRpdo1Base + RawDrive::kNode), 4);
  prl.write(co::object::kRpdo1Mapping, 0, 0, 1);
  prl.write(co::object::kRpdo1Mapping, 1, co::pdo_mapping_entry(co::object::kTargetPosition, 0, 32), 4);
  EXPECT_EQ(prl.sdo_abort(), co::sdo_abort::kNotMappable);
  prl.step(50ms);
  EXPECT_EQ(prl.node().mode(), 2);
  RawDrive csp(csp_drive());
  csp.write(co::object::kModesOfOperation, 0, 8, 1);
  EXPECT_EQ(csp.sdo_abort(), 0U);
  csp.step(50ms);
  EXPECT_EQ(csp.node().mode(), 8);
  spb::hal::CanFrame read = co::make_frame(co::kSdoRxBase + RawDrive::kNode, 8);
  read.data[0] = 0x40;
  co::put_u16(&read.data[1], co::object::kSupportedDriveModes);
  csp.send(read);
  csp.step(1ms);
  EXPECT_EQ(co::get_u32(&csp.sdo_answer.data[4]), 0xC3U) << "pp, vl, ip and csp (bit 7)";
}

TEST(VirtualPrlDrive, CspFollowsTargetsOnlyInOperationEnabledWithoutModeBits) {
  RawDrive d(csp_drive());
  d.node().set_position_mdeg(1000.0);
  d.map_csp();
  d.write(co::object::kIpTimePeriod, 1, 4, 1);
  d.write(co::object::kModesOfOperation, 0, 8, 1);
  d.step(50ms);
  d.exchange_csp(0x0006, 1300);
  d.exchange_csp(0x0007, 1300);
  EXPECT_EQ(d.node().position_mdeg(), 1000.0) << "switched on, not enabled: the target is ignored";
  EXPECT_EQ(d.node().statusword() & co::statusword::kCspFollowsTarget, 0);
  EXPECT_EQ(d.node().drive_state(), co::Cia402State::SwitchedOn) << "a far target outside Operation Enabled is no fault";
  d.exchange_csp(0x000F, 1000);
  EXPECT_NE(d.node().statusword() & co::statusword::kCspFollowsTarget, 0) << "bit 12: follows the command value";
  for (const std::int32_t target : {1100, 1200, 1300}) {
    d.exchange_csp(0x000F, target);  // 0x0F: no mode bits needed in csp
    EXPECT_NEAR(d.node().position_mdeg(), target, 1e-9) << "reached over one 0x60C2 period";
  }
  d.exchange_csp(0x010F, 1400);  // halt: the target is not followed
  EXPECT_NEAR(d.node().position_mdeg(), 1300.0, 1e-9);
  EXPECT_EQ(d.node().statusword() & co::statusword::kCspFollowsTarget, 0);
  d.exchange_csp(0x000F, 1300);
  EXPECT_EQ(d.node().drive_state(), co::Cia402State::OperationEnabled);
  EXPECT_EQ(d.node().csp_fault(), spb::port::sim::CspFault::None);
}

TEST(VirtualPrlDrive, CspFaultsOnATargetJumpBeyondItsMaximumVelocity) {
  RawDrive d(csp_drive());
  d.enable_csp(0);
  d.exchange_csp(0x000F, 400);  // 100 degrees/s for 4 ms: just within reach
  EXPECT_EQ(d.node().drive_state(), co::Cia402State::OperationEnabled);
  d.exchange_csp(0x000F, 400 + 500);  // 125 degrees/s: out of reach
  EXPECT_EQ(d.node().drive_state(), co::Cia402State::Fault);
  EXPECT_EQ(d.node().csp_fault(), spb::port::sim::CspFault::TargetJump);
  EXPECT_NEAR(d.node().position_mdeg(), 400.0, 1e-9) << "the drive did not jump";
}

TEST(VirtualPrlDrive, CspEnabledWithATargetFarFromThePositionFaults) {
  RawDrive d(csp_drive());
  d.node().set_position_mdeg(-20000.0);
  d.map_csp();
  d.write(co::object::kIpTimePeriod, 1, 4, 1);
  d.write(co::object::kModesOfOperation, 0, 8, 1);
  d.step(50ms);
  for (const int cw : {0x0006, 0x0007, 0x000F}) d.exchange_csp(static_cast<std::uint16_t>(cw), 0);
  EXPECT_EQ(d.node().drive_state(), co::Cia402State::Fault) << "target 0 sent to a drive at -20 degrees";
  EXPECT_EQ(d.node().csp_fault(), spb::port::sim::CspFault::TargetJump);
}

TEST(VirtualPrlDrive, CspFollowingErrorBeyond6065SetsBit13AndFaults) {
  RawDrive d(csp_drive());
  d.write(co::object::kFollowingErrorWindow, 0, 50, 4);
  EXPECT_EQ(d.node().following_error_window(), 50U);
  d.map_csp();
  d.write(co::object::kIpTimePeriod, 1, 8, 1);  // 8 ms against the 4 ms SYNC: the drive lags
  d.write(co::object::kModesOfOperation, 0, 8, 1);
  d.step(50ms);
  for (const int cw : {0x0006, 0x0007, 0x000F}) d.exchange_csp(static_cast<std::uint16_t>(cw), 0);
  ASSERT_EQ(d.node().drive_state(), co::Cia402State::OperationEnabled);
  d.exchange_csp(0x000F, 80);
  EXPECT_NEAR(d.node().position_mdeg(), 40.0, 1e-9);  // half way: error 40 within 50
  EXPECT_EQ(d.node().drive_state(), co::Cia402State::OperationEnabled);
  d.exchange_csp(0x000F, 200);  // error 200 - 120 = 80 > 50
  EXPECT_EQ(d.node().drive_state(), co::Cia402State::Fault);
  EXPECT_EQ(d.node().csp_fault(), spb::port::sim::CspFault::FollowingError);
  EXPECT_NE(d.node().statusword() & co::statusword::kCspFollowingError, 0);
}

TEST(VirtualPrlArm, CspModeTracksVelocitiesAndReachesEachTargetWithinTheExchange) {
  Rig rig(lwa4_config(co::OperationMode::CyclicSyncPosition));
  rig.arm = std::make_unique<VirtualPrlArm>(rig.net->endpoint(1), csp_drive());
  rig.arm->power_on(rig.now);
  ASSERT_TRUE(rig.enable_and_wait());
  const auto v = moving_command();
  rig.step(8ms);
  const auto start = rig.drives->read();
  ASSERT_TRUE(rig.drives->command_velocity(v).ok());
  rig.step(1000ms);
  const auto end = rig.drives->read();
  ASSERT_TRUE(end.valid);
  for (int i = 0; i < kDofs; ++i) {
    EXPECT_EQ(rig.arm->node(i).mode(), 8);
    EXPECT_EQ(rig.arm->node(i).controlword(), 0x000F) << "no mode bits in csp";
    EXPECT_EQ(rig.arm->node(i).interpolation_period(), Nanoseconds{kExchange});
    EXPECT_NE(rig.drives->joint(i).statusword() & co::statusword::kCspFollowsTarget, 0) << i;
    EXPECT_NEAR(rig.arm->node(i).position_mdeg(), rig.drives->joint(i).ip_target(), 1.0) << "joint " << i;
    EXPECT_EQ(rig.arm->node(i).target_position(), rig.drives->joint(i).ip_target()) << "joint " << i;
    EXPECT_NEAR(end.position(i) - start.position(i), v(i), std::abs(v(i)) * 0.02 + 1e-4) << "joint " << i;
    EXPECT_EQ(rig.arm->node(i).csp_fault(), spb::port::sim::CspFault::None);
  }
}

// PDO mappings from a configuration (here: position in TPDO1 beside the statusword, velocity
// alone in TPDO3, csp's RPDO) are written, read back and used by the exchange.
TEST(VirtualPrlArm, ConfiguredPdoMappingsAreWrittenAndUsedByTheExchange) {
  auto config = lwa4_config(co::OperationMode::CyclicSyncPosition);
  config.joint.tpdo1.count = 3;
  config.joint.tpdo1.entries = {co::pdo_mapping_entry(co::object::kStatusword, 0, 16),
                                co::pdo_mapping_entry(co::object::kModesOfOperationDisplay, 0, 8),
                                co::pdo_mapping_entry(co::object::kPositionActual, 0, 32)};
  config.joint.tpdo3.count = 1;
  config.joint.tpdo3.entries = {co::pdo_mapping_entry(co::object::kVelocityActual, 0, 32)};
  Rig rig(config);
  ASSERT_TRUE(rig.drives->configuration_status().ok());
  rig.arm = std::make_unique<VirtualPrlArm>(rig.net->endpoint(1), csp_drive());
  rig.arm->power_on(rig.now);
  for (int i = 0; i < kDofs; ++i) rig.arm->node(i).set_position_mdeg(1000.0 * (i + 1));
  ASSERT_TRUE(rig.enable_and_wait());
  const auto v = moving_command();
  ASSERT_TRUE(rig.drives->command_velocity(v).ok());
  rig.step(500ms);
  const auto m = rig.drives->read();
  ASSERT_TRUE(m.valid);
  for (int i = 0; i < kDofs; ++i) {
    // Measured one SYNC before the drive's present position; targets are whole mdeg per 4 ms
    // (velocity steps of 250 mdeg/s = 0.0044 rad/s).
    const double one_exchange = std::abs(v(i)) * co::kMilliDegreesPerRadian<double> * 0.004;
    EXPECT_NEAR(rig.drives->joint(i).position_mdeg(), rig.arm->node(i).position_mdeg(), one_exchange + 1.0) << i;
    EXPECT_GT(std::abs(rig.drives->joint(i).position_mdeg() - 1000.0 * (i + 1)), 100.0) << i << " moved";
    EXPECT_NEAR(m.velocity(i), v(i), 0.005) << i;
  }
  co::JointConfig bad = config.joint;
  bad.rpdo1.count = 2;
  bad.rpdo1.entries = {co::pdo_mapping_entry(co::object::kControlword, 0, 16),
                       co::pdo_mapping_entry(co::object::kIpDataRecord, 1, 32)};  // ip's target in csp
  co::CanopenJoint j;
  EXPECT_EQ(j.bind(rig.net->endpoint(0), bad).error(), spb::Error::InvalidArgument);
}

TEST(VirtualPrlArm, CspAgainstAPrlPlusFailsTheStartUpOnSupportedModes) {
  Rig rig(lwa4_config(co::OperationMode::CyclicSyncPosition));  // the arm as shipped: no csp
  EXPECT_TRUE(rig.drives->enable().ok());
  rig.step(kStartupBudget);
  ASSERT_EQ(rig.drives->status().state, DriveState::Fault);
  EXPECT_EQ(rig.drives->joint(0).fault_cause(), JointFault::ConfigMismatch);
  EXPECT_EQ(rig.drives->joint(0).fault_code(), 0x6502'00U);
  for (int i = 0; i < kDofs; ++i) EXPECT_EQ(rig.arm->node(i).mode(), 2);
}

TEST(VirtualPrlArm, ACspCommandBeyondTheDrivesReachFaultsTheDriveNotTheArm) {
  Rig rig(lwa4_config(co::OperationMode::CyclicSyncPosition));
  rig.arm = std::make_unique<VirtualPrlArm>(rig.net->endpoint(1), csp_drive());
  rig.arm->power_on(rig.now);
  ASSERT_TRUE(rig.enable_and_wait());
  Eigen::Matrix<double, kDofs, 1> v = Eigen::Matrix<double, kDofs, 1>::Zero();
  v(3) = 3.0;  // 172 degrees/s, beyond the drive's 100
  ASSERT_TRUE(rig.drives->command_velocity(v).ok());
  rig.step(40ms);
  EXPECT_EQ(rig.arm->node(3).csp_fault(), spb::port::sim::CspFault::TargetJump);
  ASSERT_EQ(rig.drives->status().state, DriveState::Fault);
  EXPECT_EQ(rig.drives->joint(3).fault_code(), co::emcy_code::kVelocityController);
  EXPECT_LT(std::abs(rig.arm->node(3).position_mdeg()), 1.0) << "it faulted instead of jumping";
}

// A whole session (start-up, motion, disable, hand-back) recorded from a third endpoint in
// `candump -L` form; `rewrite` may alter the frames before they are written, `setup` the rig.
std::string record_session(co::OperationMode mode, const std::string& name,
                           const std::function<void(spb::hal::CanFrame&)>& rewrite,
                           const std::function<void(Rig&)>& setup = [](Rig&) {}) {
  Rig rig(lwa4_config(mode));
  if (mode == co::OperationMode::CyclicSyncPosition) {
    rig.arm = std::make_unique<VirtualPrlArm>(rig.net->endpoint(1), csp_drive());
    rig.arm->power_on(rig.now);
  }
  setup(rig);
  spb::hal::CanBus& recorder = rig.net->endpoint(2);
  const std::string path = testing::TempDir() + name;
  std::FILE* out = std::fopen(path.c_str(), "w");
  EXPECT_NE(out, nullptr);
  if (out == nullptr) return path;
  auto run = [&](Nanoseconds d) {
    const Nanoseconds end = rig.now + d;
    while (rig.now < end) {
      rig.step(kControlPeriod);
      spb::hal::CanFrame f;
      while (recorder.receive(f).value()) {
        rewrite(f);
        std::fprintf(out, "(%.6f) vcan0 %03X#", static_cast<double>(rig.now.count()) * 1e-9, static_cast<unsigned>(f.id));
        for (std::uint8_t i = 0; i < f.len; ++i) std::fprintf(out, "%02X", f.data[i]);
        std::fputc('\n', out);
      }
    }
  };
  EXPECT_TRUE(rig.drives->enable().ok());
  run(kStartupBudget);
  EXPECT_EQ(rig.drives->status().state, DriveState::Enabled);
  EXPECT_TRUE(rig.drives->command_velocity(moving_command() * 0.5).ok());
  run(600ms);
  rig.drives->disable();
  run(20ms);
  EXPECT_TRUE(rig.drives->release().ok());
  run(400ms);
  std::fclose(out);
  return path;
}

int independent_check(const std::string& log) {
  return spb::test::run_candump_check(log, "--nodes 3-9 --sync-period-ms 4 --released").exit_status;
}

TEST(VirtualPrlArm, TheBusLogOfASessionPassesTheIndependentCheckerInBothModes) {
  const auto keep = [](spb::hal::CanFrame&) {};
  EXPECT_EQ(independent_check(record_session(co::OperationMode::InterpolatedPosition, "/ip.log", keep)), 0);
  EXPECT_EQ(independent_check(record_session(co::OperationMode::Velocity, "/vl.log", keep)), 0);
  EXPECT_EQ(independent_check(record_session(co::OperationMode::CyclicSyncPosition, "/csp.log", keep)), 0);
}

TEST(VirtualPrlArm, TheIndependentCheckerRefusesAnEnabledDriveWithoutItsModesBits) {
  // What spb sent before: 0x000F in Operation Enabled, in either mode.
  const auto bare = [](spb::hal::CanFrame& f) {
    if ((f.id & 0x780U) == co::kRpdo1Base && (co::get_u16(&f.data[0]) & 0xFF8FU) == 0x000FU) co::put_u16(&f.data[0], 0x000F);
  };
  EXPECT_NE(independent_check(record_session(co::OperationMode::InterpolatedPosition, "/ip-bare.log", bare)), 0);
  EXPECT_NE(independent_check(record_session(co::OperationMode::Velocity, "/vl-bare.log", bare)), 0);
}

// The checker's SYNC gap limit is the set-point timeout the master gave the drives (0x200E
// periods of 0x60C2): the recorded session with its SYNC held back once in the middle, to just
// under that timeout and to just over it.
TEST(VirtualPrlArm, TheIndependentCheckerRefusesASyncGapAsLongAsTheDrivesSetpointTimeout) {
  const auto keep = [](spb::hal::CanFrame&) {};
  const std::string log = record_session(co::OperationMode::InterpolatedPosition, "/ip-gap.log", keep);
  const std::vector<std::string> rows = spb::test::lines(spb::test::read_file(log));
  std::vector<std::size_t> syncs;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (rows[i].size() > 5 && rows[i].compare(rows[i].size() - 5, 5, " 080#") == 0) syncs.push_back(i);
  }
  ASSERT_GT(syncs.size(), 100U);
  const co::CanopenConfig<kDofs> config = lwa4_config(co::OperationMode::InterpolatedPosition);
  const double period_s = std::chrono::duration<double>(kExchange).count();
  const double timeout_s = config.joint.sync_timeout_factor * period_s;
  // Every frame from the middle SYNC on is shifted later by `delay`: one SYNC gap of the
  // exchange period plus `delay`.
  const auto with_gap = [&](double delay, const std::string& name) {
    const std::string path = testing::TempDir() + name;
    std::FILE* out = std::fopen(path.c_str(), "w");
    EXPECT_NE(out, nullptr);
    if (out == nullptr) return path;
    for (std::size_t i = 0; i < rows.size(); ++i) {
      double t = std::strtod(rows[i].c_str() + 1, nullptr);
      if (i >= syncs[syncs.size() / 2]) t += delay;
      std::fprintf(out, "(%.6f)%s\n", t, rows[i].substr(rows[i].find(')') + 1).c_str());
    }
    std::fclose(out);
    return path;
  };
  EXPECT_EQ(independent_check(with_gap(timeout_s - 2 * period_s, "/ip-gap-short.log")), 0);
  EXPECT_NE(independent_check(with_gap(timeout_s, "/ip-gap-long.log")), 0);
}

// A drive that answers one SDO after the master's timeout, as a stalled server does: the
// master aborts (0x05040000) and retries, the late answer reaches a later transfer and is
// ignored, and the start-up completes (record_session checks it). The log passes the checker,
// for which the client's abort ends a transfer (CiA 301) and only answered writes count.
TEST(VirtualPrlArm, AnSdoAnsweredAfterTheMastersTimeoutIsRetriedAndTheSessionCompletes) {
  const auto keep = [](spb::hal::CanFrame&) {};
  const std::string log = record_session(co::OperationMode::InterpolatedPosition, "/ip-late.log", keep, [](Rig& rig) {
    // In the middle of RPDO1's mapping, whose writes follow each other at once: the late
    // answer comes while the master waits for another sub-index. The SDO timeout is 50 ms.
    rig.arm->node(2).delay_sdo_answer(0x1600, 80ms);
  });
  EXPECT_EQ(independent_check(log), 0);  // the checker's report is printed above
  int aborts = 0;
  int writes = 0;
  for (const std::string& line : spb::test::lines(spb::test::read_file(log))) {
    aborts += line.find(" 605#80") != std::string::npos ? 1 : 0;
    writes += line.find(" 605#2F00160000000000") != std::string::npos ? 1 : 0;
  }
  EXPECT_EQ(aborts, 1) << "the master's one abort on node 5: 0x1600:0 timed out";
  EXPECT_EQ(writes, 2) << "0x1600:0 = 0 (mapping disabled) and its retry";
}

TEST(VirtualPrlArm, SdoClientReadsTheDeviceNameSegmented) {
  Rig rig;
  rig.step(2ms);
  co::SdoClient sdo;
  auto& master = rig.net->endpoint(2);
  ASSERT_TRUE(sdo.bind(master, 3, 50ms).ok());
  ASSERT_TRUE(sdo.upload(co::object::kDeviceName, 0, rig.now).ok());
  for (int i = 0; i < 20 && sdo.state() == co::SdoClient::State::Busy; ++i) {
    rig.now += 1ms;
    rig.arm->update(rig.now);
    spb::hal::CanFrame f;
    while (master.receive(f).value()) (void)sdo.handle(f, rig.now);
  }
  ASSERT_EQ(sdo.state(), co::SdoClient::State::Done);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(sdo.data()), sdo.size()), "Schunk PRL+ virtual drive");
}

TEST(VirtualPrlArm, CyclicExchangeDoesNotAllocate) {
  Rig rig;
  ASSERT_TRUE(rig.enable_and_wait());
  ASSERT_TRUE(rig.drives->command_velocity(moving_command()).ok());
  const spb::test::AllocationCounter counter;
  for (int i = 0; i < 2000; ++i) {
    rig.now += kControlPeriod;
    rig.net->set_now(rig.now);
    (void)rig.drives->update(rig.now);
    const auto m = rig.drives->read();
    if (m.valid) (void)rig.drives->command_velocity(moving_command() * 0.5);
    rig.arm->update(rig.now);
  }
  EXPECT_EQ(counter.count(), 0U);
  EXPECT_EQ(rig.drives->status().state, DriveState::Enabled);
}

TEST(VirtualPrlArm, FloatScalarDrivesWork) {
  auto net = std::make_unique<InProcessCanBus>();
  auto arm = std::make_unique<VirtualPrlArm>(net->endpoint(1), spb::port::sim::VirtualPrlConfig{});
  auto drives = std::make_unique<co::CanopenDrives<kDofs, float>>(net->endpoint(0), lwa4_config());
  Nanoseconds now{0};
  arm->power_on(now);
  ASSERT_TRUE(drives->enable().ok());
  for (int i = 0; i < 1500 && drives->status().state != DriveState::Enabled; ++i) {
    now += kControlPeriod;
    (void)drives->update(now);
    arm->update(now);
  }
  ASSERT_EQ(drives->status().state, DriveState::Enabled);
  Eigen::Matrix<float, kDofs, 1> v = Eigen::Matrix<float, kDofs, 1>::Constant(0.25F);
  ASSERT_TRUE(drives->command_velocity(v).ok());
  v(3) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(drives->command_velocity(v), spb::Status(spb::Error::NonFinite, 3));
  for (int i = 0; i < 100; ++i) {
    now += kControlPeriod;
    (void)drives->update(now);
    arm->update(now);
  }
  EXPECT_NEAR(drives->read().velocity(0), 0.25F, 1e-4F);
}

TEST(VirtualPrlArm, OverloadedConfigurationIsRefusedEverywhere) {
  auto c = lwa4_config();
  c.exchange_period = 1ms;  // 7 nodes at 1 kHz: ~190 % worst-case load
  Rig rig(c);
  EXPECT_EQ(rig.drives->configuration_status().error(), spb::Error::CapacityExceeded);
  EXPECT_EQ(rig.drives->enable().error(), spb::Error::CapacityExceeded);
  EXPECT_EQ(rig.drives->update(rig.now).error(), spb::Error::CapacityExceeded);
  EXPECT_EQ(rig.drives->command_velocity(moving_command()).error(), spb::Error::CapacityExceeded);
  EXPECT_FALSE(rig.drives->read().valid);
  rig.step(10ms);
  EXPECT_EQ(rig.net->log_size(), 7U);  // only the drives' boot-up messages: the master sent nothing
}

}  // namespace
