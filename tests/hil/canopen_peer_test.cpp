// spb's CANopen master against a CiA 301 stack spb did not write (npm canopen, run by
// tests/hil/peer/peer.js over vcan0 through can_pipe), so that a misreading of the standard
// shared by spb's master and spb's virtual arm cannot pass unnoticed (issue 19 item 1):
//  - the peer as a PRL+ joint (object dictionary from tests/hil/peer/prl_joint.eds) under
//    spb's NMT commands, SdoClient (expedited and segmented, both ways, aborts), heartbeat
//    consumer and EMCY decoding, and the whole CanopenDrives bring-up: PDO mappings as the peer's stack parsed
//    them, SYNC-driven TPDOs, RPDOs changing the peer's objects, and both heartbeat directions;
//  - the peer's SDO client reading `spb virtual-arm`'s object dictionary.
// The peer's node startup and replies are slow in the VM (TCG): waits are stall guards.

#include <gtest/gtest.h>
#include <time.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>

#include "hil_support.hpp"
#include "peer_process.hpp"
#include "spb/hal/canopen/canopen_drives.hpp"
#include "spb/hal/canopen/emcy.hpp"
#include "spb/hal/canopen/heartbeat.hpp"
#include "spb/hal/canopen/nmt.hpp"
#include "spb/hal/canopen/sdo_client.hpp"
#include "spb/hal/canopen/units.hpp"
#include "spb/port/linux/socket_can_bus.hpp"

namespace {

using namespace std::chrono_literals;
using spb::hal::CanFrame;
using spb::hal::Nanoseconds;
namespace co = spb::hal::canopen;

constexpr const char* kIface = "vcan0";
constexpr int kPeerNode = 3;
const std::string kPeerDir = std::string(SPB_SOURCE_DIR) + "/tests/hil/peer";

std::string hex_bytes(const std::uint8_t* data, std::size_t n) {
  std::string s;
  char b[3];
  for (std::size_t i = 0; i < n; ++i) {
    std::snprintf(b, sizeof b, "%02X", data[i]);
    s += b;
  }
  return s;
}

std::string hex_le(std::uint32_t v, int bytes) {
  std::uint8_t b[4];
  co::put_u32(b, v);
  return hex_bytes(b, static_cast<std::size_t>(bytes));
}

std::string key(std::uint16_t index, std::uint8_t sub) {
  char k[8];
  std::snprintf(k, sizeof k, "%04X:%02X", index, sub);
  return k;
}

std::string hex8(std::uint32_t v) {
  char t[9];
  std::snprintf(t, sizeof t, "%08X", v);
  return t;
}

// The raw value in a peer reply "value IIII:SS HEX" or "upload N IIII:SS ok HEX".
std::string last_word(const std::string& line) { return line.substr(line.rfind(' ') + 1); }

std::uint32_t le_value(const std::string& hex) {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i + 1 < hex.size() && i < 8; i += 2) {
    v |= static_cast<std::uint32_t>(std::stoul(hex.substr(i, 2), nullptr, 16)) << (4 * i);
  }
  return v;
}

Nanoseconds now() {
  static const auto start = std::chrono::steady_clock::now();
  return std::chrono::duration_cast<Nanoseconds>(std::chrono::steady_clock::now() - start);
}

std::unique_ptr<spb::test::PeerProcess> start_peer(int node, const std::string& eds) {
  EXPECT_EQ(access((std::string(SPB_PEER_MODULES) + "/canopen/package.json").c_str(), R_OK), 0)
      << SPB_PEER_MODULES << " has no canopen: run the test through tests/hil/peer/with-peer (ctest does)";
  auto peer = std::make_unique<spb::test::PeerProcess>(kPeerDir + "/peer.js", SPB_PEER_MODULES, SPB_CAN_PIPE,
                                                       kIface, node, eds);
  return peer;
}

