// `spb virtual-arm`: seven (or --nodes) PRL+-like CiA 402 drives on a SocketCAN interface, for
// hardware-in-the-loop runs of `spb run --drives canopen` against vcan, with scheduled fault
// injection. Runs at 1 kHz on the monotonic clock until --duration elapses or SIGINT/SIGTERM.

#include <linux/can.h>
#include <linux/can/error.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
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
#include <string_view>

#include "spb/commands.hpp"
#include "spb/drive_config_file.hpp"
#include "spb/port/linux/rt_setup.hpp"
#include "spb/port/linux/socket_can_bus.hpp"
#include "spb/port/sim/virtual_prl_arm.hpp"
#include "spb/printable.hpp"
#include "spb/strict_number.hpp"

namespace spb::app {

namespace {

using Clock = std::chrono::steady_clock;

constexpr const char* kUsage =
    "usage: spb virtual-arm --iface IFACE [--nodes N] [--first-node ID] [--duration S]\n"
    "                       [--initial-deg A,B,...] [--fault-clock start|enabled] [--rt]\n"
    "                       [--mode-delay-ms MS] [--left-over] [--csp]\n"
    "                       [--following-error-window MDEG] [--drive-config FILE] [FAULT...]\n"
    "Simulates PRL+-like CiA 402 drives (node ids ID..ID+N-1, default 3..9) on IFACE.\n"
    "--mode-delay-ms: time from writing 0x6060 until 0x6061 shows the mode (default 30).\n"
    "--left-over: power on with what another tool left (0x604C = 1/24000, 0x60C2 = 10 ms,\n"
    "0x200E = 100) instead of the DCF's defaults.\n"
    "--csp: the drives also support cyclic synchronous position (0x6502 bit 7, 0x6060 = 8,\n"
    "0x607A in RPDO1); without it they refuse csp as a PRL+ does. In csp a drive follows\n"
    "0x607A only in Operation Enabled and faults on a target further from the last one than\n"
    "its maximum velocity allows in one 0x60C2 period (EMCY 8400) or on a following error\n"
    "beyond 0x6065 (EMCY 8611, statusword bit 13).\n"
    "--following-error-window: 0x6065 at power-on in milli-degrees (default 2000).\n"
    "--drive-config FILE: the drive configuration spb run is given (config/prl_plus.dcf's\n"
    "format); a file selecting csp (0x6060 = 8) makes the drives support it, its 0x6065 is\n"
    "their power-on window; a bad file is refused as FILE:LINE: why.\n"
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

constexpr double kMaxSeconds = 1e6;  // fault times, durations and --duration (s)

// A joint index from 0 to VirtualPrlArm::kMaxNodes - 1.
bool parse_joint(std::string_view text, int& joint) {
  std::int64_t j = 0;
  if (!parse_integer(text, 0, port::sim::VirtualPrlArm::kMaxNodes - 1, j)) return false;
  joint = static_cast<int>(j);
  return true;
}

// Parses "J@T[:X]" (with_joint) or "T[:X]"; X lands in `extra` (hex up to 0xFFFF when hex_extra).
bool parse_fault(std::string_view arg, bool with_joint, bool hex_extra, Fault& f, double& extra, bool& has_extra) {
  if (with_joint) {
    const std::size_t at = arg.find('@');
    if (at == std::string_view::npos || !parse_joint(arg.substr(0, at), f.joint)) return false;
    arg.remove_prefix(at + 1);
  }
  const std::size_t colon = arg.find(':');
  if (!parse_decimal_in(arg.substr(0, colon), 0.0, kMaxSeconds, f.at)) return false;
  has_extra = colon != std::string_view::npos;
  if (!has_extra) return true;
  std::uint64_t code = 0;
  if (!hex_extra) return parse_decimal_in(arg.substr(colon + 1), 0.0, kMaxSeconds, extra);
  if (!parse_hex(arg.substr(colon + 1), 0xFFFF, code)) return false;
  extra = static_cast<double>(code);
  return true;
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
  std::array<std::pair<int, std::uint64_t>, 8> sdo_abort{};
  std::size_t mute_count = 0, abort_count = 0;
  std::array<double, port::sim::VirtualPrlArm::kMaxNodes> initial_deg{};
  std::size_t initial_count = 0;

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
    if (std::strcmp(a, "--csp") == 0) {
      config.csp = true;
      continue;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "spb virtual-arm: %s needs a value (see spb virtual-arm --help)\n", in_quotes(a).c_str());
      return 2;
    }
    const char* v = argv[++i];
    auto bad = [&](const char* what) {
      std::fprintf(stderr, "spb virtual-arm: %s %s: %s\n", in_quotes(a).c_str(), in_quotes(v).c_str(), what);
      return 2;
    };
    if (std::strcmp(a, "--iface") == 0) {
      if (v[0] == '\0' || std::strlen(v) >= IFNAMSIZ) return bad("expected an interface name of 1 to 15 characters");
      iface = v;
      continue;
    }
    if (std::strcmp(a, "--fault-clock") == 0) {
      if (std::strcmp(v, "start") != 0 && std::strcmp(v, "enabled") != 0) return bad("expected start or enabled");
      faults_from_enabled = v[0] == 'e';
      continue;
    }
    if (std::strcmp(a, "--nodes") == 0 || std::strcmp(a, "--first-node") == 0) {
      std::int64_t n = 0;
      if (a[2] == 'n') {
        if (!parse_integer(v, 1, port::sim::VirtualPrlArm::kMaxNodes, n)) return bad("expected an integer 1..8");
        config.nodes = static_cast<int>(n);
      } else {
        if (!parse_integer(v, 2, 120, n)) return bad("expected an integer 2..120");
        config.first_node = static_cast<std::uint8_t>(n);
      }
      continue;
    }
    if (std::strcmp(a, "--initial-deg") == 0) {
      std::string_view rest = v;
      for (initial_count = 0; initial_count < initial_deg.size(); ++initial_count) {
        const std::size_t comma = rest.find(',');
        if (!parse_decimal_in(rest.substr(0, comma), -170.0, 170.0, initial_deg[initial_count])) {
          return bad("expected comma-separated degrees within +-170");
        }
        rest.remove_prefix(comma == std::string_view::npos ? rest.size() : comma + 1);
        if (comma == std::string_view::npos) break;
      }
      if (initial_count == initial_deg.size()) return bad("more values than the 8 nodes at most");
      ++initial_count;
      continue;
    }
    if (std::strcmp(a, "--mode-delay-ms") == 0) {
      double ms = 0.0;
      if (!parse_decimal_in(v, 0.0, 10000.0, ms)) return bad("expected 0..10000 ms");
      config.mode_delay = std::chrono::duration_cast<hal::Nanoseconds>(std::chrono::duration<double, std::milli>(ms));
      continue;
    }
    if (std::strcmp(a, "--drive-config") == 0) {
      hal::canopen::DriveConfigFile file;
      std::string error;
      if (!load_drive_config(v, file, error)) {
        std::fprintf(stderr, "spb virtual-arm: %s\n", error.c_str());
        return 2;
      }
      if (file.mode == hal::canopen::OperationMode::CyclicSyncPosition) config.csp = true;
      if (file.following_error_window_mdeg != 0) config.following_error_window_mdeg = file.following_error_window_mdeg;
      continue;
    }
    if (std::strcmp(a, "--following-error-window") == 0) {
      std::int64_t window = 0;
      if (!parse_integer(v, 1, 360000, window)) return bad("expected whole milli-degrees 1..360000");
      config.following_error_window_mdeg = static_cast<std::uint32_t>(window);
      continue;
    }
    if (std::strcmp(a, "--duration") == 0) {
      if (!parse_decimal_in(v, 0.0, kMaxSeconds, duration)) return bad("expected seconds from 0 to 1e6");
      continue;
    }
    if (std::strcmp(a, "--sdo-mute") == 0) {
      if (mute_count == sdo_mute.size()) return bad("given more than 8 times");
      if (!parse_joint(v, sdo_mute[mute_count])) return bad("expected a joint index 0..7");
      ++mute_count;
      continue;
    }
    if (std::strcmp(a, "--sdo-abort") == 0) {
      const std::string_view text = v;
      const std::size_t colon = text.find(':');
      std::uint64_t index = 0;
      if (abort_count == sdo_abort.size()) return bad("given more than 8 times");
      if (colon == std::string_view::npos || !parse_joint(text.substr(0, colon), sdo_abort[abort_count].first) ||
          !parse_hex(text.substr(colon + 1), 0xFFFF, index) || index == 0) {
        return bad("expected J:INDEX (joint 0..7, INDEX hex 1..FFFF)");
      }
      sdo_abort[abort_count++].second = index;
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
      std::fprintf(stderr, "spb virtual-arm: unknown option %s (see spb virtual-arm --help)\n", in_quotes(a).c_str());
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
        if (!has_extra || extra < 1.0 || extra != std::floor(extra)) return bad("expected J@T:N with whole N >= 1");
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
    std::fprintf(stderr, "spb virtual-arm: --iface is required (see spb virtual-arm --help)\n");
    return 2;
  }
  int highest_joint = -1;
  for (std::size_t i = 0; i < fault_count; ++i) highest_joint = std::max(highest_joint, faults[i].joint);
  for (std::size_t i = 0; i < mute_count; ++i) highest_joint = std::max(highest_joint, sdo_mute[i]);
  for (std::size_t i = 0; i < abort_count; ++i) highest_joint = std::max(highest_joint, sdo_abort[i].first);
  if (highest_joint >= config.nodes) {
    std::fprintf(stderr, "spb virtual-arm: an option names joint %d but there are only %d nodes (joints 0..%d)\n",
                 highest_joint, config.nodes, config.nodes - 1);
    return 2;
  }
  if (static_cast<int>(initial_count) > config.nodes) {
    std::fprintf(stderr, "spb virtual-arm: --initial-deg has %zu values but there are only %d nodes\n", initial_count,
                 config.nodes);
    return 2;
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
  for (std::size_t i = 0; i < mute_count; ++i) arm.node(sdo_mute[i]).set_sdo_mute(true);
  for (std::size_t i = 0; i < abort_count; ++i) {
    arm.node(sdo_abort[i].first).abort_sdo_index(static_cast<std::uint16_t>(sdo_abort[i].second));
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
  std::printf("spb virtual-arm: %d nodes (ids %d..%d) on %s%s\n", arm.nodes(), config.first_node,
              config.first_node + arm.nodes() - 1, iface, config.csp ? ", csp supported" : "");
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
