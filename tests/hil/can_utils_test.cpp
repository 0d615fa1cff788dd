// can-utils (candump, cansend, cangen) as an independent peer of SocketCanBus on vcan0, inside
// the test VM: what spb sends is exactly what candump prints, what cansend sends is exactly
// what spb receives, and random cangen traffic or random injected frames never crash or stall
// the receiver.

#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "hil/hil_support.hpp"
#include "hil/random_can_frame.hpp"
#include "spb/port/linux/socket_can_bus.hpp"

namespace {

using spb::hal::BusState;
using spb::hal::CanFrame;
using spb::port::linux_::SocketCanBus;
using spb::port::linux_::SocketCanConfig;
using spb::test::receive_within;
using spb::test::same_frame;
using spb::test::softnet_drops;

/// A child process with its stdout on a pipe, killed and reaped on destruction.
class Child {
 public:
  explicit Child(std::vector<std::string> argv) {
    int fds[2];
    if (pipe(fds) != 0) {
      return;
    }
    pid_ = fork();
    if (pid_ == 0) {
      dup2(fds[1], STDOUT_FILENO);
      close(fds[0]);
      close(fds[1]);
      std::vector<char*> args;
      for (auto& a : argv) {
        args.push_back(a.data());
      }
      args.push_back(nullptr);
      execvp(args[0], args.data());
      _exit(127);
    }
    close(fds[1]);
    out_ = fds[0];
  }
  ~Child() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      waitpid(pid_, nullptr, 0);
    }
    if (out_ >= 0) {
      close(out_);
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  [[nodiscard]] bool started() const { return pid_ > 0 && out_ >= 0; }

  /// Next output line without its newline; false when none came within `guard`.
  bool line(std::string& text, std::chrono::milliseconds guard) {
    const auto deadline = std::chrono::steady_clock::now() + guard;
    for (;;) {
      const auto nl = buffer_.find('\n');
      if (nl != std::string::npos) {
        text = buffer_.substr(0, nl);
        buffer_.erase(0, nl + 1);
        return true;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) {
        return false;
      }
      pollfd p{out_, POLLIN, 0};
      if (poll(&p, 1, static_cast<int>(left.count())) <= 0) {
        continue;
      }
      char chunk[4096];
      const ssize_t n = read(out_, chunk, sizeof chunk);
      if (n <= 0) {
        return false;
      }
      buffer_.append(chunk, static_cast<std::size_t>(n));
    }
  }

  /// Exit status once it has ended by itself, or -1 while it runs.
  int poll_exit() {
    int status = 0;
    if (pid_ > 0 && waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
    }
    return -1;
  }

 private:
  pid_t pid_ = -1;
  int out_ = -1;
  std::string buffer_;
};

/// The text candump -L (can-utils 2020.11) prints after "(timestamp) vcan0 " for a frame
/// sent on a 6.1 kernel, which sets CANFD_FDF in the flags of FD frames.
std::string candump_text(const CanFrame& f) {
  char buf[200];
  int n = std::snprintf(buf, sizeof buf, f.extended() ? "%08X" : "%03X", f.id);
  auto add = [&](const char* text) { n += std::snprintf(buf + n, sizeof buf - static_cast<std::size_t>(n), "%s", text); };
  if (f.fd()) {
    add("##");
    n += std::snprintf(buf + n, sizeof buf - static_cast<std::size_t>(n), "%X",
                       0x4U | ((f.flags & CanFrame::kBrs) != 0 ? 0x1U : 0x0U));
  } else if (f.rtr()) {
    add("#R");
    if (f.len > 0) {
      n += std::snprintf(buf + n, sizeof buf - static_cast<std::size_t>(n), "%X", f.len);
    }
    return buf;
  } else {
    add("#");
  }
  for (std::size_t i = 0; i < f.len; ++i) {
    n += std::snprintf(buf + n, sizeof buf - static_cast<std::size_t>(n), "%02X", f.data[i]);
  }
  return buf;
}

SocketCanConfig fd_config() {
  SocketCanConfig c;
  c.interface = "vcan0";
  c.fd = true;
  return c;
}

class CanUtils : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!spb::test::has_interface("vcan0")) {
      GTEST_SKIP() << "no vcan0: run through scripts/vm/hil-run";
    }
    if (!spb::test::shell("command -v candump cansend cangen >/dev/null")) {
      GTEST_SKIP() << "can-utils missing (scripts/install-deps test)";
    }
  }
};

