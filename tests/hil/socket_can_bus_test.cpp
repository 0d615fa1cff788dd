// SocketCanBus on the kernel's real CAN stack (inside the test VM: vcan0, vcan1 and two
// emulated SJA1000 controllers can0/can1 on one emulated bus). Behaviour only, never timing.

#include <gtest/gtest.h>
#include <sched.h>
#include <time.h>

#include <array>
#include <atomic>
#include <thread>
#include <cstdlib>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "hil/hil_support.hpp"
#include "hil/random_can_frame.hpp"
#include "spb/port/linux/socket_can_bus.hpp"

namespace {

using spb::Error;
using spb::hal::BusState;
using spb::hal::CanFrame;
using spb::hal::Nanoseconds;
using spb::port::linux_::CanFilter;
using spb::port::linux_::RtrMatch;
using spb::port::linux_::SocketCanBus;
using spb::port::linux_::SocketCanConfig;
using spb::test::random_frame;
using spb::test::receive_within;
using spb::test::same_frame;

Nanoseconds monotonic_now() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return Nanoseconds{static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec};
}

SocketCanConfig config_for(const char* name, bool fd = false) {
  SocketCanConfig c;
  c.interface = name;
  c.fd = fd;
  return c;
}

class Vcan : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!spb::test::has_interface("vcan0")) {
      GTEST_SKIP() << "no vcan0: run through scripts/vm/hil-run";
    }
  }
};

TEST_F(Vcan, RandomFramesRoundTripExactlyWithMonotonicTimestamps) {
  SocketCanBus a;
  SocketCanBus b;
  SocketCanBus classic;
  ASSERT_TRUE(a.open(config_for("vcan0", true)).ok()) << a.error_message();
  ASSERT_TRUE(b.open(config_for("vcan0", true)).ok()) << b.error_message();
  ASSERT_TRUE(classic.open(config_for("vcan0", false)).ok()) << classic.error_message();
  spb::hal::CanBus& sender = a;
  std::mt19937 rng(601);
  std::vector<CanFrame> classic_sent;
  Nanoseconds previous{0};
  for (int i = 0; i < 400; ++i) {
    const CanFrame f = random_frame(rng, true);
    const Nanoseconds before = monotonic_now();
    ASSERT_TRUE(sender.send(f).ok()) << i;
    if (!f.fd()) {
      classic_sent.push_back(f);
    }
    CanFrame got;
    ASSERT_TRUE(receive_within(b, got)) << "frame " << i << " never arrived";
    EXPECT_TRUE(same_frame(f, got)) << i << ": sent id " << f.id << " got " << got.id;
    EXPECT_GE(got.timestamp, previous);
    EXPECT_GE(got.timestamp + Nanoseconds{1'000'000}, before) << "stamped before it was sent";
    EXPECT_LE(got.timestamp, monotonic_now());
    previous = got.timestamp;
  }
  for (const CanFrame& f : classic_sent) {
    CanFrame got;
    ASSERT_TRUE(receive_within(classic, got));
    EXPECT_TRUE(same_frame(f, got));
  }
  CanFrame extra;
  EXPECT_FALSE(receive_within(classic, extra, nullptr, std::chrono::milliseconds(50)))
      << "a classic socket never sees FD frames";
  EXPECT_EQ(b.counters().rx_frames, 400U);
  EXPECT_EQ(a.counters().tx_written, 400U);
  EXPECT_EQ(a.status().tx_dropped, 0U);

  spb::hal::CanBus& classic_port = classic;
  CanFrame fd_frame;
  fd_frame.flags = CanFrame::kFd;
  fd_frame.len = 12;
  EXPECT_EQ(classic_port.send(fd_frame).error(), Error::NotSupported);
}

