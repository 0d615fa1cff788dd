// CANopen building blocks without a bus: NMT and heartbeat frames, SYNC/heartbeat schedules,
// EMCY decoding, the CiA 402 state machine, unit scaling and clamping, and bus load.

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <random>

#include "spb/hal/canopen/bus_load.hpp"
#include "spb/hal/canopen/canopen_drives.hpp"
#include "spb/hal/canopen/cia402.hpp"
#include "spb/hal/canopen/emcy.hpp"
#include "spb/hal/canopen/heartbeat.hpp"
#include "spb/hal/canopen/nmt.hpp"
#include "spb/hal/canopen/sync.hpp"
#include "spb/hal/canopen/units.hpp"

namespace {

using namespace std::chrono_literals;
using spb::Error;
using spb::hal::CanFrame;
using spb::hal::Nanoseconds;
namespace co = spb::hal::canopen;
using co::Cia402State;

TEST(Nmt, FramesAndParsing) {
  const CanFrame f = co::nmt_frame(co::NmtCommand::ResetCommunication, 7);
  EXPECT_EQ(f.id, 0x000U);
  EXPECT_EQ(f.len, 2);
  EXPECT_EQ(f.data[0], 0x82);
  EXPECT_EQ(f.data[1], 7);
  const auto parsed = co::parse_nmt(f);
  ASSERT_TRUE(parsed);
  EXPECT_EQ(parsed->command, co::NmtCommand::ResetCommunication);
  EXPECT_EQ(co::nmt_frame(co::NmtCommand::Start, 0).data[0], 0x01);
  CanFrame bad = f;
  bad.data[0] = 0x03;
  EXPECT_FALSE(co::parse_nmt(bad));
  bad = f;
  bad.len = 1;
  EXPECT_FALSE(co::parse_nmt(bad));
}

TEST(Nmt, HeartbeatAndBootUpParsing) {
  const CanFrame boot = co::heartbeat_frame(3, co::NmtState::BootUp);
  EXPECT_EQ(boot.id, 0x703U);
  EXPECT_EQ(boot.len, 1);
  EXPECT_EQ(boot.data[0], 0x00);
  EXPECT_EQ(co::parse_heartbeat(boot)->state, co::NmtState::BootUp);
  CanFrame toggled = co::heartbeat_frame(9, co::NmtState::Operational);
  toggled.data[0] |= 0x80;  // toggle bit of node guarding is ignored
  EXPECT_EQ(co::parse_heartbeat(toggled)->state, co::NmtState::Operational);
  EXPECT_EQ(co::parse_heartbeat(toggled)->node, 9);
  CanFrame wrong = boot;
  wrong.data[0] = 0x06;
  EXPECT_FALSE(co::parse_heartbeat(wrong));
  wrong = boot;
  wrong.id = 0x700;
  EXPECT_FALSE(co::parse_heartbeat(wrong));
  wrong = boot;
  wrong.len = 2;
  EXPECT_FALSE(co::parse_heartbeat(wrong));
  wrong = boot;
  wrong.flags = CanFrame::kRtr;
  EXPECT_FALSE(co::parse_heartbeat(wrong));
}

TEST(Sync, FrameIsCobId80WithoutCounter) {
  const CanFrame f = co::SyncProducer::frame();
  EXPECT_EQ(f.id, 0x080U);
  EXPECT_EQ(f.len, 0);
}

TEST(Sync, RandomCallTimesNeverBurstAndNeverDrift) {
  std::mt19937 rng(0x5ca1eU);
  co::SyncProducer sync(4ms);
  Nanoseconds now{0};
  Nanoseconds last_sync{-1};
  int fired = 0;
  for (int i = 0; i < 20000; ++i) {
    now += Nanoseconds{static_cast<long>(rng() % 1'500'000)};
    if (sync.due(now)) {
      if (last_sync.count() >= 0) {
        EXPECT_GE(now - last_sync, 4ms - 1500us);
      }
      last_sync = now;
      ++fired;
    }
  }
  // Every 4 ms window with at least one call fires once: fired + skipped covers elapsed time.
  const auto windows = now / 4ms;
  EXPECT_NEAR(static_cast<double>(fired + static_cast<long>(sync.skipped())), static_cast<double>(windows), 2.0);
}

TEST(Sync, PeriodicCallsFireEveryPeriod) {
  co::SyncProducer sync(4ms);
  int fired = 0;
  for (int ms = 0; ms < 400; ++ms) fired += sync.due(Nanoseconds{std::chrono::milliseconds{ms}}) ? 1 : 0;
  EXPECT_EQ(fired, 100);
  EXPECT_EQ(sync.skipped(), 0U);
}

TEST(Heartbeat, ProducerOffAtZeroAndConsumerExpiresAfterTimeout) {
  co::HeartbeatProducer off(1, 0ms);
  EXPECT_FALSE(off.due(Nanoseconds{0}));
  co::HeartbeatProducer hb(1, 20ms);
  EXPECT_TRUE(hb.due(Nanoseconds{0}));
  EXPECT_FALSE(hb.due(Nanoseconds{19ms}));
  EXPECT_TRUE(hb.due(Nanoseconds{20ms}));
  EXPECT_EQ(hb.frame(co::NmtState::Operational).id, 0x701U);
  EXPECT_EQ(hb.frame(co::NmtState::Operational).data[0], 0x05);

  co::HeartbeatConsumer c(60ms);
  EXPECT_FALSE(c.expired(Nanoseconds{1s}));  // not armed
  c.arm(Nanoseconds{0});
  EXPECT_FALSE(c.expired(Nanoseconds{60ms}));
  EXPECT_TRUE(c.expired(Nanoseconds{61ms}));
  c.received(Nanoseconds{50ms}, co::NmtState::Operational);
  EXPECT_FALSE(c.expired(Nanoseconds{110ms}));
  EXPECT_TRUE(c.expired(Nanoseconds{111ms}));
  EXPECT_EQ(c.state(), co::NmtState::Operational);
}

TEST(Emcy, DecodesCodeRegisterAndVendorBytes) {
  CanFrame f = co::emcy_frame(4, 0x2310, 0x03);
  f.data[3] = 0xAB;
  f.data[7] = 0xCD;
  EXPECT_EQ(f.id, 0x084U);
  const auto m = co::parse_emcy(f);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->node, 4);
  EXPECT_EQ(m->error_code, 0x2310);
  EXPECT_EQ(m->error_register, 0x03);
  EXPECT_EQ(m->vendor[0], 0xAB);
  EXPECT_EQ(m->vendor[4], 0xCD);
  EXPECT_STREQ(co::describe_emcy(0x2310), "continuous over-current");
  // CiA 402's table (as FZI's EMCY_DS402.ini lists it): neither is a timeout nor an enable input.
  EXPECT_STREQ(co::describe_emcy(0x8700), "sync controller");
  EXPECT_STREQ(co::describe_emcy(0x5441), "contact 1 (manufacturer specific)");
  EXPECT_STREQ(co::describe_emcy(0x8130), "life guard or heartbeat error");
  EXPECT_STREQ(co::describe_emcy(0x4321), "temperature");
  EXPECT_STREQ(co::describe_emcy(0x0000), "error reset or no error");
  EXPECT_STREQ(co::emcy_category(0xFF01), "device specific");
  EXPECT_STREQ(co::emcy_category(0x8150), "communication");
  CanFrame sync = co::make_frame(0x080, 0);
  EXPECT_FALSE(co::parse_emcy(sync));  // SYNC shares 0x080 but is not an EMCY
  f.len = 7;
  EXPECT_FALSE(co::parse_emcy(f));
}

