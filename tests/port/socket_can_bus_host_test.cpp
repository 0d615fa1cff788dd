// What of the SocketCAN port runs on a host kernel without CAN: the wire codec, error-frame
// interpretation, filter translation, receive-time conversion, transmit backlog, and the open()
// errors that come before any CAN socket exists (EAFNOSUPPORT on this kernel, bad arguments).
// Socket-level behaviour is tested in tests/hil inside the VM.

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <random>
#include <string>

#include "spb/port/linux/can_wire.hpp"
#include "spb/port/linux/socket_can_bus.hpp"
#include "hil/random_can_frame.hpp"

namespace {

using spb::Error;
using spb::hal::BusState;
using spb::hal::BusStatus;
using spb::hal::CanFrame;
using spb::hal::Nanoseconds;
namespace lx = spb::port::linux_;
namespace wire = spb::port::linux_::wire;
using spb::test::random_frame;
using spb::test::same_frame;

CanFrame error_frame(std::uint32_t classes, std::uint8_t controller = 0, std::uint8_t tx = 0,
                     std::uint8_t rx = 0) {
  CanFrame f;
  f.id = classes;
  f.len = 8;
  f.data[1] = controller;
  f.data[6] = tx;
  f.data[7] = rx;
  return f;
}

TEST(CanWire, EncodeDecodeRoundTripsRandomFrames) {
  std::mt19937 rng(20261214);
  for (int i = 0; i < 20000; ++i) {
    const CanFrame f = random_frame(rng, true);
    lx::WireBuffer buffer;
    const auto size = lx::encode_frame(f, true, buffer);
    ASSERT_TRUE(size.ok()) << i;
    EXPECT_EQ(size.value(), f.fd() ? wire::kFdMtu : wire::kClassicMtu);
    CanFrame back;
    back.timestamp = Nanoseconds{42};
    const auto kind = lx::decode_frame(buffer.data(), size.value(), back);
    ASSERT_TRUE(kind.ok()) << i;
    EXPECT_EQ(kind.value(), lx::WireKind::Data);
    EXPECT_TRUE(same_frame(f, back)) << i << " id " << f.id;
    EXPECT_EQ(back.timestamp, Nanoseconds{0});
  }
}

TEST(CanWire, EncodePutsKernelLayout) {
  CanFrame f;
  f.id = 0x1ABCDEF;
  f.flags = CanFrame::kExtended;
  f.len = 3;
  f.data = {0xA1, 0xB2, 0xC3, 0xD4};
  lx::WireBuffer buffer;
  ASSERT_TRUE(lx::encode_frame(f, false, buffer).ok());
  std::uint32_t can_id = 0;
  std::memcpy(&can_id, buffer.data(), 4);
  EXPECT_EQ(can_id, 0x1ABCDEFU | wire::kEffFlag);
  EXPECT_EQ(buffer[4], 3);
  EXPECT_EQ(buffer[8], 0xA1);
  EXPECT_EQ(buffer[10], 0xC3);
  EXPECT_EQ(buffer[11], 0) << "bytes past len are zero, never left over";
}

TEST(CanWire, EncodeRejectsInvalidFrames) {
  lx::WireBuffer buffer;
  auto check = [&](CanFrame f, bool fd_enabled, Error expected) {
    const auto r = lx::encode_frame(f, fd_enabled, buffer);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error(), expected);
  };
  CanFrame f;
  f.id = 0x800;
  check(f, true, Error::InvalidArgument);
  f.id = 0x2000'0000;
  f.flags = CanFrame::kExtended;
  check(f, true, Error::InvalidArgument);
  f = CanFrame{};
  f.len = 9;
  check(f, true, Error::InvalidArgument);
  f.flags = CanFrame::kFd;
  f.len = 13;
  check(f, true, Error::InvalidArgument);
  f.len = 65;
  check(f, true, Error::InvalidArgument);
  f.len = 8;
  f.flags = CanFrame::kFd | CanFrame::kRtr;
  check(f, true, Error::InvalidArgument);
  f.flags = CanFrame::kBrs;
  check(f, true, Error::InvalidArgument);
  f.flags = 0x80;
  check(f, true, Error::InvalidArgument);
  f.flags = CanFrame::kFd;
  f.len = 12;
  check(f, false, Error::NotSupported);
}