TEST_F(Vcan, KernelFiltersPassExactlyWhatTheyDescribe) {
  std::mt19937 rng(602);
  int passed_total = 0;
  for (int round = 0; round < 20; ++round) {
    SocketCanConfig config = config_for("vcan0", true);
    config.filter_count = 1 + rng() % 4;
    for (std::size_t k = 0; k < config.filter_count; ++k) {
      CanFilter& f = config.filters[k];
      f.extended = rng() % 2 == 0;
      const std::uint32_t limit = f.extended ? 0x1FFFFFFFU : 0x7FFU;
      f.id = static_cast<std::uint32_t>(rng()) & limit;
      f.mask = limit & ~(static_cast<std::uint32_t>(rng()) & (f.extended ? 0xFFU : 0x7U));
      f.rtr = static_cast<RtrMatch>(rng() % 3);
    }
    SocketCanBus receiver;
    SocketCanBus sender;
    ASSERT_TRUE(receiver.open(config).ok()) << receiver.error_message();
    ASSERT_TRUE(sender.open(config_for("vcan0", true)).ok());
    std::vector<CanFrame> expected;
    for (int i = 0; i < 150; ++i) {
      CanFrame frame = random_frame(rng, true);
      if (rng() % 2 == 0) {
        const CanFilter& f = config.filters[rng() % config.filter_count];
        frame.flags = static_cast<std::uint8_t>((frame.flags & ~CanFrame::kExtended) |
                                                (f.extended ? CanFrame::kExtended : 0));
        frame.id = (f.id & f.mask) | (static_cast<std::uint32_t>(rng()) & ~f.mask &
                                      (f.extended ? 0x1FFFFFFFU : 0x7FFU));
      }
      spb::hal::CanBus& port = sender;
      ASSERT_TRUE(port.send(frame).ok());
      for (std::size_t k = 0; k < config.filter_count; ++k) {
        if (spb::port::linux_::filter_accepts(config.filters[k], frame)) {
          expected.push_back(frame);
          break;
        }
      }
    }
    for (std::size_t i = 0; i < expected.size(); ++i) {
      CanFrame got;
      ASSERT_TRUE(receive_within(receiver, got)) << "round " << round << " frame " << i;
      ASSERT_TRUE(same_frame(expected[i], got)) << "round " << round << " frame " << i;
    }
    CanFrame extra;
    EXPECT_FALSE(receive_within(receiver, extra, nullptr, std::chrono::milliseconds(20)))
        << "round " << round << ": the kernel passed a frame no filter describes, id " << extra.id;
    passed_total += static_cast<int>(expected.size());
  }
  EXPECT_GT(passed_total, 500);
}

TEST_F(Vcan, OwnFramesComeBackAsConfirmationOnlyWhenAsked) {
  SocketCanConfig confirming = config_for("vcan0");
  confirming.confirm_transmit = true;
  SocketCanBus bus;
  SocketCanBus plain;
  SocketCanBus peer;
  ASSERT_TRUE(bus.open(confirming).ok());
  ASSERT_TRUE(plain.open(config_for("vcan0")).ok());
  ASSERT_TRUE(peer.open(config_for("vcan0")).ok());
  spb::hal::CanBus& port = bus;
  spb::hal::CanBus& plain_port = plain;
  CanFrame f;
  f.len = 2;
  for (std::uint8_t i = 0; i < 50; ++i) {
    f.data[0] = i;
    f.id = 0x181;
    ASSERT_TRUE(port.send(f).ok());
    f.id = 0x182;
    ASSERT_TRUE(plain_port.send(f).ok());
  }
  CanFrame from_peer;
  from_peer.id = 0x701;
  from_peer.len = 1;
  spb::hal::CanBus& peer_port = peer;
  ASSERT_TRUE(peer_port.send(from_peer).ok());
  std::map<std::uint32_t, int> bus_got;
  std::map<std::uint32_t, int> plain_got;
  CanFrame got;
  while (receive_within(bus, got, nullptr, std::chrono::milliseconds(100))) {
    ++bus_got[got.id];
  }
  while (receive_within(plain, got, nullptr, std::chrono::milliseconds(100))) {
    ++plain_got[got.id];
  }
  EXPECT_EQ(bus_got, (std::map<std::uint32_t, int>{{0x182, 50}, {0x701, 1}}))
      << "own frames are confirmations, never received frames";
  EXPECT_EQ(bus.counters().tx_confirmed, 50U);
  EXPECT_EQ(bus.last_confirmed().id, 0x181U);
  EXPECT_EQ(bus.last_confirmed().data[0], 49);
  EXPECT_GT(bus.last_confirmed().timestamp, Nanoseconds{0});
  EXPECT_EQ(plain_got, (std::map<std::uint32_t, int>{{0x181, 50}, {0x701, 1}}));
  EXPECT_EQ(plain.counters().tx_confirmed, 0U) << "no confirmation unless asked";
}

