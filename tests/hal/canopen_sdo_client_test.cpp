// SDO client: exact request frames for expedited and segmented transfers, abort codes both
// ways, timeouts, protocol errors, and a seeded random round-trip against a scripted server.

#include <gtest/gtest.h>

#include <chrono>
#include <random>
#include <vector>

#include "fakes/scripted_can_bus.hpp"
#include "spb/hal/canopen/sdo_client.hpp"

namespace {

using namespace std::chrono_literals;
using spb::Error;
using spb::hal::CanFrame;
using spb::hal::Nanoseconds;
using spb::hal::canopen::SdoClient;
using spb::test::frame_of;
using spb::test::payload;
using spb::test::ScriptedCanBus;
namespace abort_code = spb::hal::canopen::sdo_abort;
using Bytes = std::vector<std::uint8_t>;

constexpr std::uint8_t kNode = 5;
constexpr std::uint32_t kRequest = 0x605;
constexpr std::uint32_t kResponse = 0x585;

struct Fixture : ::testing::Test {
  void SetUp() override { ASSERT_TRUE(sdo.bind(bus, kNode, 20ms).ok()); }
  void deliver() {
    while (!bus.inbox.empty()) {
      const CanFrame f = bus.inbox.front();
      bus.inbox.pop_front();
      EXPECT_TRUE(sdo.handle(f, now));
    }
  }
  ScriptedCanBus bus;
  SdoClient sdo;
  Nanoseconds now{1'000'000};
};

using SdoClientTest = Fixture;

TEST_F(SdoClientTest, ExpeditedDownloadFramesCarrySizeAndValue) {
  const struct {
    std::uint8_t size;
    std::uint8_t command;
  } cases[] = {{1, 0x2F}, {2, 0x2B}, {3, 0x27}, {4, 0x23}};
  for (const auto& c : cases) {
    bus.sent.clear();
    ASSERT_TRUE(sdo.download_value(0x1017, 0x00, 0x04030201U, c.size, now).ok());
    ASSERT_EQ(bus.sent.size(), 1U);
    EXPECT_EQ(bus.sent[0].id, kRequest);
    // Data bytes 1..size, then zero padding (built whole: GCC 12 -O3 misreads an indexed
    // write into the vector as an overflow).
    const Bytes expected = {c.command, 0x17, 0x10, 0x00,
                            std::uint8_t(c.size >= 1 ? 1 : 0), std::uint8_t(c.size >= 2 ? 2 : 0),
                            std::uint8_t(c.size >= 3 ? 3 : 0), std::uint8_t(c.size >= 4 ? 4 : 0)};
    EXPECT_EQ(payload(bus.sent[0]), expected);
    EXPECT_EQ(sdo.state(), SdoClient::State::Busy);
    bus.push(frame_of(kResponse, {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0}));
    deliver();
    EXPECT_EQ(sdo.state(), SdoClient::State::Done);
    EXPECT_TRUE(sdo.result().ok());
  }
}

TEST_F(SdoClientTest, ExpeditedUploadDecodesIndicatedSize) {
  ASSERT_TRUE(sdo.upload(0x6041, 0x00, now).ok());
  EXPECT_EQ(payload(bus.sent.at(0)), (Bytes{0x40, 0x41, 0x60, 0x00, 0, 0, 0, 0}));
  bus.push(frame_of(kResponse, {0x4B, 0x41, 0x60, 0x00, 0x37, 0x02, 0xAA, 0xBB}));
  deliver();
  ASSERT_EQ(sdo.state(), SdoClient::State::Done);
  EXPECT_EQ(sdo.size(), 2U);
  EXPECT_EQ(sdo.value(), 0x0237U);
}

TEST_F(SdoClientTest, SegmentedDownloadTogglesAndMarksTheLastSegment) {
  const Bytes data = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  ASSERT_TRUE(sdo.download(0x1008, 0x00, data.data(), data.size(), now).ok());
  EXPECT_EQ(payload(bus.sent.at(0)), (Bytes{0x21, 0x08, 0x10, 0x00, 10, 0, 0, 0}));
  bus.push(frame_of(kResponse, {0x60, 0x08, 0x10, 0x00, 0, 0, 0, 0}));
  deliver();
  // First segment: toggle 0, 7 bytes, not last.
  EXPECT_EQ(payload(bus.sent.at(1)), (Bytes{0x00, 1, 2, 3, 4, 5, 6, 7}));
  bus.push(frame_of(kResponse, {0x20, 0, 0, 0, 0, 0, 0, 0}));
  deliver();
  // Second: toggle 1, 3 bytes (n = 4 unused), last.
  EXPECT_EQ(payload(bus.sent.at(2)), (Bytes{0x10 | (4 << 1) | 0x01, 8, 9, 10, 0, 0, 0, 0}));
  bus.push(frame_of(kResponse, {0x30, 0, 0, 0, 0, 0, 0, 0}));
  deliver();
  EXPECT_EQ(sdo.state(), SdoClient::State::Done);
  EXPECT_EQ(bus.sent.size(), 3U);
}

TEST_F(SdoClientTest, SegmentedUploadReassemblesAndChecksSize) {
  ASSERT_TRUE(sdo.upload(0x1008, 0x00, now).ok());
  bus.push(frame_of(kResponse, {0x41, 0x08, 0x10, 0x00, 9, 0, 0, 0}));
  deliver();
  EXPECT_EQ(payload(bus.sent.at(1)), (Bytes{0x60, 0, 0, 0, 0, 0, 0, 0}));
  bus.push(frame_of(kResponse, {0x00, 'P', 'R', 'L', '+', ' ', 'v', '0'}));
  deliver();
  EXPECT_EQ(payload(bus.sent.at(2)), (Bytes{0x70, 0, 0, 0, 0, 0, 0, 0}));
  bus.push(frame_of(kResponse, {0x10 | (5 << 1) | 1, '.', '6', 0, 0, 0, 0, 0}));
  deliver();
  ASSERT_EQ(sdo.state(), SdoClient::State::Done);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(sdo.data()), sdo.size()), "PRL+ v0.6");
}