TEST(CanWire, DecodeRejectsMalformedBuffers) {
  lx::WireBuffer buffer{};
  CanFrame f;
  for (std::size_t size : {0UL, 8UL, 15UL, 17UL, 71UL, 73UL}) {
    const auto r = lx::decode_frame(buffer.data(), size, f);
    ASSERT_FALSE(r.ok()) << size;
    EXPECT_EQ(r.error(), Error::ProtocolError);
  }
  EXPECT_FALSE(lx::decode_frame(nullptr, 16, f).ok());
  auto with = [&](std::uint32_t can_id, std::uint8_t len) {
    buffer.fill(0);
    std::memcpy(buffer.data(), &can_id, 4);
    buffer[4] = len;
  };
  with(0x800, 1);
  EXPECT_FALSE(lx::decode_frame(buffer.data(), 16, f).ok()) << "11-bit id with bit 11 set";
  with(0x100, 9);
  EXPECT_FALSE(lx::decode_frame(buffer.data(), 16, f).ok()) << "classic len 9";
  with(0x100, 9);
  EXPECT_FALSE(lx::decode_frame(buffer.data(), 72, f).ok()) << "FD len 9";
  with(0x100 | wire::kRtrFlag, 8);
  EXPECT_FALSE(lx::decode_frame(buffer.data(), 72, f).ok()) << "RTR in FD";
}

TEST(CanWire, DecodeOfRandomBytesIsTotalAndWithinRange) {
  std::mt19937 rng(7);
  lx::WireBuffer buffer;
  int data = 0;
  int errors = 0;
  for (int i = 0; i < 20000; ++i) {
    for (auto& b : buffer) {
      b = static_cast<std::uint8_t>(rng());
    }
    buffer[4] = static_cast<std::uint8_t>(buffer[4] % 80);
    const std::size_t size = rng() % 2 == 0 ? wire::kClassicMtu : wire::kFdMtu;
    CanFrame f;
    const auto kind = lx::decode_frame(buffer.data(), size, f);
    if (!kind.ok()) {
      EXPECT_EQ(kind.error(), Error::ProtocolError);
      continue;
    }
    if (kind.value() == lx::WireKind::Error) {
      ++errors;
      EXPECT_LE(f.len, 8);
      (void)lx::decode_error_frame(f);
      continue;
    }
    ++data;
    EXPECT_LE(f.id, f.extended() ? wire::kEffMask : wire::kSffMask);
    EXPECT_TRUE(f.fd() ? lx::valid_fd_length(f.len) : f.len <= 8);
    lx::WireBuffer again;
    ASSERT_TRUE(lx::encode_frame(f, true, again).ok()) << "every decoded frame is sendable";
  }
  EXPECT_GT(data, 300);
  EXPECT_GT(errors, 1000);
}

TEST(CanWire, ErrorFrameStatesAndCounters) {
  BusStatus s;
  auto apply = [&](const CanFrame& f) { return lx::apply_error_report(lx::decode_error_frame(f), s); };

  EXPECT_EQ(apply(error_frame(wire::kErrCrtl | wire::kErrCnt, wire::kCrtlTxWarning, 97, 3)),
            lx::BusEvent::None);
  EXPECT_EQ(s.state, BusState::ErrorWarning);
  EXPECT_EQ(s.tx_error_counter, 97);
  EXPECT_EQ(s.rx_error_counter, 3);
  EXPECT_EQ(s.controller_problems, 1U);

  apply(error_frame(wire::kErrCrtl, wire::kCrtlRxPassive, 0, 130));
  EXPECT_EQ(s.state, BusState::ErrorPassive);
  EXPECT_EQ(s.rx_error_counter, 130);

  EXPECT_EQ(apply(error_frame(wire::kErrBusOff)), lx::BusEvent::EnteredBusOff);
  EXPECT_EQ(s.state, BusState::BusOff);
  EXPECT_EQ(s.bus_off_count, 1U);
  EXPECT_EQ(apply(error_frame(wire::kErrBusOff)), lx::BusEvent::None) << "no double count";
  EXPECT_EQ(s.bus_off_count, 1U);
  apply(error_frame(wire::kErrCrtl, wire::kCrtlActive));
  EXPECT_EQ(s.state, BusState::BusOff) << "bus-off holds until a restart";

  EXPECT_EQ(apply(error_frame(wire::kErrRestarted)), lx::BusEvent::Restarted);
  EXPECT_EQ(s.state, BusState::ErrorActive);
  EXPECT_EQ(s.restart_count, 1U);

  apply(error_frame(wire::kErrCrtl, wire::kCrtlRxOverflow));
  EXPECT_EQ(s.rx_overflows, 1U);
  EXPECT_EQ(s.state, BusState::ErrorActive) << "an overflow is not a state change";
  apply(error_frame(wire::kErrCrtl, wire::kCrtlTxPassive | wire::kCrtlRxWarning));
  EXPECT_EQ(s.state, BusState::ErrorPassive) << "the worse of two reports wins";
  apply(error_frame(wire::kErrCrtl, wire::kCrtlActive));
  EXPECT_EQ(s.state, BusState::ErrorActive);
  apply(error_frame(wire::kErrAck | wire::kErrLostArb | wire::kErrProt));
  EXPECT_EQ(s.state, BusState::ErrorActive) << "bus errors without state leave it";
  EXPECT_EQ(s.controller_problems, 6U);
}