TEST_F(CanUtils, CandumpPrintsSpbFramesExactly) {
  SocketCanBus bus;
  ASSERT_TRUE(bus.open(fd_config()).ok()) << bus.error_message();
  spb::hal::CanBus& port = bus;
  Child dump({"candump", "-L", "vcan0"});
  ASSERT_TRUE(dump.started());
  CanFrame marker;
  marker.id = 0x7FF;
  marker.len = 1;
  marker.data[0] = 0xAA;
  std::string line;
  bool ready = false;
  for (int attempt = 0; attempt < 100 && !ready; ++attempt) {
    ASSERT_TRUE(port.send(marker).ok());
    ready = dump.line(line, std::chrono::milliseconds(200));
  }
  ASSERT_TRUE(ready) << "candump never printed anything";
  std::mt19937 rng(603);
  std::vector<std::string> expected;
  for (int i = 0; i < 300; ++i) {
    CanFrame f = spb::test::random_frame(rng, true);
    if (f.id == 0x7FF && !f.extended()) {
      f.id = 0x7FE;
    }
    ASSERT_TRUE(port.send(f).ok());
    expected.push_back("vcan0 " + candump_text(f));
  }
  marker.data[0] = 0xEE;
  ASSERT_TRUE(port.send(marker).ok());
  std::size_t next = 0;
  for (;;) {
    ASSERT_TRUE(dump.line(line, std::chrono::seconds(10))) << "candump stalled at " << next;
    const auto space = line.find(") ");
    ASSERT_NE(space, std::string::npos) << line;
    const std::string text = line.substr(space + 2);
    if (text == "vcan0 7FF#EE") {
      break;
    }
    if (text == "vcan0 7FF#AA") {
      continue;
    }
    ASSERT_LT(next, expected.size()) << "extra line " << text;
    EXPECT_EQ(text, expected[next]) << "frame " << next;
    ++next;
  }
  EXPECT_EQ(next, expected.size());
}

TEST_F(CanUtils, CansendFramesArriveExactly) {
  SocketCanBus bus;
  ASSERT_TRUE(bus.open(fd_config()).ok()) << bus.error_message();
  struct Case {
    const char* spec;
    CanFrame frame;
  };
  auto frame = [](std::uint32_t id, std::uint8_t flags, std::vector<std::uint8_t> data,
                  int len = -1) {
    CanFrame f;
    f.id = id;
    f.flags = flags;
    f.len = static_cast<std::uint8_t>(len < 0 ? static_cast<int>(data.size()) : len);
    for (std::size_t i = 0; i < data.size(); ++i) {
      f.data[i] = data[i];
    }
    return f;
  };
  const std::vector<Case> cases = {
      {"123#DEADBEEF", frame(0x123, 0, {0xDE, 0xAD, 0xBE, 0xEF})},
      {"1ABCDEF0#", frame(0x1ABCDEF0, CanFrame::kExtended, {})},
      {"00000001#11", frame(0x1, CanFrame::kExtended, {0x11})},
      {"7FF#R", frame(0x7FF, CanFrame::kRtr, {})},
      {"321#R5", frame(0x321, CanFrame::kRtr, {}, 5)},
      {"456##1000102030405060708090A0B",
       frame(0x456, CanFrame::kFd | CanFrame::kBrs, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11})},
      {"12345678##0AA", frame(0x12345678, CanFrame::kExtended | CanFrame::kFd, {0xAA})},
  };
  for (const Case& c : cases) {
    ASSERT_TRUE(spb::test::shell(std::string("cansend vcan0 ") + c.spec)) << c.spec;
    CanFrame got;
    ASSERT_TRUE(receive_within(bus, got)) << c.spec;
    EXPECT_TRUE(same_frame(c.frame, got))
        << c.spec << ": got id " << got.id << " flags " << int{got.flags} << " len " << int{got.len};
  }
}

