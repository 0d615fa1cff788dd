// can_pipe: forwards classic CAN frames between a SocketCAN interface and stdin/stdout as text
// lines, the CAN channel of the independent peer (peer.js), so that no native socketcan npm
// addon is needed. One frame a line in cansend's notation, 11-bit id and hex data:
// "183#0A1B" (id 0x183, two bytes), "080#" (no data). Frames read from the interface go to
// stdout, lines read from stdin are sent; the program ends when stdin closes. The first line
// on stdout, "open IFACE", says the socket is bound (frames sent before it are lost). A line that is
// not a frame, or a frame the interface refuses, is reported on stderr and skipped.
// Usage: can_pipe IFACE

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <optional>
#include <string>

namespace {

int open_socket(const char* iface) {
  const int s = socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (s < 0) return -1;
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(if_nametoindex(iface));
  if (addr.can_ifindex == 0 || bind(s, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    close(s);
    return -1;
  }
  return s;
}

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

std::optional<can_frame> parse_line(const std::string& line) {
  const auto hash = line.find('#');
  if (hash == std::string::npos || hash == 0 || hash > 3) return std::nullopt;
  can_frame f{};
  for (std::size_t i = 0; i < hash; ++i) {
    const int d = hex_digit(line[i]);
    if (d < 0) return std::nullopt;
    f.can_id = f.can_id * 16 + static_cast<canid_t>(d);
  }
  const std::size_t digits = line.size() - hash - 1;
  if (f.can_id > CAN_SFF_MASK || digits % 2 != 0 || digits > 16) return std::nullopt;
  f.len = static_cast<__u8>(digits / 2);
  for (std::size_t i = 0; i < f.len; ++i) {
    const int hi = hex_digit(line[hash + 1 + 2 * i]);
    const int lo = hex_digit(line[hash + 2 + 2 * i]);
    if (hi < 0 || lo < 0) return std::nullopt;
    f.data[i] = static_cast<__u8>(hi * 16 + lo);
  }
  return f;
}

void print_frame(const can_frame& f) {
  if ((f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) != 0 || f.len > 8) return;
  std::printf("%03X#", static_cast<unsigned>(f.can_id));
  for (int i = 0; i < f.len; ++i) std::printf("%02X", f.data[i]);
  std::fputc('\n', stdout);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: can_pipe IFACE\n");
    return 2;
  }
  const int s = open_socket(argv[1]);
  if (s < 0) {
    std::fprintf(stderr, "can_pipe: cannot open %s: %s\n", argv[1], std::strerror(errno));
    return 1;
  }
  std::printf("open %s\n", argv[1]);
  std::fflush(stdout);
  std::string pending;
  for (;;) {
    pollfd p[2] = {{s, POLLIN, 0}, {STDIN_FILENO, POLLIN, 0}};
    if (poll(p, 2, -1) < 0) {
      if (errno == EINTR) continue;
      std::perror("can_pipe: poll");
      return 1;
    }
    if ((p[0].revents & POLLIN) != 0) {
      can_frame f{};
      if (read(s, &f, sizeof f) == static_cast<ssize_t>(sizeof f)) print_frame(f);
    }
    if ((p[1].revents & (POLLIN | POLLHUP)) != 0) {
      char buffer[512];
      const ssize_t n = read(STDIN_FILENO, buffer, sizeof buffer);
      if (n <= 0) return 0;
      pending.append(buffer, static_cast<std::size_t>(n));
      for (auto eol = pending.find('\n'); eol != std::string::npos; eol = pending.find('\n')) {
        std::string line = pending.substr(0, eol);
        pending.erase(0, eol + 1);
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (line.empty()) continue;
        const auto f = parse_line(line);
        if (!f) {
          std::fprintf(stderr, "can_pipe: not a frame: '%s'\n", line.c_str());
        } else if (write(s, &*f, sizeof *f) != static_cast<ssize_t>(sizeof *f)) {
          std::fprintf(stderr, "can_pipe: send %s failed: %s\n", line.c_str(), std::strerror(errno));
        }
      }
    }
  }
}