TEST(Cia402, StatuswordDecodeIgnoresUnrelatedBits) {
  const struct {
    std::uint16_t sw;
    Cia402State state;
  } table[] = {
      {0x0000, Cia402State::NotReadyToSwitchOn}, {0x0040, Cia402State::SwitchOnDisabled},
      {0x0021, Cia402State::ReadyToSwitchOn},    {0x0023, Cia402State::SwitchedOn},
      {0x0027, Cia402State::OperationEnabled},   {0x0007, Cia402State::QuickStopActive},
      {0x000F, Cia402State::FaultReactionActive}, {0x0008, Cia402State::Fault},
  };
  std::mt19937 rng(402U);
  for (const auto& row : table) {
    EXPECT_EQ(co::decode_statusword(row.sw), row.state) << std::hex << row.sw;
    EXPECT_EQ(co::decode_statusword(co::encode_statusword(row.state)), row.state);
    for (int i = 0; i < 200; ++i) {
      // Bits 4 (voltage), 7 (warning) and 8-15 never change the state; bit 5 matters only
      // where the profile says so.
      auto noise = static_cast<std::uint16_t>(rng() & 0xFF90U);
      if (row.state == Cia402State::SwitchOnDisabled || row.state == Cia402State::NotReadyToSwitchOn ||
          row.state == Cia402State::Fault || row.state == Cia402State::FaultReactionActive) {
        noise = static_cast<std::uint16_t>(noise | (rng() & 0x20U));
      }
      EXPECT_EQ(co::decode_statusword(static_cast<std::uint16_t>(row.sw | noise)), row.state)
          << std::hex << (row.sw | noise);
    }
  }
}

