#pragma once
// The independent CANopen peer (tests/hil/peer/peer.js: npm canopen on a CAN interface through
// can_pipe) as a child process of a hil test: commands go to its stdin, its report lines are
// collected from its stdout. See peer.js for the line protocol.

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

extern "C" char** environ;

namespace spb::test {

class PeerProcess {
 public:
  /// Starts `node peer.js MODULES CAN_PIPE IFACE NODE EDS` (EDS "-" for a bare SDO client).
  PeerProcess(const std::string& peer_js, const std::string& modules, const std::string& can_pipe,
              const std::string& iface, int node, const std::string& eds) {
    int in[2];
    int out[2];
    if (pipe(in) != 0 || pipe(out) != 0) return;
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, in[0], STDIN_FILENO);
    posix_spawn_file_actions_adddup2(&actions, out[1], STDOUT_FILENO);
    for (int fd : {in[0], in[1], out[0], out[1]}) posix_spawn_file_actions_addclose(&actions, fd);
    std::vector<std::string> args = {"node", peer_js, modules, can_pipe, iface, std::to_string(node), eds};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawnp(&pid_, "node", &actions, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&actions);
    close(in[0]);
    close(out[1]);
    stdin_ = in[1];
    stdout_ = out[0];
    fcntl(stdout_, F_SETFL, fcntl(stdout_, F_GETFL) | O_NONBLOCK);
  }
  ~PeerProcess() {
    if (stdin_ >= 0) close(stdin_);  // peer.js ends when its stdin closes
    if (pid_ > 0) {
      for (int i = 0; i < 100 && waitpid(pid_, nullptr, WNOHANG) == 0; ++i) usleep(50'000);
      if (waitpid(pid_, nullptr, WNOHANG) == 0) {
        kill(pid_, SIGKILL);
        waitpid(pid_, nullptr, 0);
      }
    }
    if (stdout_ >= 0) close(stdout_);
  }
  PeerProcess(const PeerProcess&) = delete;
  PeerProcess& operator=(const PeerProcess&) = delete;

  [[nodiscard]] bool started() const { return pid_ > 0; }

  /// Sends one command line.
  bool send(const std::string& line) {
    const std::string l = line + "\n";
    return write(stdin_, l.data(), l.size()) == static_cast<ssize_t>(l.size());
  }

  /// Reads what the peer has written so far, without waiting (call it often: the peer blocks
  /// when its stdout pipe is full).
  void poll_lines() {
    char buffer[4096];
    for (;;) {
      const ssize_t n = read(stdout_, buffer, sizeof buffer);
      if (n <= 0) break;
      pending_.append(buffer, static_cast<std::size_t>(n));
    }
    for (auto eol = pending_.find('\n'); eol != std::string::npos; eol = pending_.find('\n')) {
      lines_.push_back(pending_.substr(0, eol));
      pending_.erase(0, eol + 1);
    }
  }

  /// Number of lines received so far: a mark to search from.
  std::size_t mark() {
    poll_lines();
    return lines_.size();
  }

  /// The first line from `from` on that starts with `prefix`, waiting up to `guard` (a stall
  /// guard: the VM is slow), or nothing.
  std::optional<std::string> wait_for(const std::string& prefix, std::size_t from = 0,
                                      std::chrono::milliseconds guard = std::chrono::seconds(20)) {
    const auto deadline = std::chrono::steady_clock::now() + guard;
    for (;;) {
      poll_lines();
      for (std::size_t i = from; i < lines_.size(); ++i) {
        if (lines_[i].rfind(prefix, 0) == 0) return lines_[i];
      }
      if (std::chrono::steady_clock::now() >= deadline) return std::nullopt;
      pollfd p{stdout_, POLLIN, 0};
      ::poll(&p, 1, 20);
    }
  }

  /// The last line from `from` on that starts with `prefix`, without waiting.
  std::optional<std::string> last(const std::string& prefix, std::size_t from = 0) {
    poll_lines();
    for (std::size_t i = lines_.size(); i > from; --i) {
      if (lines_[i - 1].rfind(prefix, 0) == 0) return lines_[i - 1];
    }
    return std::nullopt;
  }

  /// Sends `command` and waits for the reply line starting with `reply`.
  std::optional<std::string> request(const std::string& command, const std::string& reply,
                                     std::chrono::milliseconds guard = std::chrono::seconds(20)) {
    const std::size_t from = mark();
    if (!send(command)) return std::nullopt;
    return wait_for(reply, from, guard);
  }

  /// Everything the peer reported, for failure messages.
  std::string transcript() {
    poll_lines();
    std::string t;
    for (const auto& l : lines_) t += "  peer: " + l + "\n";
    return t;
  }

 private:
  pid_t pid_ = -1;
  int stdin_ = -1;
  int stdout_ = -1;
  std::string pending_;
  std::vector<std::string> lines_;
};

}  // namespace spb::test