class CanopenPeer : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!spb::test::has_interface(kIface)) GTEST_SKIP() << kIface << " absent (run through scripts/vm/hil-run)";
    spb::port::linux_::SocketCanConfig cfg;
    cfg.interface = kIface;
    ASSERT_TRUE(bus.open(cfg).ok());
  }

  // Starts the peer as the PRL+ joint and waits for its boot-up message on the bus.
  void start_joint_peer() {
    peer = start_peer(kPeerNode, kPeerDir + "/prl_joint.eds");
    ASSERT_TRUE(peer->started()) << "cannot start node";
    ASSERT_TRUE(peer->wait_for("ready", 0, 60s)) << "peer did not start\n" << peer->transcript();
  }

  // Runs one SdoClient transfer started by `start` to its end (receiving and timing out as
  // CanopenJoint does); the final state.
  template <class Start>
  co::SdoClient::State transfer(co::SdoClient& sdo, Start start) {
    EXPECT_TRUE(start().ok());
    const Nanoseconds guard = now() + Nanoseconds{30s};
    while (sdo.state() == co::SdoClient::State::Busy && now() < guard) {
      CanFrame f;
      if (spb::test::receive_within(bus, f, nullptr, 10ms)) sdo.handle(f, now());
      sdo.update(now());
      if (peer) peer->poll_lines();
    }
    return sdo.state();
  }

  // The peer's own view of an object (its raw bytes, hex), or "missing".
  std::string peer_value(std::uint16_t index, std::uint8_t sub) {
    const auto r = peer->request("get " + key(index, sub), "value " + key(index, sub));
    return r ? last_word(*r) : "missing";
  }

  spb::port::linux_::SocketCanBus bus;
  std::unique_ptr<spb::test::PeerProcess> peer;
};