TEST_F(CanUtils, RandomCangenTrafficNeverCrashesOrStallsTheReceiver) {
  const std::uint64_t drops_before = softnet_drops();
  SocketCanConfig config = fd_config();
  config.receive_buffer_bytes = 1 << 20;
  SocketCanBus bus;
  ASSERT_TRUE(bus.open(config).ok()) << bus.error_message();
  constexpr std::uint32_t kFrames = 5000;
  Child gen({"cangen", "vcan0", "-g", "0", "-m", "-I", "r", "-L", "r", "-D", "r", "-n",
             std::to_string(kFrames)});
  ASSERT_TRUE(gen.started());
  std::uint32_t received = 0;
  int quiet = 0;
  int exit_status = -1;
  CanFrame got;
  const auto guard = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (std::chrono::steady_clock::now() < guard) {
    if (receive_within(bus, got, nullptr, std::chrono::milliseconds(exit_status < 0 ? 20 : 500))) {
      ++received;
      quiet = 0;
      EXPECT_LE(got.len, got.fd() ? 64 : 8);
      continue;
    }
    // Done when every frame is accounted for, or after 5 s of silence (a busy VM can pause the
    // receiver for longer than one 500 ms wait).
    const auto accounted = received + bus.status().rx_overflows + softnet_drops() - drops_before;
    if (exit_status >= 0 && (accounted >= kFrames || ++quiet >= 10)) {
      break;
    }
    exit_status = gen.poll_exit();
  }
  EXPECT_EQ(exit_status, 0) << "cangen failed";
  EXPECT_EQ(bus.counters().rx_malformed, 0U);
  const auto kernel_drops = static_cast<std::uint32_t>(softnet_drops() - drops_before);
  EXPECT_EQ(received + bus.status().rx_overflows + kernel_drops, kFrames)
      << "every cangen frame was received or counted lost (socket or kernel input backlog)";
  std::printf("cangen: %u frames, %u received, %u counted lost by the socket, %u in the kernel's input backlog\n",
              kFrames, received, bus.status().rx_overflows, kernel_drops);
}

TEST_F(CanUtils, RandomRawFramesAndErrorFramesNeverBreakTheReceiver) {
  SocketCanBus bus;
  ASSERT_TRUE(bus.open(fd_config()).ok()) << bus.error_message();
  const int peer = spb::test::open_raw_peer("vcan0");
  ASSERT_GE(peer, 0);
  std::mt19937 rng(604);
  std::uint32_t sent = 0;
  for (int i = 0; i < 3000; ++i) {
    std::uint8_t data[8];
    for (auto& b : data) {
      b = static_cast<std::uint8_t>(rng());
    }
    std::uint32_t can_id = static_cast<std::uint32_t>(rng());
    if (rng() % 4 != 0) {
      can_id &= ~CAN_ERR_FLAG;
    }
    if (spb::test::raw_send(peer, can_id, static_cast<std::uint8_t>(rng() % 9), data)) {
      ++sent;
    }
    CanFrame got;
    spb::hal::CanBus& port = bus;
    for (int k = 0; k < 8; ++k) {
      const auto r = port.receive(got);
      if (!r.ok()) {
        ASSERT_EQ(r.error(), spb::Error::BusOff) << spb::to_string(r.error());
        continue;
      }
      if (!r.value()) {
        break;
      }
      ASSERT_LE(got.id, got.extended() ? 0x1FFFFFFFU : 0x7FFU);
    }
    const auto s = bus.status();
    ASSERT_LE(static_cast<int>(s.state), static_cast<int>(BusState::BusOff));
  }
  EXPECT_GT(sent, 2900U);
  EXPECT_GT(bus.counters().rx_error_frames, 100U);
  EXPECT_GT(bus.counters().rx_frames + bus.counters().rx_malformed, 1000U);
  close(peer);
}

}  // namespace
