// `spb virtual-arm`: seven (or --nodes) PRL+-like CiA 402 drives on a SocketCAN interface, for
// hardware-in-the-loop runs of `spb run --drives canopen` against vcan, with scheduled fault
// injection. Runs at 1 kHz on the monotonic clock until --duration elapses or SIGINT/SIGTERM.

#include <linux/can.h>
#include <linux/can/error.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>

#include "spb/commands.hpp"
#include "spb/port/linux/rt_setup.hpp"
#include "spb/port/linux/socket_can_bus.hpp"
#include "spb/port/sim/virtual_prl_arm.hpp"

namespace spb::app {

namespace {

using Clock = std::chrono::steady_clock;

constexpr const char* kUsage =
    "usage: spb virtual-arm --iface IFACE [--nodes N] [--first-node ID] [--duration S]\n"
    "                       [--initial-deg A,B,...] [--fault-clock start|enabled] [--rt]\n"
    "                       [--mode-delay-ms MS] [--left-over] [FAULT...]\n"
    "Simulates PRL+-like CiA 402 drives (node ids ID..ID+N-1, default 3..9) on IFACE.\n"
    "--mode-delay-ms: time from writing 0x6060 until 0x6061 shows the mode (default 30).\n"
    "--left-over: power on with what another tool left (0x604C = 1/24000, 0x60C2 = 10 ms,\n"
    "0x200E = 100) instead of the DCF's defaults.\n"
    "--initial-deg sets the joints' starting positions in degrees (default all 0).\n"
    "--rt locks memory and runs SCHED_FIFO priority 70 (below spb run --rt), as drive firmware\n"
    "would not be starved by the host; a failed step is reported and the arm runs anyway.\n"
    "Faults (J = joint index from 0, T = seconds on the fault clock, D = duration in seconds).\n"
    "The fault clock starts with the program (--fault-clock start, the default) or when every\n"
    "node first reaches Operation Enabled (--fault-clock enabled), which makes T independent\n"
    "of how long the master's start-up takes:\n"
    "  --silent J@T[:D]          node stops talking and listening (for D s, default forever)\n"
    "  --reset J@T               node resets (sends a boot-up message)\n"
    "  --emcy J@T[:CODE]         EMCY with CODE (hex, default 2310) and the drive faults\n"
    "  --fault-bit J@T           drive faults without an EMCY\n"
    "  --drop-pdos J@T:N         node skips its TPDOs for N SYNCs\n"
    "  --wrong-pdo-length J@T[:D] TPDO3 sent with 6 bytes instead of 8\n"
    "  --bus-off T[:D]           error frame 'bus-off' on IFACE, 'restarted' D s later (0.2)\n"
    "  --sdo-mute J              node never answers SDO requests\n"
    "  --sdo-abort J:INDEX       node aborts SDO requests for INDEX (hex)\n";

enum class FaultKind { Silent, Reset, Emcy, FaultBit, DropPdos, WrongPdoLength, BusOff };

struct Fault {
  FaultKind kind;
  int joint = 0;
  double at = 0.0;
  double duration = -1.0;   // < 0: forever (where it applies)
  unsigned long value = 0;  // EMCY code, PDO count
  bool started = false;
  bool ended = false;
};

std::atomic<bool> g_stop{false};

void on_signal(int) { g_stop.store(true); }

bool parse_number(const char* s, double& out, const char** end) {
  char* e = nullptr;
  errno = 0;
  out = std::strtod(s, &e);
  if (e == s || errno != 0 || !(out >= 0.0)) return false;
  *end = e;
  return true;
}

// Parses "J@T[:X]" (with_joint) or "T[:X]"; X lands in `extra` (hex when hex_extra).
bool parse_fault(const char* arg, bool with_joint, bool hex_extra, Fault& f, double& extra, bool& has_extra) {
  const char* p = arg;
  if (with_joint) {
    char* e = nullptr;
    const long j = std::strtol(p, &e, 10);
    if (e == p || *e != '@' || j < 0) return false;
    f.joint = static_cast<int>(j);
    p = e + 1;
  }
  if (!parse_number(p, f.at, &p)) return false;
  has_extra = false;
  if (*p == ':') {
    ++p;
    char* e = nullptr;
    if (hex_extra) {
      extra = static_cast<double>(std::strtoul(p, &e, 16));
    } else {
      extra = std::strtod(p, &e);
    }
    if (e == p || *e != '\0' || !(extra >= 0.0)) return false;
    has_extra = true;
    return true;
  }
  return *p == '\0';
}

bool all_enabled(port::sim::VirtualPrlArm& arm) {
  for (int i = 0; i < arm.nodes(); ++i) {
    if (arm.node(i).drive_state() != hal::canopen::Cia402State::OperationEnabled) return false;
  }
  return true;
}

bool send_error_frame(const char* iface, std::uint32_t error_class) {
  const int fd = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd < 0) return false;
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(::if_nametoindex(iface));
  bool ok = addr.can_ifindex != 0 && ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0;
  if (ok) {
    can_frame frame{};
    frame.can_id = CAN_ERR_FLAG | error_class;
    frame.len = CAN_ERR_DLC;
    ok = ::write(fd, &frame, sizeof(frame)) == static_cast<ssize_t>(sizeof(frame));
  }
  ::close(fd);
  return ok;
}

void apply(Fault& f, port::sim::VirtualPrlArm& arm, const char* iface, hal::Nanoseconds now, bool start) {
  port::sim::VirtualPrlNode& node = arm.node(f.joint);
  switch (f.kind) {
    case FaultKind::Silent: node.set_silent(start); break;
    case FaultKind::Reset: node.reset(now); break;
    case FaultKind::Emcy: node.inject_emcy(static_cast<std::uint16_t>(f.value)); break;
    case FaultKind::FaultBit: node.inject_fault_bit(); break;
    case FaultKind::DropPdos: node.drop_tpdos(static_cast<int>(f.value)); break;
    case FaultKind::WrongPdoLength: node.set_tpdo3_length(start ? 6 : 0); break;
    case FaultKind::BusOff:
      if (!send_error_frame(iface, start ? CAN_ERR_BUSOFF : CAN_ERR_RESTARTED)) {
        std::fprintf(stderr, "spb virtual-arm: cannot send an error frame on %s: %s\n", iface, std::strerror(errno));
      }
      break;
  }
  std::printf("t=%.3f %s fault %d on joint %d\n", static_cast<double>(now.count()) * 1e-9, start ? "start" : "end",
              static_cast<int>(f.kind), f.joint);
  std::fflush(stdout);
}

}  // namespace