TEST_F(Vcan, ReceiveQueueOverflowIsCounted) {
  const std::uint64_t drops_before = spb::test::softnet_drops();
  SocketCanConfig small = config_for("vcan0");
  small.receive_buffer_bytes = 1;
  SocketCanBus receiver;
  SocketCanBus sender;
  ASSERT_TRUE(receiver.open(small).ok());
  ASSERT_TRUE(sender.open(config_for("vcan0")).ok());
  spb::hal::CanBus& port = sender;
  constexpr std::uint32_t kSent = 3000;
  CanFrame f;
  f.id = 0x123;
  f.len = 8;
  for (std::uint32_t i = 0; i < kSent; ++i) {
    ASSERT_TRUE(port.send(f).ok());
  }
  std::uint32_t received = 0;
  CanFrame got;
  while (receive_within(receiver, got, nullptr, std::chrono::milliseconds(100))) {
    ++received;
  }
  f.id = 0x124;
  ASSERT_TRUE(port.send(f).ok()) << "the kernel reports drops on the next frame queued";
  ASSERT_TRUE(receive_within(receiver, got));
  EXPECT_EQ(got.id, 0x124U);
  const auto s = receiver.status();
  EXPECT_GT(received, 0U);
  EXPECT_GT(s.rx_overflows, 0U) << "a 3000-frame burst into the smallest buffer must overflow";
  // A busy VM also drops some of the burst in the kernel's input backlog, before any socket
  // (a run of the hil label beside a build lost 103): counted there, not by the socket.
  const auto kernel_drops = spb::test::softnet_drops() - drops_before;
  EXPECT_EQ(received + s.rx_overflows + kernel_drops, kSent)
      << "every frame is received or counted lost (socket or kernel input backlog)";
}

TEST_F(Vcan, ErrorFramesDriveBusStateAndBusOffSendsNothingStale) {
  SocketCanBus bus;
  SocketCanBus monitor;
  SocketCanConfig deaf = config_for("vcan0");
  deaf.error_classes = 0;
  SocketCanBus ignoring;
  ASSERT_TRUE(bus.open(config_for("vcan0")).ok());
  ASSERT_TRUE(monitor.open(config_for("vcan0")).ok());
  ASSERT_TRUE(ignoring.open(deaf).ok());
  const int injector = spb::test::open_raw_peer("vcan0");
  ASSERT_GE(injector, 0);
  spb::hal::CanBus& port = bus;
  CanFrame got;

  ASSERT_TRUE(spb::test::inject_error(injector, CAN_ERR_CRTL | CAN_ERR_CNT, CAN_ERR_CRTL_TX_WARNING,
                                      100, 5));
  EXPECT_FALSE(receive_within(bus, got, nullptr, std::chrono::milliseconds(200)));
  EXPECT_EQ(bus.status().state, BusState::ErrorWarning);
  EXPECT_EQ(bus.status().tx_error_counter, 100);
  EXPECT_EQ(bus.status().rx_error_counter, 5);

  ASSERT_TRUE(spb::test::inject_error(injector, CAN_ERR_CRTL, CAN_ERR_CRTL_RX_PASSIVE, 100, 130));
  EXPECT_FALSE(receive_within(bus, got, nullptr, std::chrono::milliseconds(200)));
  EXPECT_EQ(bus.status().state, BusState::ErrorPassive);

  ASSERT_TRUE(spb::test::inject_error(injector, CAN_ERR_BUSOFF));
  spb::Status error;
  EXPECT_FALSE(receive_within(bus, got, &error));
  EXPECT_EQ(error.error(), Error::BusOff) << "the owner is told at once";
  EXPECT_EQ(bus.status().state, BusState::BusOff);
  EXPECT_EQ(bus.status().bus_off_count, 1U);

  CanFrame setpoint;
  setpoint.id = 0x201;
  setpoint.len = 4;
  for (std::uint8_t i = 0; i < 5; ++i) {
    setpoint.data[0] = i;
    EXPECT_EQ(port.send(setpoint).error(), Error::BusOff);
  }
  EXPECT_EQ(bus.status().tx_dropped, 5U);
  EXPECT_EQ(bus.counters().tx_written, 0U);

  ASSERT_TRUE(spb::test::inject_error(injector, CAN_ERR_RESTARTED));
  EXPECT_FALSE(receive_within(bus, got, nullptr, std::chrono::milliseconds(200)));
  EXPECT_EQ(bus.status().state, BusState::ErrorActive);
  EXPECT_EQ(bus.status().restart_count, 1U);

  setpoint.data[0] = 99;
  ASSERT_TRUE(port.send(setpoint).ok());
  spb::Status monitor_error;
  EXPECT_FALSE(receive_within(monitor, got, &monitor_error));
  EXPECT_EQ(monitor_error.error(), Error::BusOff) << "the monitor saw the same bus-off";
  ASSERT_TRUE(receive_within(monitor, got));
  EXPECT_EQ(got.id, 0x201U);
  EXPECT_EQ(got.data[0], 99) << "the first setpoint on the wire is the one sent after restart";
  EXPECT_FALSE(receive_within(monitor, got, nullptr, std::chrono::milliseconds(100)))
      << "no frame from before the restart follows";
  EXPECT_EQ(monitor.status().restart_count, 1U) << "the monitor saw the same restart";

  spb::Status ignoring_error;
  ASSERT_TRUE(receive_within(ignoring, got, &ignoring_error))
      << "no BusOff for a socket without error frames: " << spb::to_string(ignoring_error.error());
  EXPECT_EQ(got.data[0], 99);
  EXPECT_EQ(ignoring.status().state, BusState::ErrorActive) << "error_classes = 0 hears none";
  EXPECT_EQ(ignoring.counters().rx_error_frames, 0U);
  close(injector);
}