TEST_F(CanopenPeer, NmtCommandsChangeThePeersStateAndItsHeartbeatReportsIt) {
  start_joint_peer();
  co::SdoClient sdo;
  ASSERT_TRUE(sdo.bind(bus, kPeerNode, Nanoseconds{2s}).ok());
  // spb's SdoClient turns the peer's heartbeat producer on (0x1017, 100 ms).
  ASSERT_EQ(transfer(sdo, [&] { return sdo.download_value(co::object::kProducerHeartbeat, 0, 100, 2, now()); }),
            co::SdoClient::State::Done)
      << sdo.abort_code() << "\n" << peer->transcript();
  EXPECT_EQ(peer_value(co::object::kProducerHeartbeat, 0), hex_le(100, 2));

  // Each NMT command: the peer's stack reports the new state, and its next heartbeats carry it.
  struct Step {
    co::NmtCommand command;
    co::NmtState state;
  };
  for (const Step s : {Step{co::NmtCommand::Start, co::NmtState::Operational},
                       Step{co::NmtCommand::Stop, co::NmtState::Stopped},
                       Step{co::NmtCommand::EnterPreOperational, co::NmtState::PreOperational}}) {
    const std::size_t from = peer->mark();
    ASSERT_TRUE(bus.send(co::nmt_frame(s.command, kPeerNode)).ok());
    const std::string expected = "nmt " + std::to_string(static_cast<int>(s.state));
    EXPECT_TRUE(peer->wait_for(expected, from)) << expected << "\n" << peer->transcript();
    bool seen = false;
    const Nanoseconds guard = now() + Nanoseconds{10s};
    while (!seen && now() < guard) {
      CanFrame f;
      if (!spb::test::receive_within(bus, f, nullptr, 100ms)) continue;
      const auto hb = co::parse_heartbeat(f);
      seen = hb && hb->node == kPeerNode && hb->state == s.state;
    }
    EXPECT_TRUE(seen) << "no heartbeat reporting NMT state " << static_cast<int>(s.state);
  }

  // spb's heartbeat consumer watches the peer: alive while it produces, expired once it stops.
  co::HeartbeatConsumer consumer(Nanoseconds{1500ms});
  consumer.arm(now());
  const Nanoseconds alive_until = now() + Nanoseconds{1500ms};
  int beats = 0;
  while (now() < alive_until) {
    CanFrame f;
    if (spb::test::receive_within(bus, f, nullptr, 50ms)) {
      const auto hb = co::parse_heartbeat(f);
      if (hb && hb->node == kPeerNode) {
        consumer.received(now(), hb->state);
        ++beats;
      }
    }
    ASSERT_FALSE(consumer.expired(now())) << "the peer's heartbeat stopped while it produced one";
  }
  EXPECT_GE(beats, 5) << "100 ms heartbeats in 1.5 s";
  EXPECT_EQ(consumer.state(), co::NmtState::PreOperational);
  ASSERT_TRUE(peer->request("heartbeat 0", "heartbeat 0"));
  const Nanoseconds silent_guard = now() + Nanoseconds{10s};
  while (!consumer.expired(now()) && now() < silent_guard) {
    CanFrame f;
    if (spb::test::receive_within(bus, f, nullptr, 50ms)) {
      const auto hb = co::parse_heartbeat(f);
      if (hb && hb->node == kPeerNode) consumer.received(now(), hb->state);
    }
  }
  EXPECT_TRUE(consumer.expired(now())) << "spb's consumer did not notice the peer's silence";

  // An EMCY from the peer's stack, decoded by spb: code, error register (0x1001), vendor bytes.
  const std::string error_register = peer_value(0x1001, 0);
  ASSERT_TRUE(peer->request("emcy 3210 0102030405", "emcy 3210"));
  std::optional<co::EmcyMessage> emcy;
  const Nanoseconds emcy_guard = now() + Nanoseconds{10s};
  while (!emcy && now() < emcy_guard) {
    CanFrame f;
    if (spb::test::receive_within(bus, f, nullptr, 100ms)) emcy = co::parse_emcy(f);
  }
  ASSERT_TRUE(emcy) << "no EMCY from the peer\n" << peer->transcript();
  EXPECT_EQ(emcy->node, kPeerNode);
  EXPECT_EQ(emcy->error_code, 0x3210);
  EXPECT_EQ(hex_bytes(&emcy->error_register, 1), error_register);
  EXPECT_EQ(hex_bytes(emcy->vendor, 5), "0102030405");

  // Reset communication: the peer (re)initialises and announces it with a boot-up message.
  const std::size_t from = peer->mark();
  ASSERT_TRUE(bus.send(co::nmt_frame(co::NmtCommand::ResetCommunication, kPeerNode)).ok());
  bool boot = false;
  const Nanoseconds guard = now() + Nanoseconds{10s};
  while (!boot && now() < guard) {
    CanFrame f;
    if (!spb::test::receive_within(bus, f, nullptr, 100ms)) continue;
    const auto hb = co::parse_heartbeat(f);
    boot = hb && hb->node == kPeerNode && hb->state == co::NmtState::BootUp;
  }
  EXPECT_TRUE(boot) << "no boot-up message after reset communication\n" << peer->transcript();
  EXPECT_TRUE(peer->wait_for("nmt 127", from));
}

