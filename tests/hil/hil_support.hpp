#pragma once
// Helpers for the hil tests: a plain CAN_RAW peer socket (to inject any frame, error frames
// included), waiting for frames with a stall guard, and skipping when an interface is absent.

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "spb/port/linux/socket_can_bus.hpp"

extern "C" char** environ;

namespace spb::test {

/// True when the network interface exists.
inline bool has_interface(const char* name) { return if_nametoindex(name) != 0; }

/// A blocking CAN_RAW socket bound to `name`, CAN FD enabled, no filters changed; -1 on error.
inline int open_raw_peer(const char* name) {
  const int s = socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (s < 0) {
    return -1;
  }
  const int on = 1;
  setsockopt(s, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(if_nametoindex(name));
  if (bind(s, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    close(s);
    return -1;
  }
  return s;
}

/// Sends a classic frame with a raw can_id (flags included) from a peer socket.
inline bool raw_send(int s, std::uint32_t can_id, std::uint8_t len, const std::uint8_t* data) {
  can_frame f{};
  f.can_id = can_id;
  f.len = len;
  if (data != nullptr) {
    std::memcpy(f.data, data, len);
  }
  return write(s, &f, sizeof f) == static_cast<ssize_t>(sizeof f);
}

/// Injects an error frame (CAN_ERR_FLAG | classes) with controller byte and counters.
inline bool inject_error(int s, std::uint32_t classes, std::uint8_t controller = 0,
                         std::uint8_t tx = 0, std::uint8_t rx = 0) {
  const std::uint8_t data[8] = {0, controller, 0, 0, 0, 0, tx, rx};
  return raw_send(s, CAN_ERR_FLAG | classes, 8, data);
}

/// Receives one frame, waiting on the socket up to `guard` (a stall guard, not a timing
/// check): true with `frame`, false when nothing came. Receive errors are returned in `error`.
inline bool receive_within(port::linux_::SocketCanBus& bus, hal::CanFrame& frame,
                           Status* error = nullptr,
                           std::chrono::milliseconds guard = std::chrono::milliseconds(3000)) {
  const auto deadline = std::chrono::steady_clock::now() + guard;
  for (;;) {
    hal::CanBus& port = bus;
    const auto r = port.receive(frame);
    if (!r.ok()) {
      if (error != nullptr) {
        *error = r.status();
      }
      return false;
    }
    if (r.value()) {
      return true;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      return false;
    }
    pollfd p{bus.native_handle(), POLLIN, 0};
    poll(&p, 1, static_cast<int>(left.count() < 100 ? left.count() : 100));
  }
}

/// Frames the kernel dropped before any socket saw them: the per-CPU input backlog
/// (netdev_max_backlog) that vcan and the SJA1000 driver feed overflows when a busy VM does not
/// run its softirq in time; /proc/net/softnet_stat column 2 counts them (in hex), SO_RXQ_OVFL
/// does not.
inline std::uint64_t softnet_drops() {
  std::FILE* f = std::fopen("/proc/net/softnet_stat", "r");
  if (f == nullptr) return 0;
  std::uint64_t total = 0;
  unsigned processed = 0;
  unsigned dropped = 0;
  char rest[512];
  while (std::fscanf(f, "%x %x", &processed, &dropped) == 2) {
    total += dropped;
    if (std::fgets(rest, sizeof rest, f) == nullptr) break;
  }
  std::fclose(f);
  return total;
}

/// The folder for logs that outlive the VM (SPB_VM_OUT), else /tmp.
inline std::string vm_out_dir() {
  const char* d = std::getenv("SPB_VM_OUT");
  return d != nullptr ? d : "/tmp";
}

/// Starts `args` (args[0] a path) as a child process; its pid, or -1.
inline pid_t spawn_process(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return -1;
  return pid;
}

/// Sends SIGTERM to a child started by spawn_process and waits: its exit status, or -1 when
/// it did not exit normally.
inline int stop_process(pid_t pid) {
  if (pid <= 0) return -1;
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/// `candump -L` of one interface into a log file, for the independent checker. It writes to
/// a local file with a 4 MiB socket buffer (the VM's shared folder is too slow to keep up,
/// and a busy emulated CPU would otherwise make the socket drop frames); stop() ends it and
/// copies the log to `path`.
class CandumpRecorder {
 public:
  CandumpRecorder(const std::string& iface, std::string path)
      : path_(std::move(path)), local_("/tmp/spb-candump-" + std::to_string(getpid()) + ".log") {
    pid_ = spawn_process({"/bin/sh", "-c", "exec candump -L -r 4194304 " + iface + " > " + local_});
    usleep(200'000);  // candump is listening before the caller starts the traffic
  }
  ~CandumpRecorder() { stop(); }
  CandumpRecorder(const CandumpRecorder&) = delete;
  CandumpRecorder& operator=(const CandumpRecorder&) = delete;
  /// Ends the recording; true when the log reached `path`.
  bool stop() {
    if (pid_ <= 0) return copied_;
    usleep(100'000);  // the last frames reach the log
    stop_process(pid_);
    pid_ = -1;
    copied_ = std::system(("cp " + local_ + " " + path_ + " && rm -f " + local_).c_str()) == 0;
    return copied_;
  }

 private:
  std::string path_;
  std::string local_;
  pid_t pid_ = -1;
  bool copied_ = false;
};

/// Runs a shell command (VM setup such as 'ip link add'); true when it exits 0.
inline bool shell(const std::string& command) { return std::system(command.c_str()) == 0; }

}  // namespace spb::test