TEST_F(Vcan, OpenErrorsSayWhatIsWrong) {
  SocketCanBus bus;
  EXPECT_EQ(bus.open(config_for("nosuch0")).error(), Error::NoSuchDevice);
  EXPECT_NE(std::string(bus.error_message()).find("no network interface named 'nosuch0'"),
            std::string::npos) << bus.error_message();
  EXPECT_EQ(bus.open(config_for("lo")).error(), Error::InvalidArgument);
  EXPECT_NE(std::string(bus.error_message()).find("'lo' is not a CAN interface"), std::string::npos)
      << bus.error_message();

  if (geteuid() != 0) {
    GTEST_SKIP() << "creating vcan9 needs root";
  }
  ASSERT_TRUE(spb::test::shell("ip link add dev vcan9 type vcan"));
  EXPECT_EQ(bus.open(config_for("vcan9")).error(), Error::DeviceDown);
  EXPECT_NE(std::string(bus.error_message()).find("'vcan9' is down"), std::string::npos)
      << bus.error_message();
  ASSERT_TRUE(spb::test::shell("ip link set dev vcan9 mtu 16 up"));
  EXPECT_EQ(bus.open(config_for("vcan9", true)).error(), Error::NotSupported);
  EXPECT_NE(std::string(bus.error_message()).find("does not carry CAN FD"), std::string::npos)
      << bus.error_message();
  ASSERT_TRUE(bus.open(config_for("vcan9")).ok()) << bus.error_message();
  EXPECT_STREQ(bus.error_message(), "");
  EXPECT_EQ(bus.open(config_for("vcan9")).error(), Error::InvalidArgument) << "already open";
  ASSERT_TRUE(spb::test::shell("ip link set dev vcan9 down"));
  spb::hal::CanBus& port = bus;
  CanFrame f;
  EXPECT_EQ(port.send(f).error(), Error::DeviceDown) << "an interface taken down under us";
  EXPECT_EQ(bus.status().tx_dropped, 1U);
  bus.close();
  EXPECT_TRUE(spb::test::shell("ip link del dev vcan9"));
}

class Sja1000 : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!spb::test::has_interface("can0") || !spb::test::has_interface("can1")) {
      GTEST_SKIP() << "no can0/can1: run through scripts/vm/hil-run (QEMU kvaser_pci)";
    }
  }
};