TEST_F(CanopenPeer, SdoTransfersBothWaysAndAbortsAgreeWithThePeer) {
  start_joint_peer();
  co::SdoClient sdo;
  ASSERT_TRUE(sdo.bind(bus, kPeerNode, Nanoseconds{2s}).ok());
  using State = co::SdoClient::State;

  // Expedited upload: device type, identity, supported modes.
  for (const auto& [index, sub] : {std::pair<std::uint16_t, std::uint8_t>{co::object::kDeviceType, 0},
                                   {co::object::kIdentity, 3}, {co::object::kSupportedDriveModes, 0},
                                   {co::object::kSoftwarePositionLimit, 1}}) {
    ASSERT_EQ(transfer(sdo, [&] { return sdo.upload(index, sub, now()); }), State::Done) << key(index, sub);
    EXPECT_EQ(hex_bytes(sdo.data(), sdo.size()), peer_value(index, sub)) << key(index, sub);
  }
  // Segmented upload: the device name (longer than the 4 bytes of an expedited transfer).
  ASSERT_EQ(transfer(sdo, [&] { return sdo.upload(co::object::kDeviceName, 0, now()); }), State::Done);
  EXPECT_GT(sdo.size(), 4U);
  EXPECT_EQ(hex_bytes(sdo.data(), sdo.size()), peer_value(co::object::kDeviceName, 0));

  // Expedited downloads of 1, 2 and 4 bytes, as the configuration sequence writes them.
  ASSERT_EQ(transfer(sdo, [&] { return sdo.download_value(co::object::kModesOfOperation, 0, 7, 1, now()); }),
            State::Done);
  EXPECT_EQ(peer_value(co::object::kModesOfOperation, 0), "07");
  ASSERT_EQ(transfer(sdo, [&] { return sdo.download_value(co::object::kProducerHeartbeat, 0, 0x1234, 2, now()); }),
            State::Done);
  EXPECT_EQ(peer_value(co::object::kProducerHeartbeat, 0), "3412");
  ASSERT_TRUE(peer->request("heartbeat 0", "heartbeat 0"));
  const std::uint32_t limit = static_cast<std::uint32_t>(-123456);
  ASSERT_EQ(transfer(sdo, [&] { return sdo.download_value(co::object::kSoftwarePositionLimit, 1, limit, 4, now()); }),
            State::Done);
  EXPECT_EQ(peer_value(co::object::kSoftwarePositionLimit, 1), hex_le(limit, 4));

  // Segmented download into the peer's test string, then read back by a segmented upload.
  const char text[] = "written by spb's SdoClient in segments";
  const auto* bytes = reinterpret_cast<const std::uint8_t*>(text);
  ASSERT_EQ(transfer(sdo, [&] { return sdo.download(0x2FF0, 0, bytes, sizeof text - 1, now()); }), State::Done)
      << std::hex << sdo.abort_code() << "\n" << peer->transcript();
  EXPECT_EQ(peer_value(0x2FF0, 0), hex_bytes(bytes, sizeof text - 1));
  ASSERT_EQ(transfer(sdo, [&] { return sdo.upload(0x2FF0, 0, now()); }), State::Done);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(sdo.data()), sdo.size()), text);

  // Aborts from the peer, decoded by spb: CiA 301 table 22 codes.
  struct Abort {
    bool upload;
    std::uint16_t index;
    std::uint8_t sub;
    std::uint32_t code;
  };
  for (const Abort a : {Abort{true, 0x1234, 0, co::sdo_abort::kNoObject},
                        Abort{true, co::object::kIdentity, 9, co::sdo_abort::kNoSubindex},
                        Abort{false, co::object::kStatusword, 0, co::sdo_abort::kReadOnly},
                        Abort{false, co::object::kDeviceName, 0, co::sdo_abort::kReadOnly}}) {
    const auto state = transfer(sdo, [&] {
      if (a.upload) return sdo.upload(a.index, a.sub, now());
      return a.index == co::object::kDeviceName ? sdo.download(a.index, a.sub, bytes, 12, now())
                                                : sdo.download_value(a.index, a.sub, 0, 2, now());
    });
    EXPECT_EQ(state, State::Failed) << key(a.index, a.sub);
    EXPECT_EQ(sdo.result().error(), spb::Error::Aborted) << key(a.index, a.sub);
    EXPECT_EQ(sdo.abort_code(), a.code) << key(a.index, a.sub) << ": " << std::hex << sdo.abort_code();
    EXPECT_STRNE(co::describe_sdo_abort(sdo.abort_code()), co::describe_sdo_abort(0)) << key(a.index, a.sub);
  }
}