TEST_F(SdoClientTest, ServerAbortIsReportedWithItsCode) {
  ASSERT_TRUE(sdo.download_value(0x6060, 0x00, 9, 1, now).ok());
  bus.push(frame_of(kResponse, {0x80, 0x60, 0x60, 0x00, 0x30, 0x00, 0x09, 0x06}));
  deliver();
  EXPECT_EQ(sdo.state(), SdoClient::State::Failed);
  EXPECT_EQ(sdo.result().error(), Error::Aborted);
  EXPECT_EQ(sdo.abort_code(), abort_code::kValueRange);
  EXPECT_STREQ(spb::hal::canopen::describe_sdo_abort(sdo.abort_code()), "invalid value for parameter");
  EXPECT_EQ(bus.sent.size(), 1U);  // the client does not answer an abort
}

TEST_F(SdoClientTest, TimeoutSendsAbortAndFails) {
  ASSERT_TRUE(sdo.upload(0x1000, 0x00, now).ok());
  sdo.update(now + 20ms);
  EXPECT_EQ(sdo.state(), SdoClient::State::Busy);  // exactly at the deadline is still in time
  sdo.update(now + 20ms + 1ns);
  EXPECT_EQ(sdo.result().error(), Error::Timeout);
  ASSERT_EQ(bus.sent.size(), 2U);
  EXPECT_EQ(payload(bus.sent[1]), (Bytes{0x80, 0x00, 0x10, 0x00, 0x00, 0x00, 0x04, 0x05}));
}