TEST_F(Sja1000, TransmitFullIsCountedNeverBlocksAndNeverSendsStaleSetpoints) {
  SocketCanConfig tx_config = config_for("can0");
  tx_config.stale_after = Nanoseconds{20'000'000};
  SocketCanConfig rx_config = config_for("can1");
  rx_config.receive_buffer_bytes = 4 << 20;
  SocketCanBus sender;
  SocketCanBus receiver;
  ASSERT_TRUE(sender.open(tx_config).ok()) << sender.error_message();
  ASSERT_TRUE(receiver.open(rx_config).ok()) << receiver.error_message();
  spb::hal::CanBus& port = sender;
  const long cpus = sysconf(_SC_NPROCESSORS_ONLN);
  if (cpus > 1) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<std::size_t>(cpus - 1), &set);
    ASSERT_EQ(sched_setaffinity(0, sizeof set, &set), 0) << "pin the sender away from CPU 0";
  }

  constexpr std::uint32_t kIds = 4;
  constexpr std::uint32_t kAttempts = 20000;
  std::array<std::uint32_t, kIds> last_sent{};
  std::atomic<bool> sending{true};
  std::atomic<std::uint32_t> received{0};
  std::array<std::int64_t, kIds> last_received{-1, -1, -1, -1};
  std::string order_violation;
  std::thread reader([&] {
    CanFrame got;
    for (;;) {
      const bool done = !sending.load();
      if (!receive_within(receiver, got, nullptr, std::chrono::milliseconds(done ? 1000 : 50))) {
        if (done) {
          return;
        }
        continue;
      }
      received.fetch_add(1);
      const std::uint32_t slot = got.id - 0x180;
      std::uint32_t seq = 0;
      std::memcpy(&seq, got.data.data(), sizeof seq);
      if (slot >= kIds || static_cast<std::int64_t>(seq) <= last_received[slot]) {
        if (order_violation.empty()) {
          order_violation = "id " + std::to_string(got.id) + " seq " + std::to_string(seq) +
                            " after " + (slot < kIds ? std::to_string(last_received[slot]) : "?");
        }
        continue;
      }
      last_received[slot] = seq;
    }
  });

  std::uint32_t ok = 0;
  std::uint32_t would_block = 0;
  std::uint32_t other = 0;
  for (std::uint32_t k = 0; k < kAttempts; ++k) {
    CanFrame f;
    f.id = 0x180 + k % kIds;
    f.len = 8;
    std::memcpy(f.data.data(), &k, sizeof k);
    last_sent[k % kIds] = k;
    const spb::Status s = port.send(f);
    if (s.ok()) {
      ++ok;
    } else if (s.error() == Error::WouldBlock) {
      ++would_block;
    } else {
      ++other;
    }
  }
  const auto flush_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (sender.pending() > 0 && std::chrono::steady_clock::now() < flush_deadline) {
    const spb::Status s = sender.flush();
    if (!s.ok() && s.error() != Error::WouldBlock) {
      ++other;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  sending.store(false);
  reader.join();

  const auto& c = sender.counters();
  const auto st = sender.status();
  std::printf("SJA1000 burst: %u attempts, %u ok, %u WouldBlock, %u ENOBUFS/EAGAIN, %u written, "
              "%u dropped, %u received, %u lost at the receiver\n",
              kAttempts, ok, would_block, c.tx_would_block, c.tx_written, st.tx_dropped,
              received.load(), receiver.status().rx_overflows);
  EXPECT_EQ(other, 0U) << "only ok or WouldBlock from a full queue";
  EXPECT_TRUE(order_violation.empty()) << "an older setpoint arrived after a newer one: "
                                       << order_violation;
  EXPECT_GT(c.tx_would_block, 0U) << "the emulated controller's 10-frame queue must fill";
  EXPECT_GT(would_block, 0U);
  EXPECT_EQ(sender.pending(), 0U);
  EXPECT_EQ(kAttempts, c.tx_written + st.tx_dropped) << "every frame is written or counted dropped";
  if (receiver.status().rx_overflows == 0) {
    EXPECT_EQ(received.load(), c.tx_written) << "every written frame reached the other controller";
    for (std::uint32_t slot = 0; slot < kIds; ++slot) {
      EXPECT_EQ(last_received[slot], static_cast<std::int64_t>(last_sent[slot]))
          << "the newest setpoint of id " << 0x180 + slot << " arrives in the end";
    }
  }
}

TEST_F(Sja1000, CommandsSharingAnIdentifierAllReachTheOtherControllerInOrder) {
  // 24 NMT commands on identifier 0x000 in one burst into the 10-frame txqueue (ENOBUFS): the
  // backlog (16 frames) holds them as commands, so none is replaced by the next node's, and
  // close() writes what is still held before the socket goes.
  constexpr std::uint8_t kNodes = 24;  // within the txqueue (10) plus the backlog (16)
  SocketCanConfig rx_config = config_for("can1");
  rx_config.receive_buffer_bytes = 1 << 20;
  SocketCanBus receiver;
  ASSERT_TRUE(receiver.open(rx_config).ok()) << receiver.error_message();
  std::uint32_t would_block = 0;
  {
    SocketCanBus sender;
    ASSERT_TRUE(sender.open(config_for("can0")).ok()) << sender.error_message();
    spb::hal::CanBus& port = sender;
    for (std::uint8_t node = 1; node <= kNodes; ++node) {
      CanFrame nmt;
      nmt.len = 2;
      nmt.data[0] = 0x82;
      nmt.data[1] = node;
      const spb::Status s = port.send(nmt);
      ASSERT_TRUE(s.ok() || s.error() == Error::WouldBlock) << spb::to_string(s.error());
      would_block += s.ok() ? 0U : 1U;
    }
    std::printf("NMT burst: %u of %u held back at first, %zu still held at close\n", would_block, unsigned{kNodes},
                sender.pending());
    EXPECT_EQ(sender.status().tx_dropped, 0U) << "held back, never dropped";
  }  // close(): the held-back commands are written first
  for (std::uint8_t node = 1; node <= kNodes; ++node) {
    CanFrame got;
    ASSERT_TRUE(receive_within(receiver, got)) << "NMT to node " << int{node} << " lost";
    EXPECT_EQ(got.id, 0U);
    EXPECT_EQ(got.data[1], node) << "in order";
  }
}

}  // namespace