// spb's drive group (CanopenDrives, one joint: node 3, vl mode) brings the peer up as it
// brings up a PRL+: NMT reset, boot-up, the SDO configuration sequence with read-backs, NMT
// start, SYNC, the controlword walk to Operation Enabled.
TEST_F(CanopenPeer, CanopenDrivesBringsThePeerUpAndExchangesPdosAndHeartbeats) {
  start_joint_peer();
  auto config = co::consecutive_nodes<1>(kPeerNode);
  config.exchange_period = 8ms;
  config.master_heartbeat = 50ms;
  config.joint.mode = co::OperationMode::Velocity;
  config.joint.boot_timeout = 10000ms;
  // Generous: node under TCG, on a host shared with builds, stalls for a second at times.
  config.joint.sdo_timeout = 3000ms;
  config.joint.node_heartbeat = 100ms;
  config.joint.node_heartbeat_timeout = 3000ms;
  config.joint.master_heartbeat_timeout = 3000ms;
  config.joint.sync_timeout_factor = 250;
  config.joint.stale_limit = 250;
  config.joint.enable_timeout_cycles = 2000;
  config.joint.interpolation_period_ms = 8;
  co::CanopenDrives<1> drives(bus, config);
  ASSERT_TRUE(drives.configuration_status().ok());

  // The 1 kHz loop of canopen_master_test, draining the peer's reports as it goes.
  auto run = [&](Nanoseconds duration, auto done) {
    timespec next{};
    clock_gettime(CLOCK_MONOTONIC, &next);
    const Nanoseconds end = now() + duration;
    while (now() < end) {
      (void)drives.update(now());
      peer->poll_lines();
      if (done()) return true;
      next.tv_nsec += 1'000'000;
      if (next.tv_nsec >= 1'000'000'000) {
        next.tv_nsec -= 1'000'000'000;
        ++next.tv_sec;
      }
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
    }
    return false;
  };
  // A peer command answered while the loop runs on (SYNC and master heartbeat never pause).
  auto ask = [&](const std::string& command, const std::string& reply) -> std::optional<std::string> {
    const std::size_t mark = peer->mark();
    if (!peer->send(command)) return std::nullopt;
    run(Nanoseconds{20s}, [&] { return peer->last(reply, mark).has_value(); });
    return peer->last(reply, mark);
  };
  auto peer_value_running = [&](std::uint16_t index, std::uint8_t sub) {
    const auto r = ask("get " + key(index, sub), "value " + key(index, sub));
    return r ? last_word(*r) : std::string("missing");
  };
  const co::CanopenJoint& joint = drives.joint(0);
  auto describe = [&] {
    return std::string("phase ") + co::to_string(joint.phase()) + ", fault " + co::to_string(joint.fault_cause()) +
           " code " + hex8(joint.fault_code()) + ", step " + std::to_string(joint.config_step()) + "\n" +
           peer->transcript();
  };

  const std::size_t from = peer->mark();
  ASSERT_TRUE(drives.enable().ok());
  run(Nanoseconds{60s}, [&] {
    return drives.status().state == spb::hal::DriveState::Enabled || joint.phase() == co::JointPhase::Fault;
  });
  ASSERT_EQ(drives.status().state, spb::hal::DriveState::Enabled) << describe();

  // NMT as the peer saw it: reset (boot-up), pre-operational, then operational.
  EXPECT_TRUE(peer->wait_for("boot-up", from)) << describe();
  EXPECT_TRUE(peer->wait_for("nmt 5", from)) << describe();
  // The PDO mappings the peer's own stack parsed from spb's SDO writes, with transmission type
  // 1 (every SYNC): what CanopenJoint means to write.
  auto pdo_line = [](const char* dir, std::uint32_t cob_id, std::initializer_list<std::uint32_t> entries) {
    char text[96];
    int n = std::snprintf(text, sizeof text, "pdo %s %03X 1", dir, cob_id);
    for (const std::uint32_t e : entries) n += std::snprintf(text + n, sizeof text - static_cast<std::size_t>(n), " %08X", e);
    return std::string(text);
  };
  const std::string rpdo1 = pdo_line("rx", co::kRpdo1Base + kPeerNode,
                                     {co::pdo_mapping_entry(co::object::kControlword, 0, 16),
                                      co::pdo_mapping_entry(co::object::kVlTargetVelocity, 0, 16),
                                      co::pdo_mapping_entry(co::object::kIpDataRecord, 1, 32)});
  const std::string tpdo1 = pdo_line("tx", co::kTpdo1Base + kPeerNode,
                                     {co::pdo_mapping_entry(co::object::kStatusword, 0, 16),
                                      co::pdo_mapping_entry(co::object::kModesOfOperationDisplay, 0, 8)});
  const std::string tpdo3 = pdo_line("tx", co::kTpdo3Base + kPeerNode,
                                     {co::pdo_mapping_entry(co::object::kPositionActual, 0, 32),
                                      co::pdo_mapping_entry(co::object::kVelocityActual, 0, 32)});
  for (const auto& expected : {rpdo1, tpdo1, tpdo3}) {
    const auto line = peer->wait_for(expected.substr(0, 10), from, 1s);
    ASSERT_TRUE(line) << expected << "\n" << describe();
    EXPECT_EQ(*line, expected);
  }
  EXPECT_EQ(peer_value_running(co::object::kConsumerHeartbeat, 1),
            hex_le((1U << 16) | static_cast<std::uint32_t>(config.joint.master_heartbeat_timeout.count()), 4));

  // SYNC -> TPDOs: values the peer's application sets arrive in spb's joint.
  const std::int32_t position = -98765;
  const std::int32_t velocity = 4321;
  ASSERT_TRUE(ask("set 6064:00 " + hex_le(static_cast<std::uint32_t>(position), 4), "set 6064:00"));
  ASSERT_TRUE(ask("set 606C:00 " + hex_le(static_cast<std::uint32_t>(velocity), 4), "set 606C:00"));
  EXPECT_TRUE(run(Nanoseconds{10s}, [&] {
    return joint.position_mdeg() == position && joint.velocity_mdeg_s() == velocity;
  })) << "TPDO3 position " << joint.position_mdeg() << ", velocity " << joint.velocity_mdeg_s() << "\n"
      << describe();
  EXPECT_EQ(hex_le(joint.statusword(), 2), peer_value_running(co::object::kStatusword, 0));
  EXPECT_EQ(joint.mode_display(), static_cast<std::int8_t>(co::OperationMode::Velocity));

  // spb's RPDO -> the peer's objects: the vl target and controlword it last received.
  Eigen::Matrix<double, 1, 1> command;
  command << 0.25;
  ASSERT_TRUE(drives.command_velocity(command).ok());
  const auto vl = co::velocity_to_vl(0.25);
  ASSERT_TRUE(vl.ok());
  const std::string target = "6042:00=" + hex_le(static_cast<std::uint16_t>(vl.value().value), 2);
  const std::size_t before_command = peer->mark();
  EXPECT_TRUE(run(Nanoseconds{10s}, [&] {
    const auto l = peer->last("rpdo", before_command);
    return l && l->find(target) != std::string::npos;
  })) << target << "\n" << describe();
  const auto rpdo = peer->last("rpdo", before_command);
  ASSERT_TRUE(rpdo);
  EXPECT_NE(rpdo->find("6040:00=" + hex_le(joint.controlword(), 2)), std::string::npos) << *rpdo;
  EXPECT_EQ(peer_value_running(co::object::kVlTargetVelocity, 0), hex_le(static_cast<std::uint16_t>(vl.value().value), 2));
  EXPECT_EQ(drives.status().state, spb::hal::DriveState::Enabled) << describe();
  EXPECT_FALSE(peer->last("heartbeat-timeout", from)) << "the peer missed spb's heartbeat\n" << describe();

  // The peer's heartbeat stops: spb's consumer faults the joint.
  ASSERT_TRUE(ask("heartbeat 0", "heartbeat 0"));
  EXPECT_TRUE(run(Nanoseconds{15s}, [&] { return joint.phase() == co::JointPhase::Fault; })) << describe();
  EXPECT_EQ(joint.fault_cause(), co::JointFault::HeartbeatTimeout) << describe();

  // spb falls silent (no update: no SYNC, no heartbeat): the peer's consumer notices.
  const std::size_t silent = peer->mark();
  EXPECT_TRUE(peer->wait_for("heartbeat-timeout 1", silent, 15s)) << describe();
}