TEST(Cia402, ControlwordTransitionsFollowTheProfile) {
  using S = Cia402State;
  namespace cw = co::controlword;
  EXPECT_EQ(co::apply_controlword(S::SwitchOnDisabled, cw::kShutdown, 0), S::ReadyToSwitchOn);
  EXPECT_EQ(co::apply_controlword(S::ReadyToSwitchOn, cw::kSwitchOn, cw::kShutdown), S::SwitchedOn);
  EXPECT_EQ(co::apply_controlword(S::SwitchedOn, cw::kEnableOperation, cw::kSwitchOn), S::OperationEnabled);
  EXPECT_EQ(co::apply_controlword(S::OperationEnabled, cw::kDisableOperation, 0x0F), S::SwitchedOn);
  EXPECT_EQ(co::apply_controlword(S::OperationEnabled, cw::kShutdown, 0x0F), S::ReadyToSwitchOn);
  EXPECT_EQ(co::apply_controlword(S::OperationEnabled, cw::kQuickStop, 0x0F), S::QuickStopActive);
  EXPECT_EQ(co::apply_controlword(S::OperationEnabled, cw::kDisableVoltage, 0x0F), S::SwitchOnDisabled);
  EXPECT_EQ(co::apply_controlword(S::OperationEnabled, cw::kEnableOperation | cw::kHalt, 0x0F), S::OperationEnabled);
  EXPECT_EQ(co::apply_controlword(S::QuickStopActive, cw::kEnableOperation, 0x02), S::OperationEnabled);
  EXPECT_EQ(co::apply_controlword(S::SwitchedOn, cw::kQuickStop, 0x07), S::SwitchOnDisabled);
  // Fault reset acts only on the rising edge of bit 7.
  EXPECT_EQ(co::apply_controlword(S::Fault, cw::kFaultReset, 0x0000), S::SwitchOnDisabled);
  EXPECT_EQ(co::apply_controlword(S::Fault, cw::kFaultReset, cw::kFaultReset), S::Fault);
  EXPECT_EQ(co::apply_controlword(S::Fault, cw::kEnableOperation, 0), S::Fault);
  // Bit 7 set masks the other commands (it is a fault reset request, not a transition).
  EXPECT_EQ(co::apply_controlword(S::SwitchOnDisabled, 0x0086, 0x0000), S::SwitchOnDisabled);
}