TEST_F(SdoClientTest, EachSegmentRestartsTheTimeout) {
  ASSERT_TRUE(sdo.upload(0x1008, 0x00, now).ok());
  now += 15ms;
  bus.push(frame_of(kResponse, {0x41, 0x08, 0x10, 0x00, 14, 0, 0, 0}));
  deliver();
  sdo.update(now + 15ms);
  EXPECT_EQ(sdo.state(), SdoClient::State::Busy);
}

TEST_F(SdoClientTest, WrongToggleAbortsWithToggleCode) {
  ASSERT_TRUE(sdo.upload(0x1008, 0x00, now).ok());
  bus.push(frame_of(kResponse, {0x41, 0x08, 0x10, 0x00, 20, 0, 0, 0}));
  deliver();
  bus.push(frame_of(kResponse, {0x10, 1, 2, 3, 4, 5, 6, 7}));  // toggle 1, expected 0
  deliver();
  EXPECT_EQ(sdo.result().error(), Error::ProtocolError);
  EXPECT_EQ(sdo.abort_code(), abort_code::kToggleBit);
  EXPECT_EQ(payload(bus.sent.back()), (Bytes{0x80, 0x08, 0x10, 0x00, 0x00, 0x00, 0x03, 0x05}));
}

TEST_F(SdoClientTest, ResponseForAnotherObjectIsAbortedAsAParameterIncompatibility) {
  ASSERT_TRUE(sdo.upload(0x1000, 0x00, now).ok());
  bus.push(frame_of(kResponse, {0x43, 0x01, 0x10, 0x00, 1, 2, 3, 4}));
  deliver();
  EXPECT_EQ(sdo.result().error(), Error::ProtocolError);
  EXPECT_EQ(sdo.abort_code(), abort_code::kParameterIncompatible);
  EXPECT_EQ(payload(bus.sent.back()), (Bytes{0x80, 0x00, 0x10, 0x00, 0x43, 0x00, 0x04, 0x06}));
  ASSERT_TRUE(sdo.download_value(0x6060, 0x00, 7, 1, now).ok());
  bus.push(frame_of(kResponse, {0x60, 0x60, 0x60, 0x01, 0, 0, 0, 0}));  // another sub-index
  deliver();
  EXPECT_EQ(sdo.abort_code(), abort_code::kParameterIncompatible);
}

// A server that answers after the client's timeout abort: its late answer reaches the next
// transfer. It names the timed-out object, so it is ignored (once); any other object's answer
// is still a parameter incompatibility.
TEST_F(SdoClientTest, TheLateAnswerToATimedOutRequestIsIgnoredByTheNextTransfer) {
  ASSERT_TRUE(sdo.download_value(0x60C2, 0x01, 4, 1, now).ok());
  sdo.update(now + 21ms);
  ASSERT_EQ(sdo.result().error(), Error::Timeout);
  // The retry is answered twice (late, then its own answer): both say the same, the first ends it.
  ASSERT_TRUE(sdo.download_value(0x60C2, 0x01, 4, 1, now + 21ms).ok());
  bus.push(frame_of(kResponse, {0x60, 0xC2, 0x60, 0x01, 0, 0, 0, 0}));
  deliver();
  EXPECT_EQ(sdo.state(), SdoClient::State::Done);
  const std::size_t sent = bus.sent.size();
  ASSERT_TRUE(sdo.upload(0x6061, 0x00, now + 22ms).ok());
  bus.push(frame_of(kResponse, {0x60, 0xC2, 0x60, 0x01, 0, 0, 0, 0}));  // the retry's own answer
  deliver();
  EXPECT_EQ(sdo.state(), SdoClient::State::Busy) << "ignored";
  EXPECT_EQ(bus.sent.size(), sent + 1) << "no abort sent";
  bus.push(frame_of(kResponse, {0x4F, 0x61, 0x60, 0x00, 7, 0, 0, 0}));
  deliver();
  ASSERT_EQ(sdo.state(), SdoClient::State::Done);
  EXPECT_EQ(sdo.value(), 7U);
  // Only once: a second stray answer for 0x60C2:1 is a mismatch again.
  ASSERT_TRUE(sdo.upload(0x6061, 0x00, now + 23ms).ok());
  bus.push(frame_of(kResponse, {0x60, 0xC2, 0x60, 0x01, 0, 0, 0, 0}));
  deliver();
  EXPECT_EQ(sdo.abort_code(), abort_code::kParameterIncompatible);
}