TEST(CanWire, RandomErrorSequencesKeepBusOffUntilRestart) {
  std::mt19937 rng(99);
  for (int run = 0; run < 200; ++run) {
    BusStatus s;
    bool off = false;
    std::uint32_t entries = 0;
    std::uint32_t restarts = 0;
    for (int i = 0; i < 50; ++i) {
      CanFrame f = error_frame(static_cast<std::uint32_t>(rng()) & 0x3FF,
                               static_cast<std::uint8_t>(rng()), static_cast<std::uint8_t>(rng()),
                               static_cast<std::uint8_t>(rng()));
      const auto report = lx::decode_error_frame(f);
      const auto event = lx::apply_error_report(report, s);
      if (report.restarted()) {
        off = false;
        ++restarts;
      }
      if (report.bus_off()) {
        if (!off) {
          ++entries;
          EXPECT_EQ(event, lx::BusEvent::EnteredBusOff);
        }
        off = true;
      }
      ASSERT_EQ(s.state == BusState::BusOff, off);
      ASSERT_EQ(s.bus_off_count, entries);
      ASSERT_EQ(s.restart_count, restarts);
    }
  }
}

TEST(CanWire, KernelFilterAgreesWithDocumentedFilter) {
  std::mt19937 rng(3);
  int accepted = 0;
  for (int i = 0; i < 50000; ++i) {
    lx::CanFilter filter;
    filter.extended = rng() % 2 == 0;
    const std::uint32_t limit = filter.extended ? wire::kEffMask : wire::kSffMask;
    filter.id = static_cast<std::uint32_t>(rng()) & limit;
    filter.mask = rng() % 4 == 0 ? limit : (static_cast<std::uint32_t>(rng()) & limit);
    filter.rtr = static_cast<lx::RtrMatch>(rng() % 3);
    CanFrame frame = random_frame(rng, true);
    if (rng() % 2 == 0) {
      frame.id = (filter.id & filter.mask) | (frame.id & ~filter.mask & limit);
      frame.flags = static_cast<std::uint8_t>((frame.flags & ~CanFrame::kExtended) |
                                              (filter.extended ? CanFrame::kExtended : 0));
      frame.id &= frame.extended() ? wire::kEffMask : wire::kSffMask;
    }
    const auto k = lx::to_kernel_filter(filter);
    ASSERT_TRUE(k.ok());
    const bool documented = lx::filter_accepts(filter, frame);
    accepted += documented ? 1 : 0;
    ASSERT_EQ(lx::kernel_filter_matches(k.value(), lx::wire_can_id(frame)), documented)
        << "filter id " << filter.id << " mask " << filter.mask << " frame " << frame.id;
  }
  EXPECT_GT(accepted, 5000);
}

TEST(CanWire, FilterRejectsOutOfRangeAndNeverAliasesFormats) {
  lx::CanFilter f;
  f.id = 0x800;
  EXPECT_EQ(lx::to_kernel_filter(f).error(), Error::InvalidArgument);
  f.id = 0x123;
  f.mask = 0x1000;
  EXPECT_EQ(lx::to_kernel_filter(f).error(), Error::InvalidArgument);
  f.mask = wire::kSffMask;
  const auto k = lx::to_kernel_filter(f);
  ASSERT_TRUE(k.ok());
  EXPECT_TRUE(lx::kernel_filter_matches(k.value(), 0x123));
  EXPECT_FALSE(lx::kernel_filter_matches(k.value(), 0x123 | wire::kEffFlag));
  EXPECT_TRUE(lx::kernel_filter_matches(k.value(), 0x123 | wire::kRtrFlag));
  f.rtr = lx::RtrMatch::DataOnly;
  EXPECT_FALSE(lx::kernel_filter_matches(lx::to_kernel_filter(f).value(), 0x123 | wire::kRtrFlag));
}