int virtual_arm_main(int argc, char** argv) {
  const char* iface = nullptr;
  bool faults_from_enabled = false;
  bool rt = false;
  port::sim::VirtualPrlConfig config;
  double duration = -1.0;
  std::array<Fault, 32> faults{};
  std::size_t fault_count = 0;
  std::array<int, 8> sdo_mute{};
  std::array<std::pair<int, unsigned long>, 8> sdo_abort{};
  std::size_t mute_count = 0, abort_count = 0;
  std::array<double, port::sim::VirtualPrlArm::kMaxNodes> initial_deg{};

  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    if (std::strcmp(a, "--help") == 0 || std::strcmp(a, "-h") == 0) {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (std::strcmp(a, "--rt") == 0) {
      rt = true;
      continue;
    }
    if (std::strcmp(a, "--left-over") == 0) {
      config.left_over = true;
      continue;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "spb virtual-arm: %s needs a value\n%s", a, kUsage);
      return 2;
    }
    const char* v = argv[++i];
    auto bad = [&](const char* what) {
      std::fprintf(stderr, "spb virtual-arm: %s '%s': %s\n", a, v, what);
      return 2;
    };
    if (std::strcmp(a, "--iface") == 0) {
      iface = v;
      continue;
    }
    if (std::strcmp(a, "--fault-clock") == 0) {
      if (std::strcmp(v, "start") != 0 && std::strcmp(v, "enabled") != 0) return bad("expected start or enabled");
      faults_from_enabled = v[0] == 'e';
      continue;
    }
    if (std::strcmp(a, "--nodes") == 0 || std::strcmp(a, "--first-node") == 0) {
      char* e = nullptr;
      const long n = std::strtol(v, &e, 10);
      if (e == v || *e != '\0') return bad("not an integer");
      if (a[2] == 'n') {
        if (n < 1 || n > port::sim::VirtualPrlArm::kMaxNodes) return bad("must be 1..8");
        config.nodes = static_cast<int>(n);
      } else {
        if (n < 2 || n > 120) return bad("must be 2..120");
        config.first_node = static_cast<std::uint8_t>(n);
      }
      continue;
    }
    if (std::strcmp(a, "--initial-deg") == 0) {
      const char* p = v;
      for (std::size_t k = 0; k < initial_deg.size(); ++k) {
        char* e = nullptr;
        initial_deg[k] = std::strtod(p, &e);
        if (e == p || !std::isfinite(initial_deg[k]) || std::abs(initial_deg[k]) > 170.0) {
          return bad("expected comma-separated degrees within +-170");
        }
        if (*e == '\0') break;
        if (*e != ',') return bad("expected comma-separated degrees");
        p = e + 1;
      }
      continue;
    }
    if (std::strcmp(a, "--mode-delay-ms") == 0) {
      double ms = 0.0;
      const char* e = nullptr;
      if (!parse_number(v, ms, &e) || *e != '\0' || ms > 10000.0) return bad("expected 0..10000 ms");
      config.mode_delay = std::chrono::duration_cast<hal::Nanoseconds>(std::chrono::duration<double, std::milli>(ms));
      continue;
    }
    if (std::strcmp(a, "--duration") == 0) {
      const char* e = nullptr;
      if (!parse_number(v, duration, &e) || *e != '\0') return bad("not a non-negative number of seconds");
      continue;
    }
    if (std::strcmp(a, "--sdo-mute") == 0) {
      char* e = nullptr;
      const long j = std::strtol(v, &e, 10);
      if (e == v || *e != '\0' || j < 0 || mute_count == sdo_mute.size()) return bad("not a joint index");
      sdo_mute[mute_count++] = static_cast<int>(j);
      continue;
    }
    if (std::strcmp(a, "--sdo-abort") == 0) {
      char* e = nullptr;
      const long j = std::strtol(v, &e, 10);
      if (e == v || *e != ':' || j < 0 || abort_count == sdo_abort.size()) return bad("expected J:INDEX");
      const char* idx = e + 1;
      const unsigned long index = std::strtoul(idx, &e, 16);
      if (e == idx || *e != '\0' || index == 0 || index > 0xFFFF) return bad("expected J:INDEX (hex)");
      sdo_abort[abort_count++] = {static_cast<int>(j), index};
      continue;
    }
    struct Option {
      const char* name;
      FaultKind kind;
      bool joint;
      bool hex;
    };
    static constexpr Option kOptions[] = {
        {"--silent", FaultKind::Silent, true, false},     {"--reset", FaultKind::Reset, true, false},
        {"--emcy", FaultKind::Emcy, true, true},          {"--fault-bit", FaultKind::FaultBit, true, false},
        {"--drop-pdos", FaultKind::DropPdos, true, false}, {"--wrong-pdo-length", FaultKind::WrongPdoLength, true, false},
        {"--bus-off", FaultKind::BusOff, false, false},
    };
    const Option* option = nullptr;
    for (const Option& o : kOptions) {
      if (std::strcmp(a, o.name) == 0) option = &o;
    }
    if (option == nullptr) {
      std::fprintf(stderr, "spb virtual-arm: unknown option '%s'\n%s", a, kUsage);
      return 2;
    }
    if (fault_count == faults.size()) return bad("too many faults (32 at most)");
    Fault f{option->kind};
    double extra = 0.0;
    bool has_extra = false;
    if (!parse_fault(v, option->joint, option->hex, f, extra, has_extra)) {
      return bad(option->joint ? "expected J@T[:X]" : "expected T[:D]");
    }
    switch (f.kind) {
      case FaultKind::Emcy: f.value = has_extra ? static_cast<unsigned long>(extra) : 0x2310UL; break;
      case FaultKind::DropPdos:
        if (!has_extra || extra < 1.0) return bad("expected J@T:N with N >= 1");
        f.value = static_cast<unsigned long>(extra);
        break;
      case FaultKind::BusOff: f.duration = has_extra ? extra : 0.2; break;
      case FaultKind::Silent:
      case FaultKind::WrongPdoLength: f.duration = has_extra ? extra : -1.0; break;
      case FaultKind::Reset:
      case FaultKind::FaultBit:
        if (has_extra) return bad("takes no :X part");
        break;
    }
    faults[fault_count++] = f;
  }
  if (iface == nullptr) {
    std::fprintf(stderr, "spb virtual-arm: --iface is required\n%s", kUsage);
    return 2;
  }
  for (std::size_t i = 0; i < fault_count; ++i) {
    if (faults[i].joint >= config.nodes) {
      std::fprintf(stderr, "spb virtual-arm: fault on joint %d but only %d nodes\n", faults[i].joint, config.nodes);
      return 2;
    }
  }

  static port::linux_::SocketCanBus bus;
  port::linux_::SocketCanConfig can_config;
  can_config.interface = iface;
  const Status opened = bus.open(can_config);
  if (!opened.ok()) {
    std::fprintf(stderr, "spb virtual-arm: cannot open %s: %s (%s)\n", iface, to_string(opened.error()),
                 bus.error_message());
    return 1;
  }
  static port::sim::VirtualPrlArm arm(bus, config);
  for (int i = 0; i < arm.nodes(); ++i) arm.node(i).set_position_mdeg(initial_deg[static_cast<std::size_t>(i)] * 1000.0);
  for (std::size_t i = 0; i < mute_count; ++i) {
    if (sdo_mute[i] < arm.nodes()) arm.node(sdo_mute[i]).set_sdo_mute(true);
  }
  for (std::size_t i = 0; i < abort_count; ++i) {
    if (sdo_abort[i].first < arm.nodes()) {
      arm.node(sdo_abort[i].first).abort_sdo_index(static_cast<std::uint16_t>(sdo_abort[i].second));
    }
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  if (rt) {
    port::linux_::RtOptions options;
    options.lock_memory = true;
    options.timer_slack_1ns = true;
    options.fifo_priority = 70;
    (void)port::linux_::print_rt_failures(port::linux_::apply_rt_setup(options), stderr, "spb virtual-arm: warning: ");
  }

  const Clock::time_point start = Clock::now();
  auto elapsed = [&] { return std::chrono::duration_cast<hal::Nanoseconds>(Clock::now() - start); };
  arm.power_on(elapsed());
  std::printf("spb virtual-arm: %d nodes (ids %d..%d) on %s\n", arm.nodes(), config.first_node,
              config.first_node + arm.nodes() - 1, iface);
  std::fflush(stdout);
  timespec next{};
  ::clock_gettime(CLOCK_MONOTONIC, &next);
  bool fault_clock_running = !faults_from_enabled;
  hal::Nanoseconds fault_epoch{0};
  while (!g_stop.load()) {
    const hal::Nanoseconds now = elapsed();
    if (duration >= 0.0 && static_cast<double>(now.count()) * 1e-9 >= duration) break;
    if (!fault_clock_running && all_enabled(arm)) {
      fault_clock_running = true;
      fault_epoch = now;
      std::printf("t=%.3f every node operation enabled: fault clock started\n", static_cast<double>(now.count()) * 1e-9);
      std::fflush(stdout);
    }
    const double t = static_cast<double>((now - fault_epoch).count()) * 1e-9;
    for (std::size_t i = 0; i < fault_count && fault_clock_running; ++i) {
      Fault& f = faults[i];
      if (!f.started && t >= f.at) {
        f.started = true;
        apply(f, arm, iface, now, true);
      }
      if (f.started && !f.ended && f.duration >= 0.0 && t >= f.at + f.duration) {
        f.ended = true;
        apply(f, arm, iface, now, false);
      }
    }
    if (!arm.update(now)) {
      // Bus-off reported by the socket: keep running; the kernel restarts the controller.
    }
    next.tv_nsec += 1'000'000;
    if (next.tv_nsec >= 1'000'000'000) {
      next.tv_nsec -= 1'000'000'000;
      ++next.tv_sec;
    }
    ::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
  }
  for (int i = 0; i < arm.nodes(); ++i) {
    const auto& n = arm.node(i);
    std::printf("joint %d node %d: nmt 0x%02x, %s, position %.0f mdeg, master heartbeat %s, sync timeouts %d\n", i,
                n.id(), static_cast<unsigned>(n.nmt_state()), hal::canopen::to_string(n.drive_state()),
                n.position_mdeg(), n.master_heartbeat_lost() ? "lost" : "ok", n.sync_timeouts());
  }
  return 0;
}

}  // namespace spb::app