TEST(Cia402, MasterWalkReachesOperationEnabledFromEveryState) {
  const Cia402State all[] = {Cia402State::NotReadyToSwitchOn, Cia402State::SwitchOnDisabled, Cia402State::ReadyToSwitchOn,
                             Cia402State::SwitchedOn,          Cia402State::OperationEnabled, Cia402State::QuickStopActive,
                             Cia402State::Fault};
  for (Cia402State start : all) {
    Cia402State s = start == Cia402State::NotReadyToSwitchOn ? Cia402State::SwitchOnDisabled : start;
    std::uint16_t previous = co::controlword::kShutdown;
    int steps = 0;
    for (; steps < 10 && s != Cia402State::OperationEnabled; ++steps) {
      const std::uint16_t cw = co::controlword_toward_enabled(s, previous);
      s = co::apply_controlword(s, cw, previous);
      previous = cw;
    }
    EXPECT_EQ(s, Cia402State::OperationEnabled) << co::to_string(start);
    EXPECT_LE(steps, 5) << co::to_string(start);
  }
  // In Fault the walk alternates so every other word is a rising edge of bit 7.
  EXPECT_EQ(co::controlword_toward_enabled(Cia402State::Fault, 0x0006), 0x0080);
  EXPECT_EQ(co::controlword_toward_enabled(Cia402State::Fault, 0x0080), 0x0000);
}

TEST(Units, VlScalingRoundsAndClampsAwayFromInt16Min) {
  EXPECT_EQ(co::velocity_to_vl(0.0).value().value, 0);
  EXPECT_EQ(co::velocity_to_vl(1.0).value().value, 32767);  // 57296 mdeg/s
  EXPECT_TRUE(co::velocity_to_vl(1.0).value().clamped);
  EXPECT_EQ(co::velocity_to_vl(-1.0).value().value, -32767);
  EXPECT_TRUE(co::velocity_to_vl(-1.0).value().clamped);
  EXPECT_EQ(co::velocity_to_vl(-1e9).value().value, -32767);
  EXPECT_EQ(co::velocity_to_vl(std::numeric_limits<double>::quiet_NaN()).error(), Error::NonFinite);
  EXPECT_EQ(co::velocity_to_vl(std::numeric_limits<float>::infinity()).error(), Error::NonFinite);
  const double one_deg_s = 3.14159265358979323846 / 180.0;
  EXPECT_EQ(co::velocity_to_vl(one_deg_s).value().value, 1000);
  EXPECT_FALSE(co::velocity_to_vl(one_deg_s).value().clamped);
}

TEST(Units, RandomVelocitiesRoundTripWithinHalfAMilliDegree) {
  std::mt19937 rng(0x11U);
  std::uniform_real_distribution<double> d(-0.7, 0.7);
  std::uniform_real_distribution<float> df(-0.7F, 0.7F);
  for (int i = 0; i < 10000; ++i) {
    const double v = d(rng);
    const auto r = co::velocity_to_vl(v).value();
    const double back = co::millidegrees_to_rad<double>(r.value);
    if (r.clamped) {
      EXPECT_GT(std::abs(v), 0.57);
      EXPECT_EQ(std::abs(r.value), 32767);
    } else {
      EXPECT_NEAR(back, v, 0.5 / co::kMilliDegreesPerRadian<double> + 1e-12);
    }
    const float vf = df(rng);
    const auto rf = co::velocity_to_vl(vf).value();
    if (!rf.clamped) {
      EXPECT_NEAR(co::millidegrees_to_rad<float>(rf.value), vf, 1e-5F);
    }
  }
}

TEST(Units, PositionScalingClampsToInt32) {
  EXPECT_EQ(co::position_to_millidegrees(1.0).value().value, 57296);
  EXPECT_EQ(co::position_to_millidegrees(1e6).value().value, std::numeric_limits<std::int32_t>::max());
  EXPECT_TRUE(co::position_to_millidegrees(1e6).value().clamped);
  EXPECT_EQ(co::position_to_millidegrees(-1e6).value().value, std::numeric_limits<std::int32_t>::min());
  EXPECT_EQ(co::position_to_millidegrees(std::nan("")).error(), Error::NonFinite);
  EXPECT_NEAR(co::millidegrees_to_rad<double>(180000), 3.14159265358979323846, 1e-12);
}

