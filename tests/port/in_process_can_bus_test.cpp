// The in-process CAN network: delivery to every other endpoint in order, validation, queue
// overflow accounting, bus-off, and the wire log.

#include <gtest/gtest.h>

#include <memory>
#include <random>
#include <vector>

#include "spb/port/sim/in_process_can_bus.hpp"

namespace {

using spb::Error;
using spb::hal::BusState;
using spb::hal::CanFrame;
using spb::port::sim::InProcessCanBus;

CanFrame frame(std::uint32_t id, std::uint8_t len, std::uint8_t fill = 0) {
  CanFrame f;
  f.id = id;
  f.len = len;
  for (std::uint8_t i = 0; i < len; ++i) f.data[i] = static_cast<std::uint8_t>(fill + i);
  return f;
}

TEST(InProcessCanBus, RandomTrafficReachesEveryOtherEndpointInOrder) {
  auto net = std::make_unique<InProcessCanBus>();
  std::mt19937 rng(0xCA4U);
  std::vector<std::vector<CanFrame>> expected(InProcessCanBus::kMaxEndpoints);
  net->set_now(spb::hal::Nanoseconds{42});
  for (int i = 0; i < 300; ++i) {
    const std::size_t sender = rng() % InProcessCanBus::kMaxEndpoints;
    const CanFrame f = frame(rng() % 0x800, static_cast<std::uint8_t>(rng() % 9), static_cast<std::uint8_t>(rng()));
    ASSERT_TRUE(net->endpoint(sender).send(f).ok());
    for (std::size_t e = 0; e < InProcessCanBus::kMaxEndpoints; ++e) {
      if (e != sender) expected[e].push_back(f);
    }
  }
  EXPECT_EQ(net->log_size(), 300U);
  for (std::size_t e = 0; e < InProcessCanBus::kMaxEndpoints; ++e) {
    for (const CanFrame& want : expected[e]) {
      CanFrame got;
      ASSERT_TRUE(net->endpoint(e).receive(got).value());
      EXPECT_EQ(got.id, want.id);
      ASSERT_EQ(got.len, want.len);
      for (std::uint8_t k = 0; k < got.len; ++k) EXPECT_EQ(got.data[k], want.data[k]);
      EXPECT_EQ(got.timestamp.count(), 42);
    }
    CanFrame none;
    EXPECT_FALSE(net->endpoint(e).receive(none).value());
  }
}

TEST(InProcessCanBus, RejectsInvalidFrames) {
  auto net = std::make_unique<InProcessCanBus>();
  EXPECT_EQ(net->endpoint(0).send(frame(0x800, 0)).error(), Error::InvalidArgument);
  EXPECT_EQ(net->endpoint(0).send(frame(0x100, 9)).error(), Error::InvalidArgument);
  CanFrame fd = frame(0x100, 12);
  fd.flags = CanFrame::kFd;
  EXPECT_TRUE(net->endpoint(0).send(fd).ok());
  fd.len = 13;
  EXPECT_EQ(net->endpoint(0).send(fd).error(), Error::InvalidArgument);
  CanFrame ext = frame(0x1FFF'FFFF, 8);
  ext.flags = CanFrame::kExtended;
  EXPECT_TRUE(net->endpoint(0).send(ext).ok());
  EXPECT_EQ(net->log_size(), 2U);
}

TEST(InProcessCanBus, FullQueueDropsAndCountsPerReceiver) {
  auto net = std::make_unique<InProcessCanBus>();
  for (std::size_t i = 0; i < InProcessCanBus::kQueueDepth + 5; ++i) ASSERT_TRUE(net->endpoint(0).send(frame(1, 0)).ok());
  EXPECT_EQ(net->endpoint(1).status().rx_overflows, 5U);
  EXPECT_EQ(net->endpoint(0).status().rx_overflows, 0U);
}

TEST(InProcessCanBus, BusOffFailsBothWaysAndRecovers) {
  auto net = std::make_unique<InProcessCanBus>();
  ASSERT_TRUE(net->endpoint(0).send(frame(1, 0)).ok());
  net->set_bus_off(true);
  EXPECT_EQ(net->endpoint(1).status().state, BusState::BusOff);
  EXPECT_EQ(net->endpoint(0).send(frame(1, 0)).error(), Error::BusOff);
  CanFrame f;
  EXPECT_EQ(net->endpoint(1).receive(f).error(), Error::BusOff);
  net->set_bus_off(false);
  EXPECT_EQ(net->endpoint(1).status().state, BusState::ErrorActive);
  EXPECT_EQ(net->endpoint(1).status().bus_off_count, 1U);
  EXPECT_EQ(net->endpoint(1).status().restart_count, 1U);
  EXPECT_FALSE(net->endpoint(1).receive(f).value());  // queued frames were lost at bus-off
}

TEST(InProcessCanBus, LogKeepsTheNewestFramesWithSenders) {
  auto net = std::make_unique<InProcessCanBus>();
  for (std::size_t i = 0; i < InProcessCanBus::kLogDepth + 3; ++i) {
    ASSERT_TRUE(net->endpoint(i % 2).send(frame(static_cast<std::uint32_t>(i % 0x800), 0)).ok());
    CanFrame drain;
    while (net->endpoint(0).receive(drain).value() || net->endpoint(1).receive(drain).value()) {
    }
  }
  EXPECT_EQ(net->log_size(), InProcessCanBus::kLogDepth);
  EXPECT_EQ(net->log_dropped(), 3U);
  EXPECT_EQ(net->logged(0).id, 3U);
  EXPECT_EQ(net->logged_sender(0), 1U);
  net->clear_log();
  EXPECT_EQ(net->log_size(), 0U);
}

}  // namespace