TEST_F(SdoClientTest, AnUnexpectedCommandSpecifierIsAnInvalidCommand) {
  ASSERT_TRUE(sdo.upload(0x1000, 0x00, now).ok());
  bus.push(frame_of(kResponse, {0x60, 0x00, 0x10, 0x00, 0, 0, 0, 0}));  // a download reply
  deliver();
  EXPECT_EQ(sdo.result().error(), Error::ProtocolError);
  EXPECT_EQ(sdo.abort_code(), abort_code::kInvalidCommand);
}

TEST_F(SdoClientTest, ShortResponseIsAProtocolError) {
  ASSERT_TRUE(sdo.upload(0x1000, 0x00, now).ok());
  bus.push(frame_of(kResponse, {0x43, 0x00, 0x10}));
  deliver();
  EXPECT_EQ(sdo.result().error(), Error::ProtocolError);
}

TEST_F(SdoClientTest, UploadLargerThanCapacityIsRefused) {
  ASSERT_TRUE(sdo.upload(0x1008, 0x00, now).ok());
  bus.push(frame_of(kResponse, {0x41, 0x08, 0x10, 0x00, 65, 0, 0, 0}));
  deliver();
  EXPECT_EQ(sdo.result().error(), Error::CapacityExceeded);
  EXPECT_EQ(sdo.abort_code(), abort_code::kOutOfMemory);
}

TEST_F(SdoClientTest, RejectsBadRequests) {
  std::uint8_t byte = 0;
  EXPECT_EQ(sdo.download(0x1000, 0, &byte, 0, now).error(), Error::InvalidArgument);
  std::vector<std::uint8_t> big(SdoClient::kCapacity + 1);
  EXPECT_EQ(sdo.download(0x1000, 0, big.data(), big.size(), now).error(), Error::CapacityExceeded);
  EXPECT_EQ(sdo.download_value(0x1000, 0, 0, 5, now).error(), Error::InvalidArgument);
  ASSERT_TRUE(sdo.upload(0x1000, 0, now).ok());
  EXPECT_EQ(sdo.upload(0x1000, 0, now).error(), Error::WouldBlock);
  EXPECT_EQ(sdo.result().error(), Error::WouldBlock);
  SdoClient unbound;
  EXPECT_EQ(unbound.upload(0x1000, 0, now).error(), Error::InvalidArgument);
  EXPECT_EQ(unbound.bind(bus, 0, 1ms).error(), Error::InvalidArgument);
  EXPECT_EQ(unbound.bind(bus, 128, 1ms).error(), Error::InvalidArgument);
  EXPECT_EQ(unbound.bind(bus, 1, 0ms).error(), Error::InvalidArgument);
}

TEST_F(SdoClientTest, BusOffFailsTheTransfer) {
  bus.bus_off = true;
  EXPECT_EQ(sdo.upload(0x1000, 0, now).error(), Error::BusOff);
  EXPECT_EQ(sdo.state(), SdoClient::State::Failed);
}

TEST_F(SdoClientTest, IgnoresOtherNodesAndStrayResponses) {
  EXPECT_FALSE(sdo.handle(frame_of(0x586, {0x60, 0, 0, 0, 0, 0, 0, 0}), now));
  EXPECT_TRUE(sdo.handle(frame_of(kResponse, {0x60, 0, 0, 0, 0, 0, 0, 0}), now));  // idle: consumed
  EXPECT_EQ(sdo.state(), SdoClient::State::Idle);
  EXPECT_TRUE(bus.sent.empty());
}