TEST(BusLoad, FrameBitsMatchTheClassicFormula) {
  EXPECT_EQ(co::can_frame_bits(0, false), 47U);
  EXPECT_EQ(co::can_frame_bits(8, false), 111U);
  EXPECT_EQ(co::can_frame_bits(0, true), 55U);
  EXPECT_EQ(co::can_frame_bits(8, true), 135U);
}

TEST(BusLoad, SevenNodesAtOneKilohertzDoNotFitEvenAtOneMegabit) {
  co::BusTraffic t;
  t.cycle = 1ms;
  t.rpdo_bytes[0] = 8;
  t.tpdo_bytes[0] = 8;
  t.tpdo_bytes[1] = 0;
  t.heartbeat = 0ms;
  const auto load = co::compute_bus_load(t);
  ASSERT_TRUE(load.ok());
  EXPECT_NEAR(load.value().worst_case, 1.945, 1e-9);  // the 194 %
  EXPECT_NEAR(load.value().nominal, 1.601, 1e-9);
  EXPECT_EQ(co::check_bus_load(t, 0.8).error(), Error::CapacityExceeded);
  t.cycle = 4ms;
  EXPECT_TRUE(co::check_bus_load(t, 0.8).ok());
}

TEST(BusLoad, SpbMappingAtFourMillisecondsFits) {
  co::BusTraffic t;  // defaults: 7 nodes, 1 Mbit/s, 4 ms, RPDO 8 + TPDO 3 + 8, heartbeats 100 ms
  t.heartbeat = 20ms;
  const auto load = co::check_bus_load(t, 0.8);
  ASSERT_TRUE(load.ok());
  EXPECT_EQ(load.value().bits_per_cycle_worst, 55U + 7U * (135U + 85U + 135U));
  EXPECT_NEAR(load.value().worst_case, (2540.0 + 8.0 * 65.0 * 4.0 / 20.0) / 4000.0, 1e-9);
  t.cycle = 2ms;
  EXPECT_EQ(co::check_bus_load(t, 0.8).error(), Error::CapacityExceeded);
  t.bitrate = 0;
  EXPECT_EQ(co::compute_bus_load(t).error(), Error::InvalidArgument);
  t.bitrate = 500'000;
  t.rpdo_bytes[0] = 9;
  EXPECT_EQ(co::compute_bus_load(t).error(), Error::InvalidArgument);
  EXPECT_EQ(co::check_bus_load(co::BusTraffic{}, 1.5).error(), Error::InvalidArgument);
}

TEST(CanopenConfig, ValidationRefusesOverloadedAndInconsistentConfigurations) {
  auto c = co::consecutive_nodes<7>(3);
  EXPECT_TRUE(co::validate(c).ok());
  c.exchange_period = 1ms;
  EXPECT_EQ(co::validate(c).error(), Error::CapacityExceeded);
  c = co::consecutive_nodes<7>(3);
  c.bitrate = 500'000;
  EXPECT_EQ(co::validate(c).error(), Error::CapacityExceeded);
  c = co::consecutive_nodes<7>(3);
  c.node_ids[4] = 3;
  EXPECT_EQ(co::validate(c), spb::Status(Error::InvalidArgument, 4));
  c = co::consecutive_nodes<7>(3);
  c.node_ids[0] = 1;  // the master's own id
  EXPECT_EQ(co::validate(c), spb::Status(Error::InvalidArgument, 0));
  c = co::consecutive_nodes<7>(3);
  c.master_heartbeat = 100ms;  // slower than the drives' 60 ms consumer timeout
  EXPECT_EQ(co::validate(c).error(), Error::InvalidArgument);
  c = co::consecutive_nodes<7>(3);
  c.node_ids[6] = 0;
  EXPECT_EQ(co::validate(c).index(), 6);
}

}  // namespace
