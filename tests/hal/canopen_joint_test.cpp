// One CANopen joint against a scripted node: the exact start-up frame sequence (NMT reset,
// boot-up, SDO configuration with the CiA 301 PDO mapping order and read-back, NMT start),
// the controlword walk to Operation Enabled, the fault-reset quirk, and fault detection.

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <tuple>
#include <vector>

#include "fakes/scripted_can_bus.hpp"
#include "spb/hal/canopen/canopen_joint.hpp"
#include "spb/hal/canopen/nmt.hpp"
#include "spb/hal/canopen/protocol.hpp"

namespace {

using namespace std::chrono_literals;
using spb::hal::CanFrame;
using spb::hal::Nanoseconds;
namespace co = spb::hal::canopen;
using co::JointFault;
using co::JointPhase;
using spb::test::frame_of;
using spb::test::payload;
using spb::test::ScriptedCanBus;
using Bytes = std::vector<std::uint8_t>;

constexpr std::uint8_t kId = 3;

// A scripted node: boots on NMT reset, answers SDOs from a table (writes are stored and read
// back), and records everything. Independent of the library's virtual arm.
struct ScriptedNode {
  std::map<std::pair<std::uint16_t, std::uint8_t>, std::uint32_t> objects{
      {{0x1000, 0}, 0x0002'0192U}, {{0x6502, 0}, 0x43U}};
  bool booting_replies = true;
  std::pair<std::uint16_t, std::uint8_t> corrupt{0, 0};  // object whose read-back is wrong

  void respond(const CanFrame& f, ScriptedCanBus& bus) {
    if (f.id == 0x000 && f.data[0] == 0x82 && f.data[1] == kId && booting_replies) {
      bus.push(frame_of(0x703, {0x00}));
      return;
    }
    if (f.id != 0x600U + kId) return;
    const std::uint8_t cs = f.data[0];
    const std::uint16_t index = co::get_u16(&f.data[1]);
    const std::uint8_t sub = f.data[3];
    CanFrame r = frame_of(0x580U + kId, {0, f.data[1], f.data[2], sub, 0, 0, 0, 0});
    if ((cs & 0xE0) == 0x20) {
      const std::uint32_t size = 4U - ((cs >> 2) & 3U);
      std::uint32_t v = co::get_u32(&f.data[4]);
      if (size < 4) v &= (1U << (8 * size)) - 1U;
      objects[{index, sub}] = v;
      if (index == 0x6060) objects[{0x6061, 0}] = v;
      r.data[0] = 0x60;
    } else if ((cs & 0xE0) == 0x40) {
      std::uint32_t v = objects.count({index, sub}) ? objects[{index, sub}] : 0;
      if (std::make_pair(index, sub) == corrupt) v ^= 1U;
      r.data[0] = 0x43;
      co::put_u32(&r.data[4], v);
    }
    bus.push(r);
  }
};

struct JointRig : ::testing::Test {
  void SetUp() override {
    bus.responder = [this](const CanFrame& f, ScriptedCanBus& b) { node.respond(f, b); };
    config.node_id = kId;
    ASSERT_TRUE(joint.bind(bus, config).ok());
  }
  void deliver() {
    while (!bus.inbox.empty()) {
      const CanFrame f = bus.inbox.front();
      bus.inbox.pop_front();
      joint.handle(f, now);
    }
  }
  void tick(Nanoseconds dt = 1ms) {
    now += dt;
    deliver();
    joint.update(now);
    deliver();
  }
  // One exchange cycle in which the drive answers the SYNC with `statusword` and mode 2.
  std::uint16_t cycle(std::uint16_t statusword, std::int8_t mode = 2, std::int32_t position = 1000) {
    EXPECT_TRUE(joint.exchange(0.004).ok());
    const std::uint16_t cw = co::get_u16(&bus.sent.back().data[0]);
    joint.sync_sent();
    bus.push(frame_of(0x183, {static_cast<std::uint8_t>(statusword & 0xFF), static_cast<std::uint8_t>(statusword >> 8),
                              static_cast<std::uint8_t>(mode)}));
    CanFrame t3 = frame_of(0x383, {0, 0, 0, 0, 0, 0, 0, 0});
    co::put_u32(&t3.data[0], static_cast<std::uint32_t>(position));
    bus.push(t3);
    tick(4ms);
    return cw;
  }
  void start() {
    ASSERT_TRUE(joint.initialise(now).ok());
    for (int i = 0; i < 10; ++i) tick();
    ASSERT_EQ(joint.phase(), JointPhase::Starting);
  }
  void enable() {
    start();
    cycle(0x0040);
    cycle(0x0021);
    cycle(0x0033);
    cycle(0x0237);
    cycle(0x0237);
    ASSERT_EQ(joint.phase(), JointPhase::Enabled);
  }

  ScriptedCanBus bus;
  ScriptedNode node;
  co::JointConfig config;
  co::CanopenJoint joint;
  Nanoseconds now{0};
};

using Request = std::tuple<std::uint8_t, std::uint16_t, std::uint8_t, std::uint32_t>;  // cs, index, sub, value

std::vector<Request> sdo_requests(const std::vector<CanFrame>& frames) {
  std::vector<Request> out;
  for (const CanFrame& f : frames) {
    if (f.id != 0x600U + kId) continue;
    const std::uint32_t v = (f.data[0] & 0xE0) == 0x20 ? co::get_u32(&f.data[4]) : 0;
    out.emplace_back(f.data[0], co::get_u16(&f.data[1]), f.data[3], v);
  }
  return out;
}

TEST_F(JointRig, StartUpSequenceIsExact) {
  start();
  ASSERT_GE(bus.sent.size(), 2U);
  EXPECT_EQ(bus.sent.front().id, 0x000U);
  EXPECT_EQ(payload(bus.sent.front()), (Bytes{0x82, kId}));  // NMT reset communication
  const std::vector<Request> expected = {
      {0x40, 0x1000, 0, 0}, {0x40, 0x6502, 0, 0},
      // Identity, software limits and Schunk's extended status: read and kept.
      {0x40, 0x1018, 1, 0}, {0x40, 0x1018, 2, 0}, {0x40, 0x1018, 3, 0}, {0x40, 0x607D, 1, 0},
      {0x40, 0x607D, 2, 0}, {0x40, 0x2050, 0, 0},
      {0x2B, 0x1017, 0, 20}, {0x23, 0x1016, 1, 0x0001'003CU},
      // Objects above 0x1FFF survive NMT reset communication: written and read back.
      {0x2F, 0x200E, 0, 5}, {0x40, 0x200E, 0, 0}, {0x2F, 0x60C2, 1, 4}, {0x40, 0x60C2, 1, 0},
      {0x2F, 0x60C2, 2, 0xFD}, {0x40, 0x60C2, 2, 0}, {0x23, 0x604C, 1, 1}, {0x40, 0x604C, 1, 0},
      {0x23, 0x604C, 2, 6000}, {0x40, 0x604C, 2, 0},
      // RPDO1: disable, count 0, entries, count, transmission type, enable, read back.
      {0x23, 0x1400, 1, 0x8000'0203U}, {0x2F, 0x1600, 0, 0}, {0x23, 0x1600, 1, 0x6040'0010U},
      {0x23, 0x1600, 2, 0x6042'0010U}, {0x23, 0x1600, 3, 0x60C1'0120U}, {0x2F, 0x1600, 0, 3},
      {0x2F, 0x1400, 2, 1}, {0x23, 0x1400, 1, 0x203}, {0x40, 0x1600, 0, 0}, {0x40, 0x1600, 1, 0},
      {0x40, 0x1600, 2, 0}, {0x40, 0x1600, 3, 0}, {0x40, 0x1400, 1, 0},
      // TPDO1: statusword + mode display.
      {0x23, 0x1800, 1, 0x8000'0183U}, {0x2F, 0x1A00, 0, 0}, {0x23, 0x1A00, 1, 0x6041'0010U},
      {0x23, 0x1A00, 2, 0x6061'0008U}, {0x2F, 0x1A00, 0, 2}, {0x2F, 0x1800, 2, 1}, {0x23, 0x1800, 1, 0x183},
      {0x40, 0x1A00, 0, 0}, {0x40, 0x1A00, 1, 0}, {0x40, 0x1A00, 2, 0}, {0x40, 0x1800, 1, 0},
      // TPDO3: position + velocity actual.
      {0x23, 0x1802, 1, 0x8000'0383U}, {0x2F, 0x1A02, 0, 0}, {0x23, 0x1A02, 1, 0x6064'0020U},
      {0x23, 0x1A02, 2, 0x606C'0020U}, {0x2F, 0x1A02, 0, 2}, {0x2F, 0x1802, 2, 1}, {0x23, 0x1802, 1, 0x383},
      {0x40, 0x1A02, 0, 0}, {0x40, 0x1A02, 1, 0}, {0x40, 0x1A02, 2, 0}, {0x40, 0x1802, 1, 0},
      // Mode vl, confirmed by 0x6061, then Shutdown before NMT start (PRL+ quirk).
      {0x2F, 0x6060, 0, 2}, {0x40, 0x6061, 0, 0}, {0x2B, 0x6040, 0, 6},
  };
  EXPECT_EQ(sdo_requests(bus.sent), expected);
  EXPECT_EQ(bus.sent.back().id, 0x000U);
  EXPECT_EQ(payload(bus.sent.back()), (Bytes{0x01, kId}));  // NMT start
}

TEST_F(JointRig, ControlwordWalkToOperationEnabled) {
  start();
  // The first exchange: the drive has not reported its position yet, so no RPDO goes out (a
  // set-point the master does not know is never sent; shutdown was already written by SDO).
  const auto rpdos = [&] {
    return std::count_if(bus.sent.begin(), bus.sent.end(), [](const CanFrame& f) { return f.id == 0x203U; });
  };
  const auto before = rpdos();
  cycle(0x0040);
  EXPECT_EQ(rpdos(), before);
  EXPECT_EQ(cycle(0x0021), 0x0006);  // switch on disabled -> shutdown
  EXPECT_EQ(cycle(0x0033), 0x0007);  // ready -> switch on
  EXPECT_EQ(cycle(0x0237), 0x000F);  // switched on -> enable operation
  EXPECT_EQ(joint.phase(), JointPhase::Starting);
  EXPECT_EQ(cycle(0x0237), 0x007F);  // enabled, with the vl ramp bits 4-6: setpoints from here
  EXPECT_EQ(joint.phase(), JointPhase::Enabled);
  const CanFrame rpdo = bus.sent.back();
  EXPECT_EQ(rpdo.id, 0x203U);
  EXPECT_EQ(rpdo.len, 8);
}

TEST_F(JointRig, IpModeIsSwitchedOnWithBit4AndSetpointsWaitForIpModeActive) {
  config.mode = co::OperationMode::InterpolatedPosition;
  ASSERT_TRUE(joint.bind(bus, config).ok());
  start();
  cycle(0x0240, 7);
  cycle(0x0221, 7);
  EXPECT_EQ(cycle(0x0233, 7), 0x0007);
  EXPECT_EQ(cycle(0x0237, 7), 0x000F);
  EXPECT_EQ(cycle(0x0237, 7), 0x001F);  // Operation Enabled: enable ip mode (bit 4)
  EXPECT_EQ(joint.phase(), JointPhase::Starting) << "no setpoints before statusword bit 12";
  EXPECT_EQ(cycle(0x1237, 7), 0x001F);  // bit 12 "ip mode active"
  EXPECT_EQ(cycle(0x1237, 7), 0x001F);
  EXPECT_EQ(joint.phase(), JointPhase::Enabled);
  cycle(0x0237, 7);  // the drive stopped interpolating while enabled
  cycle(0x0237, 7);
  EXPECT_EQ(joint.fault_cause(), JointFault::StateLost);
}

// Cyclic synchronous position (CiA 402 mode 8): supported-modes bit 7 checked, 0x6065 written
// and read back, RPDO1 = controlword + target position 0x607A, mode 8 confirmed by 0x6061.
TEST_F(JointRig, CspStartUpChecksBit7AndMapsTheTargetPosition) {
  node.objects[{0x6502, 0}] = 0xC3U;  // pp, vl, ip and csp
  config.mode = co::OperationMode::CyclicSyncPosition;
  config.following_error_window_mdeg = 5000;
  ASSERT_TRUE(joint.bind(bus, config).ok());
  start();
  const std::vector<Request> r = sdo_requests(bus.sent);
  const auto has = [&](const Request& q) { return std::find(r.begin(), r.end(), q) != r.end(); };
  const auto at = [&](const Request& q) { return std::find(r.begin(), r.end(), q) - r.begin(); };
  EXPECT_TRUE(has({0x40, 0x6502, 0, 0}));
  EXPECT_TRUE(has({0x23, 0x6065, 0, 5000}));
  EXPECT_TRUE(has({0x40, 0x6065, 0, 0}));
  EXPECT_TRUE(has({0x2F, 0x60C2, 1, 4}));
  EXPECT_TRUE(has({0x2F, 0x60C2, 2, 0xFD}));
  EXPECT_FALSE(has({0x23, 0x604C, 2, 6000})) << "no vl scaling in csp";
  EXPECT_FALSE(has({0x2B, 0x60C0, 0, 0})) << "no ip sub-mode in csp";
  // RPDO1 in the CiA 301 order: disable, count 0, two entries, count 2, type, enable.
  const std::vector<Request> rpdo = {{0x23, 0x1400, 1, 0x8000'0203U}, {0x2F, 0x1600, 0, 0},
                                     {0x23, 0x1600, 1, 0x6040'0010U}, {0x23, 0x1600, 2, 0x607A'0020U},
                                     {0x2F, 0x1600, 0, 2},            {0x2F, 0x1400, 2, 1},
                                     {0x23, 0x1400, 1, 0x203}};
  const auto first = at(rpdo.front());
  ASSERT_LT(static_cast<std::size_t>(first) + rpdo.size(), r.size());
  EXPECT_EQ(std::vector<Request>(r.begin() + first, r.begin() + first + static_cast<std::ptrdiff_t>(rpdo.size())), rpdo);
  EXPECT_FALSE(has({0x23, 0x1600, 3, 0x60C1'0120U}));
  EXPECT_TRUE(has({0x2F, 0x6060, 0, 8}));
  EXPECT_LT(at({0x2F, 0x6060, 0, 8}), at({0x40, 0x6061, 0, 0}));
  EXPECT_EQ(payload(bus.sent.back()), (Bytes{0x01, kId}));  // NMT start
}

TEST_F(JointRig, CspIsRefusedByADriveWithoutSupportedModesBit7) {
  config.mode = co::OperationMode::CyclicSyncPosition;  // the node reports 0x43, as a PRL+
  ASSERT_TRUE(joint.bind(bus, config).ok());
  ASSERT_TRUE(joint.initialise(now).ok());
  for (int i = 0; i < 10; ++i) tick();
  EXPECT_EQ(joint.phase(), JointPhase::Fault);
  EXPECT_EQ(joint.fault_cause(), JointFault::ConfigMismatch);
  EXPECT_EQ(joint.fault_code(), 0x6502'00U);
  EXPECT_EQ(std::count_if(bus.sent.begin(), bus.sent.end(), [](const CanFrame& f) { return f.id == 0x203U; }), 0);
}

// In csp the drive follows 0x607A in Operation Enabled without controlword mode bits; the
// master sends its targets once statusword bit 12 says the drive follows them, starting from
// the drive's own position, and integrates the unclamped velocity (beyond vl's INT16).
TEST_F(JointRig, CspTargetsStartAtTheDrivePositionOnceBit12IsSetAndIntegrateTheVelocity) {
  node.objects[{0x6502, 0}] = 0xC3U;
  config.mode = co::OperationMode::CyclicSyncPosition;
  ASSERT_TRUE(joint.bind(bus, config).ok());
  start();
  cycle(0x0240, 8, -5000);
  cycle(0x0221, 8, -5000);
  EXPECT_EQ(cycle(0x0233, 8, -5000), 0x0007);
  EXPECT_EQ(cycle(0x0237, 8, -5000), 0x000F);
  joint.set_velocity(0, 50000.0);  // 50 degrees/s: no vl target could carry it
  EXPECT_EQ(cycle(0x0237, 8, -5000), 0x000F);  // Operation Enabled: no mode bits in csp
  EXPECT_EQ(joint.phase(), JointPhase::Starting) << "no targets before statusword bit 12";
  CanFrame rpdo = bus.sent.back();
  ASSERT_EQ(rpdo.id, 0x203U);
  EXPECT_EQ(rpdo.len, 6);
  EXPECT_EQ(static_cast<std::int32_t>(co::get_u32(&rpdo.data[2])), -5000) << "the drive's own position";
  EXPECT_EQ(cycle(0x1237, 8, -5000), 0x000F);  // bit 12: the drive follows the target
  EXPECT_EQ(static_cast<std::int32_t>(co::get_u32(&bus.sent.back().data[2])), -5000);
  EXPECT_EQ(cycle(0x1237, 8, -5000), 0x000F);  // seen: set-points from this exchange on
  EXPECT_EQ(joint.phase(), JointPhase::Enabled);
  EXPECT_EQ(static_cast<std::int32_t>(co::get_u32(&bus.sent.back().data[2])), -5000) << "a command before enabling is dropped";
  joint.set_velocity(0, 50000.0);
  cycle(0x1237, 8, -4900);
  rpdo = bus.sent.back();
  EXPECT_EQ(rpdo.len, 6);
  EXPECT_EQ(static_cast<std::int32_t>(co::get_u32(&rpdo.data[2])), -4800);  // -5000 + 50000 * 0.004
  EXPECT_EQ(joint.ip_target(), -4800);
  // The integrated target, not the measured position (-4900 here), is the base of the next.
  cycle(0x1237, 8, -4900);
  EXPECT_EQ(static_cast<std::int32_t>(co::get_u32(&bus.sent.back().data[2])), -4600);
  joint.set_halt(true);  // halted: the target holds the drive's position
  ASSERT_TRUE(joint.exchange(0.004).ok());
  EXPECT_EQ(co::get_u16(&bus.sent.back().data[0]), 0x010F);
  EXPECT_EQ(static_cast<std::int32_t>(co::get_u32(&bus.sent.back().data[2])), -4900);
}

TEST_F(JointRig, CspFaultsWhenTheDriveStopsFollowingOrReportsAFollowingError) {
  node.objects[{0x6502, 0}] = 0xC3U;
  config.mode = co::OperationMode::CyclicSyncPosition;
  ASSERT_TRUE(joint.bind(bus, config).ok());
  start();
  for (int sw : {0x0240, 0x0221, 0x0233, 0x0237, 0x1237, 0x1237}) cycle(static_cast<std::uint16_t>(sw), 8);
  ASSERT_EQ(joint.phase(), JointPhase::Enabled);
  cycle(0x3237, 8);  // bit 13 while enabled
  cycle(0x3237, 8);
  EXPECT_EQ(joint.fault_cause(), JointFault::FollowingError);
  EXPECT_EQ(joint.fault_code(), 0x8611U);

  ASSERT_TRUE(joint.initialise(now).ok());
  for (int i = 0; i < 10; ++i) tick();
  for (int sw : {0x0240, 0x0221, 0x0233, 0x0237, 0x1237, 0x1237}) cycle(static_cast<std::uint16_t>(sw), 8);
  ASSERT_EQ(joint.phase(), JointPhase::Enabled);
  cycle(0x0237, 8);  // bit 12 cleared: the drive ignores its targets
  cycle(0x0237, 8);
  EXPECT_EQ(joint.fault_cause(), JointFault::StateLost);
}

TEST_F(JointRig, StatuswordRemoteAndInternalLimitBitsAreChecked) {
  start();
  cycle(0x0040);
  cycle(0x0021);
  cycle(0x0033);
  cycle(0x0037);
  cycle(0x0037);  // enabled, but bit 9 clear: the drive is not listening to the CAN controlword
  EXPECT_EQ(joint.fault_cause(), JointFault::NotRemote);
  enable();
  cycle(0x0A37);  // bit 11: internal limit active
  cycle(0x0A37);
  EXPECT_EQ(joint.fault_cause(), JointFault::InternalLimit);
  EXPECT_EQ(joint.fault_code(), co::emcy_code::kPositionLimit);
}

TEST_F(JointRig, HeartbeatsThatReportTheNodeNotOperationalFault) {
  enable();
  bus.push(frame_of(0x703, {0x7F}));  // one pre-operational heartbeat may have been in flight
  tick();
  EXPECT_EQ(joint.phase(), JointPhase::Enabled);
  bus.push(frame_of(0x703, {0x7F}));
  tick();
  EXPECT_EQ(joint.fault_cause(), JointFault::NmtState);
}

// A module that shows the new mode in 0x6061 only after `reads` reads.
void lag_mode_display(JointRig& rig, int& reads, int shown_from) {
  rig.bus.responder = [&rig, &reads, shown_from](const CanFrame& f, ScriptedCanBus& b) {
    if (f.id == 0x600U + kId && (f.data[0] & 0xE0) == 0x40 && co::get_u16(&f.data[1]) == 0x6061) {
      rig.node.objects[{0x6061, 0}] = ++reads >= shown_from ? 2U : 1U;
    }
    rig.node.respond(f, b);
  };
}

TEST_F(JointRig, ModeDisplayIsPolledUntilTheModuleShowsTheMode) {
  int reads = 0;
  lag_mode_display(*this, reads, 20);  // about 0.4 s at one read per 20 ms
  ASSERT_TRUE(joint.initialise(now).ok());
  for (int i = 0; i < 1000 && joint.phase() != JointPhase::Starting && joint.phase() != JointPhase::Fault; ++i) tick();
  EXPECT_EQ(joint.phase(), JointPhase::Starting) << to_string(joint.fault_cause());
  EXPECT_EQ(reads, 20);
}

TEST_F(JointRig, ModeNeverShownFaultsAfterTheModeTimeout) {
  int reads = 0;
  lag_mode_display(*this, reads, 1'000'000);
  ASSERT_TRUE(joint.initialise(now).ok());
  for (int i = 0; i < 4900; ++i) tick();
  EXPECT_EQ(joint.phase(), JointPhase::Configuring);
  for (int i = 0; i < 200; ++i) tick();
  EXPECT_EQ(joint.fault_cause(), JointFault::ConfigMismatch);
  EXPECT_EQ(joint.fault_code(), 0x606100U);
  EXPECT_GE(reads, 240);  // every 20 ms for 5 s
}

TEST_F(JointRig, ObjectsTheRunDependsOnAreCheckedAgainstTheConfiguration) {
  config.vendor_id = 0x0000'1234;
  ASSERT_TRUE(joint.bind(bus, config).ok());
  node.objects[{0x1018, 1}] = 0x0000'4321;
  ASSERT_TRUE(joint.initialise(now).ok());
  for (int i = 0; i < 5; ++i) tick();
  EXPECT_EQ(joint.fault_code(), 0x101801U) << "another vendor's CiA 402 drive";

  config.vendor_id = 0;
  config.required_min_mdeg = -179'000;
  config.required_max_mdeg = 179'000;
  ASSERT_TRUE(joint.bind(bus, config).ok());
  node.objects[{0x607D, 1}] = static_cast<std::uint32_t>(-170'000);
  node.objects[{0x607D, 2}] = 179'000;
  ASSERT_TRUE(joint.initialise(now).ok());
  for (int i = 0; i < 5; ++i) tick();
  EXPECT_EQ(joint.fault_code(), 0x607D01U) << "the drive would stop the joint inside the model's range";

  node.objects[{0x607D, 1}] = static_cast<std::uint32_t>(-180'000);
  node.objects[{0x1018, 3}] = 63;
  node.objects[{0x2050, 0}] = 3;
  ASSERT_TRUE(joint.initialise(now).ok());
  for (int i = 0; i < 5; ++i) tick();
  EXPECT_EQ(joint.phase(), JointPhase::Starting);
  EXPECT_EQ(joint.identity().revision, 63U);
  EXPECT_EQ(joint.identity().position_min_mdeg, -180'000);
  EXPECT_EQ(joint.identity().extended_status, 3);
}

TEST_F(JointRig, ReadBackIgnoresTheNoRtrBitOfAPdoCobId) {
  bus.responder = [&](const CanFrame& f, ScriptedCanBus& b) {
    node.respond(f, b);
    const std::uint32_t cob = node.objects[{0x1800, 1}];
    if ((cob & 0x8000'0000U) == 0 && cob != 0) node.objects[{0x1800, 1}] = cob | co::kPdoNoRtr;  // as other drives do
  };
  ASSERT_TRUE(joint.initialise(now).ok());
  for (int i = 0; i < 10; ++i) tick();
  EXPECT_EQ(joint.phase(), JointPhase::Starting) << to_string(joint.fault_cause());
}

TEST_F(JointRig, ALostSdoAnswerIsAskedAgainBeforeItIsATimeout) {
  int dropped = 0;
  bus.responder = [&](const CanFrame& f, ScriptedCanBus& b) {
    const bool device_type = f.id == 0x600U + kId && co::get_u16(&f.data[1]) == 0x6502;
    if (device_type && dropped < 2) {
      ++dropped;  // lost to a receive overrun
      return;
    }
    node.respond(f, b);
  };
  ASSERT_TRUE(joint.initialise(now).ok());
  for (int i = 0; i < 200 && joint.phase() != JointPhase::Starting && joint.phase() != JointPhase::Fault; ++i) tick();
  EXPECT_EQ(joint.phase(), JointPhase::Starting) << to_string(joint.fault_cause());
  EXPECT_EQ(dropped, 2);
}

TEST_F(JointRig, ModeNotConfirmedHoldsSwitchedOn) {
  start();
  cycle(0x0040, 1);
  cycle(0x0021, 1);
  EXPECT_EQ(cycle(0x0033, 1), 0x0007);
  EXPECT_EQ(cycle(0x0033, 1), 0x0007);  // 0x6061 still says profile position: no enable
  EXPECT_EQ(cycle(0x0033, 2), 0x0007);
  EXPECT_EQ(cycle(0x0033, 2), 0x000F);
}

TEST_F(JointRig, FaultResetAfterNmtStartUsesARisingEdge) {
  start();
  std::size_t shutdown_sdo = 0, nmt_start = 0;
  for (std::size_t i = 0; i < bus.sent.size(); ++i) {
    const CanFrame& f = bus.sent[i];
    if (f.id == 0x603 && co::get_u16(&f.data[1]) == 0x6040) shutdown_sdo = i;
    if (f.id == 0 && f.data[0] == 0x01) nmt_start = i;
  }
  EXPECT_LT(shutdown_sdo, nmt_start);
  cycle(0x0008);                     // the drive reports Fault
  EXPECT_EQ(cycle(0x0008), 0x0080);  // rising edge of bit 7 after the Shutdown
  EXPECT_EQ(cycle(0x0008), 0x0000);  // not cleared: bit 7 low again...
  EXPECT_EQ(cycle(0x0040), 0x0080);  // ...and up again; now cleared
  EXPECT_EQ(cycle(0x0021), 0x0006);
}

TEST_F(JointRig, BootTimeoutWhenTheNodeNeverAnswers) {
  node.booting_replies = false;
  ASSERT_TRUE(joint.initialise(now).ok());
  tick(500ms);
  EXPECT_EQ(joint.phase(), JointPhase::Booting);
  tick(1ms);
  EXPECT_EQ(joint.phase(), JointPhase::Fault);
  EXPECT_EQ(joint.fault_cause(), JointFault::BootTimeout);
}

TEST_F(JointRig, ReadBackMismatchFaultsWithTheObject) {
  node.corrupt = {0x1A00, 2};
  ASSERT_TRUE(joint.initialise(now).ok());
  for (int i = 0; i < 10; ++i) tick();
  EXPECT_EQ(joint.fault_cause(), JointFault::ConfigMismatch);
  EXPECT_EQ(joint.fault_code(), 0x1A0002U);
}

TEST_F(JointRig, WrongDeviceTypeIsRefused) {
  node.objects[{0x1000, 0}] = 0x0002'0191U;
  ASSERT_TRUE(joint.initialise(now).ok());
  for (int i = 0; i < 5; ++i) tick();
  EXPECT_EQ(joint.fault_cause(), JointFault::ConfigMismatch);
  EXPECT_EQ(joint.fault_code(), 0x100000U);
}

TEST_F(JointRig, UnexpectedBootUpIsANodeResetFault) {
  enable();
  bus.push(frame_of(0x703, {0x00}));
  tick();
  EXPECT_EQ(joint.fault_cause(), JointFault::UnexpectedBoot);
}

TEST_F(JointRig, EmcyWithCodeFaultsAndErrorResetDoesNot) {
  enable();
  bus.push(frame_of(0x083, {0x00, 0x00, 0x00, 0, 0, 0, 0, 0}));
  tick();
  EXPECT_EQ(joint.phase(), JointPhase::Enabled);
  bus.push(frame_of(0x083, {0x10, 0x43, 0x08, 0, 0, 0, 0, 0}));
  tick();
  EXPECT_EQ(joint.fault_cause(), JointFault::Emcy);
  EXPECT_EQ(joint.fault_code(), 0x4310U);
  EXPECT_EQ(joint.last_emcy().error_register, 0x08);
  // In Fault the joint keeps commanding quick stop with zero setpoints.
  ASSERT_TRUE(joint.exchange(0.004).ok());
  EXPECT_EQ(payload(bus.sent.back()), (Bytes{0x02, 0x00, 0x00, 0x00, 0xE8, 0x03, 0x00, 0x00}));
}

TEST_F(JointRig, WrongTpdoLengthFaults) {
  enable();
  bus.push(frame_of(0x383, {1, 2, 3, 4}));
  tick();
  EXPECT_EQ(joint.fault_cause(), JointFault::PdoLength);
}

TEST_F(JointRig, MissingTpdosMarkStaleThenFaultAtTheLimit) {
  enable();
  auto silent_cycle = [&] {
    ASSERT_TRUE(joint.exchange(0.004).ok());  // checks the TPDOs of the previous SYNC
    joint.sync_sent();
    tick(4ms);  // the drive answers nothing
  };
  silent_cycle();
  EXPECT_TRUE(joint.fresh());  // the last cycle of enable() was answered
  silent_cycle();
  EXPECT_FALSE(joint.fresh());
  EXPECT_EQ(joint.missed_cycles(), 1U);
  silent_cycle();
  EXPECT_EQ(joint.missed_cycles(), 2U);
  EXPECT_EQ(joint.phase(), JointPhase::Enabled);
  silent_cycle();  // third miss: stale_limit 3
  EXPECT_EQ(joint.fault_cause(), JointFault::PdoTimeout);
  EXPECT_EQ(joint.fault_code(), 0x8250U);
}

TEST_F(JointRig, HeartbeatTimeoutFaults) {
  enable();
  for (int i = 0; i < 3; ++i) {
    bus.push(frame_of(0x703, {0x05}));
    tick(1ms);  // received now
    tick(59ms);
  }
  EXPECT_EQ(joint.phase(), JointPhase::Enabled);
  tick(2ms);  // 61 ms after the last heartbeat, timeout 60 ms
  EXPECT_EQ(joint.fault_cause(), JointFault::HeartbeatTimeout);
}

TEST_F(JointRig, VelocityAndIpTargetsGoOutOnlyWhenEnabled) {
  start();
  joint.set_velocity(1234, 1000.0);
  cycle(0x0040);
  EXPECT_EQ(co::get_u16(&bus.sent.back().data[2]), 0);  // not enabled yet: zero
  cycle(0x0021);
  cycle(0x0033);
  cycle(0x0237);
  cycle(0x0237);
  joint.set_velocity(1234, 1000.0);
  ASSERT_TRUE(joint.exchange(0.004).ok());
  EXPECT_EQ(co::get_u16(&bus.sent.back().data[2]), 1234);
  EXPECT_EQ(static_cast<std::int32_t>(co::get_u32(&bus.sent.back().data[4])), 1004);  // 1000 + 1000 * 0.004
  joint.set_halt(true);
  ASSERT_TRUE(joint.exchange(0.004).ok());
  EXPECT_EQ(co::get_u16(&bus.sent.back().data[0]), 0x017F);
  EXPECT_EQ(co::get_u16(&bus.sent.back().data[2]), 0);
}

TEST_F(JointRig, RejectsInvalidConfigurations) {
  co::CanopenJoint j;
  co::JointConfig c;
  c.node_id = 0;
  EXPECT_EQ(j.bind(bus, c).error(), spb::Error::InvalidArgument);
  c = co::JointConfig{};
  c.master_node_id = c.node_id;
  EXPECT_EQ(j.bind(bus, c).error(), spb::Error::InvalidArgument);
  c = co::JointConfig{};
  c.stale_limit = 0;
  EXPECT_EQ(j.bind(bus, c).error(), spb::Error::InvalidArgument);
  c = co::JointConfig{};
  c.node_heartbeat_timeout = c.node_heartbeat;
  EXPECT_EQ(j.bind(bus, c).error(), spb::Error::InvalidArgument);
}

}  // namespace