// A minimal independent SDO server holding one object, answering segmented and expedited
// transfers, for the random round trip.
struct ServerModel {
  Bytes stored;
  Bytes receiving;
  std::size_t upload_offset = 0;
  bool toggle = false;

  void respond(const CanFrame& req, ScriptedCanBus& bus) {
    if (req.id != kRequest) return;
    const std::uint8_t cs = req.data[0];
    CanFrame r = frame_of(kResponse, {0, 0, 0, 0, 0, 0, 0, 0});
    switch (cs >> 5) {
      case 1: {  // initiate download
        receiving.clear();
        if (cs & 0x02) {
          const std::size_t n = (cs & 0x01) ? 4U - ((cs >> 2) & 3U) : 4U;
          receiving.assign(req.data.begin() + 4, req.data.begin() + 4 + static_cast<long>(n));
          stored = receiving;
        }
        r.data[0] = 0x60;
        std::copy(req.data.begin() + 1, req.data.begin() + 4, r.data.begin() + 1);
        toggle = false;
        break;
      }
      case 0: {  // download segment
        const std::size_t n = 7U - ((cs >> 1) & 7U);
        receiving.insert(receiving.end(), req.data.begin() + 1, req.data.begin() + 1 + static_cast<long>(n));
        if (cs & 1) stored = receiving;
        r.data[0] = static_cast<std::uint8_t>(0x20 | (cs & 0x10));
        break;
      }
      case 2: {  // initiate upload
        std::copy(req.data.begin() + 1, req.data.begin() + 4, r.data.begin() + 1);
        if (stored.size() <= 4) {
          r.data[0] = static_cast<std::uint8_t>(0x43 | ((4 - stored.size()) << 2));
          std::copy(stored.begin(), stored.end(), r.data.begin() + 4);
        } else {
          r.data[0] = 0x41;
          r.data[4] = static_cast<std::uint8_t>(stored.size());
          upload_offset = 0;
        }
        break;
      }
      case 3: {  // upload segment
        const std::size_t n = std::min<std::size_t>(7, stored.size() - upload_offset);
        const bool last = upload_offset + n == stored.size();
        r.data[0] = static_cast<std::uint8_t>((cs & 0x10) | ((7 - n) << 1) | (last ? 1 : 0));
        std::copy(stored.begin() + static_cast<long>(upload_offset), stored.begin() + static_cast<long>(upload_offset + n),
                  r.data.begin() + 1);
        upload_offset += n;
        break;
      }
      default:
        return;
    }
    bus.push(r);
  }
};

TEST_F(SdoClientTest, RandomPayloadsRoundTripThroughAnIndependentServer) {
  std::mt19937 rng(0x5d0U);
  ServerModel server;
  bus.responder = [&](const CanFrame& f, ScriptedCanBus& b) { server.respond(f, b); };
  for (int round = 0; round < 300; ++round) {
    const std::size_t len = 1 + rng() % SdoClient::kCapacity;
    Bytes data(len);
    for (auto& b : data) b = static_cast<std::uint8_t>(rng());
    ASSERT_TRUE(sdo.download(0x2000, 1, data.data(), len, now).ok());
    for (int i = 0; i < 20 && sdo.state() == SdoClient::State::Busy; ++i) deliver();
    ASSERT_EQ(sdo.state(), SdoClient::State::Done) << "len " << len;
    ASSERT_EQ(server.stored, data) << "len " << len;
    ASSERT_TRUE(sdo.upload(0x2000, 1, now).ok());
    for (int i = 0; i < 20 && sdo.state() == SdoClient::State::Busy; ++i) deliver();
    ASSERT_EQ(sdo.state(), SdoClient::State::Done) << "len " << len;
    ASSERT_EQ(Bytes(sdo.data(), sdo.data() + sdo.size()), data) << "len " << len;
  }
}

}  // namespace