TEST(CanWire, ReceiveTimeIsMonotonicAndNeverInTheFuture) {
  std::mt19937_64 rng(11);
  Nanoseconds mono{1'000'000};
  Nanoseconds real{1'700'000'000'000'000'000};
  Nanoseconds previous{0};
  for (int i = 0; i < 20000; ++i) {
    const auto step = Nanoseconds{static_cast<std::int64_t>(rng() % 2'000'000)};
    mono += step;
    real += step;
    if (rng() % 50 == 0) {
      real += Nanoseconds{static_cast<std::int64_t>(rng() % 4'000'000'000) - 2'000'000'000};
    }
    const auto age = Nanoseconds{static_cast<std::int64_t>(rng() % 500'000)};
    const auto t = lx::monotonic_receive_time(mono, real, real - age, previous);
    ASSERT_GE(t, previous);
    ASSERT_LE(t, mono);
    if (mono - age >= previous) {
      ASSERT_EQ(t, mono - age) << "a consistent stamp converts exactly";
    }
    previous = t;
  }
  const Nanoseconds big{std::numeric_limits<std::int64_t>::max()};
  const auto t = lx::monotonic_receive_time(Nanoseconds{5}, big, -big, Nanoseconds{3});
  EXPECT_EQ(t, Nanoseconds{3}) << "extreme stamps saturate instead of overflowing";
  EXPECT_EQ(lx::monotonic_receive_time(Nanoseconds{5}, Nanoseconds{0}, big, Nanoseconds{0}),
            Nanoseconds{5}) << "a stamp in the future counts as now";
}

TEST(TxBacklog, NewerSetpointReplacesOlderAndGoesLast) {
  lx::TxBacklog b;
  CanFrame a;
  a.id = 0x201;
  a.len = 1;
  a.data[0] = 1;
  CanFrame c = a;
  c.id = 0x202;
  EXPECT_EQ(b.push(a, Nanoseconds{0}), 0U);
  EXPECT_EQ(b.push(c, Nanoseconds{0}), 0U);
  a.data[0] = 2;
  EXPECT_EQ(b.push(a, Nanoseconds{1}), 1U) << "the stale setpoint for 0x201 is dropped";
  ASSERT_EQ(b.size(), 2U);
  EXPECT_EQ(b.front().id, 0x202U);
  b.pop_front();
  EXPECT_EQ(b.front().data[0], 2) << "only the newest value is ever sent";
  CanFrame ext = a;
  ext.flags = CanFrame::kExtended;
  EXPECT_EQ(b.push(ext, Nanoseconds{1}), 0U) << "29-bit 0x201 is another message";
  EXPECT_EQ(b.clear(), 2U);
  EXPECT_TRUE(b.empty());
}

TEST(TxBacklog, CommandsSharingAnIdentifierAreAllKeptInOrder) {
  // CiA 301 NMT: one identifier (0x000) for every node, the node in byte 1. The hand-back at
  // exit sends seven of them at once; a full txqueue must not turn them into one.
  lx::TxBacklog b;
  for (std::uint8_t node = 3; node <= 9; ++node) {
    CanFrame nmt;
    nmt.len = 2;
    nmt.data[0] = 0x82;
    nmt.data[1] = node;
    EXPECT_EQ(b.push(nmt, Nanoseconds{node}, true), 0U) << "node " << int{node};
  }
  ASSERT_EQ(b.size(), 7U);
  EXPECT_EQ(b.expire(Nanoseconds{1'000'000'000}, Nanoseconds{2'000'000}), 0U) << "a command does not go stale";
  for (std::uint8_t node = 3; node <= 9; ++node) {
    EXPECT_EQ(b.front().data[1], node);
    b.pop_front();
  }
}

TEST(TxBacklog, AFullBacklogDropsASetpointBeforeACommand) {
  lx::TxBacklog b;
  CanFrame command;
  command.len = 2;
  for (std::size_t i = 0; i + 1 < lx::TxBacklog::kCapacity; ++i) EXPECT_EQ(b.push(command, Nanoseconds{0}, true), 0U);
  CanFrame setpoint;
  setpoint.id = 0x203;
  EXPECT_EQ(b.push(setpoint, Nanoseconds{1}), 0U);
  EXPECT_EQ(b.push(command, Nanoseconds{2}, true), 1U);  // full: the set-point goes
  std::size_t commands = 0;
  while (!b.empty()) {
    commands += b.front().id == 0 ? 1U : 0U;
    b.pop_front();
  }
  EXPECT_EQ(commands, lx::TxBacklog::kCapacity);
}

TEST(TxBacklog, RandomOperationsConserveFrames) {
  std::mt19937 rng(5);
  lx::TxBacklog b;
  std::uint64_t pushed = 0;
  std::uint64_t written = 0;
  std::uint64_t dropped = 0;
  Nanoseconds now{0};
  for (int i = 0; i < 100000; ++i) {
    now += Nanoseconds{static_cast<std::int64_t>(rng() % 300'000)};
    switch (rng() % 8) {
      case 0: dropped += b.expire(now, Nanoseconds{2'000'000}); break;
      case 1:
        if (!b.empty()) {
          b.pop_front();
          ++written;
        }
        break;
      case 2:
        if (rng() % 100 == 0) {
          dropped += b.clear();
        }
        break;
      default: {
        CanFrame f;
        f.id = static_cast<std::uint32_t>(rng() % 40);
        dropped += b.push(f, now, f.id == 0);  // identifier 0 as a command (NMT)
        ++pushed;
      }
    }
    ASSERT_LE(b.size(), lx::TxBacklog::kCapacity);
    ASSERT_EQ(pushed, written + dropped + b.size());
    if (i % 500 == 0) {
      lx::TxBacklog copy = b;
      std::array<bool, 40> seen{};
      while (!copy.empty()) {
        ASSERT_TRUE(copy.front().id == 0 || !seen[copy.front().id]) << "one set-point per identifier";
        seen[copy.front().id] = true;
        copy.pop_front();
      }
    }
  }
  EXPECT_GT(dropped, 100U);
  EXPECT_GT(written, 1000U);
}

bool host_has_socketcan() {
  const int s = socket(AF_CAN, SOCK_RAW, 1);
  const int e = errno;
  if (s >= 0) {
    close(s);
    return true;
  }
  return e != EAFNOSUPPORT;
}

TEST(SocketCanBusHost, KernelWithoutCanSaysSo) {
  if (host_has_socketcan()) {
    GTEST_SKIP() << "this kernel has SocketCAN; the EAFNOSUPPORT path cannot be reached here";
  }
  lx::SocketCanBus bus;
  lx::SocketCanConfig config;
  config.interface = "can0";
  const spb::Status s = bus.open(config);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error(), Error::NotSupported);
  EXPECT_NE(std::string(bus.error_message()).find("kernel lacks SocketCAN"), std::string::npos)
      << bus.error_message();
  EXPECT_NE(std::string(bus.error_message()).find("EAFNOSUPPORT"), std::string::npos);
  EXPECT_FALSE(bus.is_open());
}

TEST(SocketCanBusHost, BadArgumentsAreRejectedBeforeAnySocket) {
  lx::SocketCanBus bus;
  lx::SocketCanConfig config;
  config.interface = "";
  EXPECT_EQ(bus.open(config).error(), Error::InvalidArgument);
  EXPECT_NE(std::string(bus.error_message()).find("1 to 15"), std::string::npos);
  config.interface = nullptr;
  EXPECT_EQ(bus.open(config).error(), Error::InvalidArgument);
  config.interface = "a_name_far_too_long";
  EXPECT_EQ(bus.open(config).error(), Error::InvalidArgument);
  config.interface = "vcan0";
  config.filter_count = lx::SocketCanConfig::kMaxFilters + 1;
  EXPECT_EQ(bus.open(config).error(), Error::InvalidArgument);
  config.filter_count = 1;
  config.filters[0].id = 0x900;
  EXPECT_EQ(bus.open(config).error(), Error::InvalidArgument);
  EXPECT_NE(std::string(bus.error_message()).find("filter 0"), std::string::npos);
}

TEST(SocketCanBusHost, ClosedBusFailsEveryCall) {
  lx::SocketCanBus bus;
  spb::hal::CanBus& port = bus;
  CanFrame f;
  EXPECT_EQ(port.send(f).error(), Error::IoError);
  EXPECT_EQ(port.receive(f).error(), Error::IoError);
  EXPECT_EQ(bus.flush().error(), Error::IoError);
  EXPECT_EQ(port.status().state, BusState::ErrorActive);
  EXPECT_STREQ(bus.error_message(), "");
  bus.close();
}

}  // namespace