// The peer's SDO client reads `spb virtual-arm`'s object dictionary: a reader spb did not write.
TEST_F(CanopenPeer, ThePeersSdoClientReadsTheVirtualArm) {
  const pid_t arm = spb::test::spawn_process({std::string(SPB_BINARY_DIR) + "/apps/spb", "virtual-arm", "--iface",
                                              kIface, "--nodes", "2", "--duration", "120", "--emcy", "1@0:3210"});
  ASSERT_GT(arm, 0);
  peer = start_peer(0x7E, "-");
  ASSERT_TRUE(peer->wait_for("ready", 0, 60s)) << "peer did not start\n" << peer->transcript();
  auto upload = [&](int node, std::uint16_t index, std::uint8_t sub) {
    const std::string tag = "upload " + std::to_string(node) + " " + key(index, sub);
    const auto r = peer->request(tag, tag + " ");
    return r ? r->substr(tag.size() + 1) : std::string("no reply");
  };
  auto download = [&](int node, std::uint16_t index, std::uint8_t sub, const std::string& hex) {
    const std::string tag = "download " + std::to_string(node) + " " + key(index, sub);
    const auto r = peer->request(tag + " " + hex, tag + " ");
    return r ? r->substr(tag.size() + 1) : std::string("no reply");
  };
  auto value_of = [](const std::string& reply) { return reply.rfind("ok ", 0) == 0 ? reply.substr(3) : ""; };

  for (const int node : {3, 4}) {
    SCOPED_TRACE("node " + std::to_string(node));
    const std::string device_type = value_of(upload(node, co::object::kDeviceType, 0));
    ASSERT_EQ(device_type.size(), 8U) << device_type << "\n" << peer->transcript();
    EXPECT_EQ(le_value(device_type) & 0xFFFFU, co::kCia402DeviceProfile);
    const std::uint32_t modes = le_value(value_of(upload(node, co::object::kSupportedDriveModes, 0)));
    for (const auto m : {co::OperationMode::ProfilePosition, co::OperationMode::Velocity,
                         co::OperationMode::InterpolatedPosition}) {
      EXPECT_NE(modes & co::supported_mode_bit(m), 0U) << "0x6502 = " << hex8(modes);
    }
    // Identity: sub 0 is the highest sub-index (UNSIGNED8), at least 1 (CiA 301 7.5.2.23).
    const std::string identity_count = value_of(upload(node, co::object::kIdentity, 0));
    EXPECT_EQ(identity_count.size(), 2U) << identity_count;
    EXPECT_GE(le_value(identity_count), 1U);
    for (std::uint8_t sub = 1; sub <= le_value(identity_count) && sub <= 4; ++sub) {
      EXPECT_EQ(value_of(upload(node, co::object::kIdentity, sub)).size(), 8U) << key(co::object::kIdentity, sub);
    }
    // Device name: a VISIBLE_STRING, segmented (more than 4 bytes), printable.
    const std::string name = value_of(upload(node, co::object::kDeviceName, 0));
    EXPECT_GT(name.size(), 8U) << name;
    for (std::size_t i = 0; i + 1 < name.size(); i += 2) {
      const auto c = std::stoul(name.substr(i, 2), nullptr, 16);
      EXPECT_TRUE(c >= 0x20 && c < 0x7F) << "byte " << i / 2 << " of 0x1008: " << name;
    }
    // The default PDOs (the predefined connection set: COB-ID = base + node id) and their
    // mappings, which CanopenJoint's read-back expects after writing them.
    struct Pdo {
      std::uint16_t communication;
      std::uint32_t base;
      std::vector<std::uint32_t> entries;
    };
    for (const Pdo& p : {Pdo{co::object::kRpdo1Communication, co::kRpdo1Base,
                             {co::pdo_mapping_entry(co::object::kControlword, 0, 16),
                              co::pdo_mapping_entry(co::object::kVlTargetVelocity, 0, 16),
                              co::pdo_mapping_entry(co::object::kIpDataRecord, 1, 32)}},
                         Pdo{co::object::kTpdo1Communication, co::kTpdo1Base,
                             {co::pdo_mapping_entry(co::object::kStatusword, 0, 16),
                              co::pdo_mapping_entry(co::object::kModesOfOperationDisplay, 0, 8)}},
                         Pdo{co::object::kTpdo3Communication, co::kTpdo3Base,
                             {co::pdo_mapping_entry(co::object::kPositionActual, 0, 32),
                              co::pdo_mapping_entry(co::object::kVelocityActual, 0, 32)}}}) {
      const auto mapping = static_cast<std::uint16_t>(p.communication + 0x200);
      const std::string cob = value_of(upload(node, p.communication, 1));
      EXPECT_EQ(cob.size(), 8U) << key(p.communication, 1);
      EXPECT_EQ(le_value(cob) & 0x7FFU, p.base + static_cast<std::uint32_t>(node)) << key(p.communication, 1);
      EXPECT_EQ(value_of(upload(node, mapping, 0)), hex_le(static_cast<std::uint32_t>(p.entries.size()), 1))
          << key(mapping, 0);
      for (std::size_t i = 0; i < p.entries.size(); ++i) {
        const auto sub = static_cast<std::uint8_t>(i + 1);
        EXPECT_EQ(value_of(upload(node, mapping, sub)), hex_le(p.entries[i], 4)) << key(mapping, sub);
      }
    }
    // Statusword: a drive powers up into Switch On Disabled, or Fault with its error code.
    const std::string sw = value_of(upload(node, co::object::kStatusword, 0));
    ASSERT_EQ(sw.size(), 4U) << sw;
    const std::string error = value_of(upload(node, co::object::kErrorCode, 0));
    EXPECT_EQ(error.size(), 4U) << "0x603F: " << error;
    if (node == 3) {
      EXPECT_EQ(co::decode_statusword(static_cast<std::uint16_t>(le_value(sw))), co::Cia402State::SwitchOnDisabled)
          << sw;
      EXPECT_EQ(le_value(error), 0U) << "0x603F of a drive without a fault";
    }
    // A write that sticks, and what must be refused.
    EXPECT_EQ(download(node, co::object::kProducerHeartbeat, 0, hex_le(250, 2)), "ok");
    EXPECT_EQ(value_of(upload(node, co::object::kProducerHeartbeat, 0)), hex_le(250, 2));
    EXPECT_EQ(download(node, co::object::kProducerHeartbeat, 0, hex_le(0, 2)), "ok");
    EXPECT_EQ(download(node, co::object::kStatusword, 0, hex_le(0, 2)), "abort " + hex8(co::sdo_abort::kReadOnly));
    EXPECT_EQ(upload(node, 0x1234, 0), "abort " + hex8(co::sdo_abort::kNoObject));
    EXPECT_EQ(upload(node, co::object::kIdentity, 9), "abort " + hex8(co::sdo_abort::kNoSubindex));
    EXPECT_EQ(upload(node, co::object::kStatusword, 5), "abort " + hex8(co::sdo_abort::kNoSubindex));
  }
  // The EMCY fault (0x3210 on joint 1 = node 4, at once): the drive reports Fault and the code.
  const Nanoseconds guard = now() + Nanoseconds{20s};
  std::string sw;
  while (now() < guard) {
    sw = value_of(upload(4, co::object::kStatusword, 0));
    if (sw.size() == 4 && co::decode_statusword(static_cast<std::uint16_t>(le_value(sw))) == co::Cia402State::Fault)
      break;
    std::this_thread::sleep_for(100ms);
  }
  ASSERT_EQ(sw.size(), 4U);
  EXPECT_EQ(co::decode_statusword(static_cast<std::uint16_t>(le_value(sw))), co::Cia402State::Fault) << sw;
  EXPECT_EQ(value_of(upload(4, co::object::kErrorCode, 0)), hex_le(0x3210, 2));
  peer.reset();
  spb::test::stop_process(arm);
}

}  // namespace
