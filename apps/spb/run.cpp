// spb run: the tracking cycle (spb/tracking_cycle.hpp) in real time at 1 kHz on the cyclic
// executive (POSIX clock), against joint drives chosen with --drives. The loop never does I/O:
// telemetry goes through a lock-free ring to a writer thread; operator commands read from
// standard input by another thread come through a second ring; a progress line (terminal only)
// comes from a third. Ctrl-C / SIGTERM / SIGHUP stop on the path (a second one: the joint-space
// stop at once).

#include <poll.h>
#include <net/if.h>
#include <sched.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <numbers>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "spb/atomic_output_file.hpp"
#include "spb/commands.hpp"
#include "spb/cyclic_executive.hpp"
#include "spb/drive_config_file.hpp"
#include "spb/hal/joint_drives.hpp"
#include "spb/joint_move_cycle.hpp"
#include "spb/lwa4d.hpp"
#include "spb/port/linux/posix_clock.hpp"
#include "spb/port/linux/rt_setup.hpp"
#include "spb/port/linux/telemetry_writer.hpp"
#include "spb/run_drives.hpp"
#include "spb/run_log.hpp"
#include "spb/printable.hpp"
#include "spb/spsc_ring.hpp"
#include "spb/stream_feed.hpp"
#include "spb/stream_reader.hpp"
#include "spb/strict_number.hpp"
#include "spb/tasks.hpp"
#include "spb/tracking_cycle.hpp"
#include "spb/trajectory.hpp"

namespace spb::app {
namespace {

constexpr double kPeriod = 0.001;
constexpr std::uint32_t kWatchdogCycles = 10;
constexpr int kRtPriority = 80;
constexpr std::size_t kRtStackPrefault = 256 * 1024;
constexpr std::size_t kRingCapacity = 16384;  // 16 s of records at 1 kHz

using Cycle = TrackingCycle<kLwa4dDofs, double>;
using Drives = hal::JointDrives<kLwa4dDofs, double>;
using MoveCycle = JointMoveCycle<kLwa4dDofs, double>;

constexpr const char* kRunHelp = R"(usage: spb run (WAYPOINTS.csv | --task NAME | --stream PATH) --drives sim [OPTIONS]
       spb run (WAYPOINTS.csv | --task NAME | --stream PATH) --drives canopen --iface IFACE [--mode ip|vl|csp]
               [--drive-config FILE]
               [--first-node ID] [--exchange-ms N] [--stale-exchanges N] [--setpoint-timeout-ms N]
               [OPTIONS]
       spb run --move-to A,B,C,D,E,F,G --drives sim|canopen [...]
       spb run (WAYPOINTS.csv | --task NAME | --stream FILE) --print-start
OPTIONS: [--duration S] [--speed F] [--late-cycles N] [--rt] [--require-rt] [--cpu N]
         [--stop-after-overruns N] [--log FILE] [--move-to-start [--from-deg A,B,C,D,E,F,G]]

Runs the tracking cycle (trajectory clock, reference, workspace controller, joint limits kept
by slowing along the path, jerk-bounded joint commands, supervision and stops) in real time,
one cycle per millisecond on CLOCK_MONOTONIC, against the joint drives named by --drives:
  sim       the kinematic LWA4D of port/sim (no hardware); it starts with its flange on the
            first waypoint
  canopen   the LWA4's seven CiA 402 joint modules on the SocketCAN interface IFACE, node ids
            ID..ID+6 (default 3..9). --mode ip (default): interpolated position, the velocity
            command integrated into 0x60C1 position targets; --mode vl: velocity targets
            0x6042 in milli-degrees/s, which cannot exceed 32.767 degrees/s, so the controller's
            joint velocity limits are capped there; --mode csp: cyclic synchronous position,
            the command integrated into 0x607A targets, for drives that support it (0x6502
            bit 7; a PRL+ does not, and the start-up then fails naming the joint and
            0x6502). --drive-config FILE: the start-up objects and PDO mappings from a
            device configuration file (a CiA 306 DCF subset; config/prl_plus.dcf, installed
            in share/spb, holds the built-in values used without it), its 0x6060 the mode
            and its 0x60C2 equal to --exchange-ms; a bad file is refused as FILE:LINE: why.
            The SYNC and PDO exchange runs every
            --exchange-ms N ms (default 4; a period whose worst-case bus load at 1 Mbit/s is
            over 80 % is refused); a joint whose TPDOs are missing for --stale-exchanges N
            exchanges in a row (default 5) faults the group. Before the loop starts, every
            node is reset, configured by SDO (heartbeats, sync timeout, PDO mappings read
            back, mode) and enabled; the drives quick-stop on their own if the master's
            heartbeat stops for 300 ms or their set-points for --setpoint-timeout-ms N ms
            (0x200E, a whole number of 2 to 255 exchange periods, rounded down; without
            it, 100 ms and at least 2 periods, or the --drive-config file's 0x200E). The
            arm must already stand at the start configuration (the flange within 1 mm and
            0.5 degrees of the first waypoint; --print-start prints it), or give
            --move-to-start.
--move-to-start first moves the arm from wherever it stands to the start configuration in
joint space (spb/joint_move_cycle.hpp: all joints start and stop together, time-optimal
within 95 % of each joint's velocity, acceleration and jerk limits, every command within
them), in the same 1 kHz loop, then runs the task; a stop during the move brings the arm to
rest, jerk-bounded, and ends the run. With --drives sim, --from-deg says where the simulated
arm stands (degrees, joint 1 first; default all 0).
--move-to A,B,C,D,E,F,G is that move alone, to the configuration given (degrees, joint 1
first; `spb move --deg ... --drives ...` runs it), without a task: the run ends when the arm
has arrived (drives disabled, and over CANopen handed back), printing the move's line.
--print-start prints the start configuration (joint angles in degrees, comma-separated, as
`spb virtual-arm --initial-deg` takes them) and exits.
The run ends after --duration S (default: when the trajectory has been followed to its end),
on a stop command, Ctrl-C, SIGTERM or SIGHUP, or on a fault. A stop on request or at the end
is a stop on the path: the speed factor goes to zero under the joint limits, the arm holds on
the path for 0.2 s, then the drives are disabled; a second signal skips to the joint-space
stop. The joint-space stop (the last command ramped to zero, then disable) ends a drive fault
or error, a measurement stale for 5 cycles (canopen: for --stale-exchanges + 1 exchanges), a
non-finite or failed controller output, a release later than --late-cycles N periods
(default 20, for hosts without a real-time kernel; the reference never jumps ahead), a missed watchdog (10 cycles), or with
--stop-after-overruns N after N consecutive overruns (default: overruns are skipped and
counted, never caught up in a burst). A tracking error past 5 mm or 0.05 rad (a target out of
reach, a joint at its limit) stops on the path and says which waypoint or joint.

Operator commands, one per line on standard input while the loop runs: pause, resume,
speed F (F in [0, 1]), stop (not with --stream -). During the move to the start, pause
brings the move to rest (jerk-bounded) and holds there with the drives enabled, resume plans
the rest of the move from where the arm stands, and speed F is kept for the task.

--stream PATH reads the waypoints while the arm moves, from a file, a FIFO or standard input
("-"): the CSV header line (t,tb,x,y,z,qw,qx,qy,qz), then one waypoint per line as they come,
on a reader thread that pushes them into the running tracking cycle's stream
(spb/waypoint_stream.hpp, a ring of 16 knots, so a path of any length runs). A waypoint is
passed on when the next line (or the end of input, which ends the path on it) has come. If
the next waypoint comes too late, the arm comes to rest on the path at the last one it has
and goes on when more come (its times shifted by the wait). A bad line gets PATH:LINE: and
what is wrong on stderr and is skipped; the run continues. Not with --move-to-start.

Options:
  --profile P     blend profile: parabolic (default) or c2 (continuous acceleration)
  --rt            lock memory, prefault the stack, 1 ns timer slack, SCHED_FIFO priority 80
                  (each step that fails is reported once and the run continues)
  --require-rt    like --rt, but any failed step is fatal (exit 1)
  --cpu N         pin the loop to CPU N
  --log FILE      write one CSV line per cycle (from a non-real-time thread; spb plot FILE
                  --out DIR draws it)
  --speed F       initial operator speed factor in [0, 1] (default 1)
  --late-cycles N a release more than N periods late stops the run (default 20)
  --max-error M,RAD  tracking error that stops the run on the path as out of reach
                  (default 0.005,0.05)

Prints at exit: how it ended, cycles, overruns and skipped releases, release jitter and
execution time (min/p50/p99/max, 1 us bins, exact max), telemetry records written and dropped.
Exit status: 0 completed or stopped on request, 1 a fault stopped it or a runtime failure,
2 invalid input or usage.
)";

struct RunOptions {
  std::string input;
  std::string task;
  BlendProfile profile = BlendProfile::Parabolic;
  RunDriveOptions drives;
  std::string log;
  bool print_start = false;
  double duration = -1.0;
  bool rt = false;
  bool require_rt = false;
  int cpu = -1;
  std::uint32_t stop_after_overruns = 0;
  double speed = 1.0;
  std::uint32_t late_cycles = 20;
  double max_position_error = 0.005;    // m
  double max_orientation_error = 0.05;  // rad
  bool move_to_start = false;
  bool has_from = false;
  Lwa4dVector from = Lwa4dVector::Zero();  // --from-deg (rad)
  bool has_move_to = false;
  Lwa4dVector move_to = Lwa4dVector::Zero();  // --move-to (rad): the move only, no task
  std::string stream;  // --stream PATH
};

// Seven comma-separated plain decimals (degrees, each within +-360) into radians.
bool parse_degrees(const std::string& text, Lwa4dVector& out) {
  std::size_t begin = 0;
  for (int i = 0; i < kLwa4dDofs; ++i) {
    const std::size_t comma = i + 1 < kLwa4dDofs ? text.find(',', begin) : text.size();
    if (comma == std::string::npos) return false;
    double deg = 0.0;
    if (!parse_decimal_in(std::string_view(text).substr(begin, comma - begin), -360.0, 360.0, deg)) return false;
    out(i) = deg * std::numbers::pi / 180.0;
    begin = comma + 1;
  }
  return begin >= text.size() + 1;
}

bool parse_number(const char* text, double& value) { return parse_decimal(text, value) == NumberStatus::Ok; }

int usage_error(const char* what, const char* arg) {
  std::fprintf(stderr, "spb run: %s %s (see spb run --help)\n", what, in_quotes(arg).c_str());
  return 2;
}

// True when this process may run on CPU `cpu`.
bool cpu_allowed(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  return cpu < CPU_SETSIZE && sched_getaffinity(0, sizeof set, &set) == 0 &&
         CPU_ISSET(static_cast<std::size_t>(cpu), &set);
}

// Returns -1 to continue, or the exit status.
int parse_options(int argc, char** argv, RunOptions& opt) {
  std::string drive_config_path;
  bool mode_given = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    double number = 0.0;
    if (a == "--help" || a == "-h") {
      std::fputs(kRunHelp, stdout);
      return 0;
    }
    if (a == "--rt" || a == "--require-rt") {
      opt.rt = true;
      opt.require_rt = opt.require_rt || a == "--require-rt";
    } else if (a == "--print-start") {
      opt.print_start = true;
    } else if (a == "--move-to-start") {
      opt.move_to_start = true;
    } else if (a == "--move-to" && has_value) {
      if (!parse_degrees(argv[++i], opt.move_to)) {
        return usage_error("--move-to needs 7 comma-separated degrees within +-360, got", argv[i]);
      }
      opt.has_move_to = true;
      opt.move_to_start = true;
    } else if (a == "--from-deg" && has_value) {
      if (!parse_degrees(argv[++i], opt.from)) {
        return usage_error("--from-deg needs 7 comma-separated degrees within +-360, got", argv[i]);
      }
      opt.has_from = true;
    } else if ((a == "--task" || a == "--drives" || a == "--log" || a == "--iface") && has_value) {
      (a == "--task" ? opt.task : a == "--drives" ? opt.drives.name : a == "--iface" ? opt.drives.iface : opt.log) =
          argv[++i];
    } else if (a == "--profile" && has_value) {
      if (!parse_blend_profile(argv[++i], opt.profile)) return usage_error("--profile needs parabolic or c2, got", argv[i]);
    } else if (a == "--first-node" && has_value) {
      if (!parse_number(argv[++i], number) || number < 1.0 || number > 127.0 - (kLwa4dDofs - 1) ||
          number != std::floor(number)) {
        return usage_error("--first-node needs a node id from 1 to 121, got", argv[i]);
      }
      opt.drives.first_node = static_cast<int>(number);
    } else if (a == "--drive-config" && has_value) {
      drive_config_path = argv[++i];
    } else if (a == "--mode" && has_value) {
      mode_given = true;
      const std::string mode = argv[++i];
      if (mode != "ip" && mode != "vl" && mode != "csp") return usage_error("--mode needs ip, vl or csp, got", argv[i]);
      opt.drives.mode = mode == "vl"    ? hal::canopen::OperationMode::Velocity
                        : mode == "csp" ? hal::canopen::OperationMode::CyclicSyncPosition
                                        : hal::canopen::OperationMode::InterpolatedPosition;
    } else if (a == "--stale-exchanges" && has_value) {
      if (!parse_number(argv[++i], number) || number < 1.0 || number > 50.0 || number != std::floor(number)) {
        return usage_error("--stale-exchanges needs a whole number from 1 to 50, got", argv[i]);
      }
      opt.drives.stale_exchanges = static_cast<int>(number);
    } else if (a == "--setpoint-timeout-ms" && has_value) {
      if (!parse_number(argv[++i], number) || number < 2.0 || number > 25500.0 || number != std::floor(number)) {
        return usage_error("--setpoint-timeout-ms needs a whole number of milliseconds from 2 to 25500, got", argv[i]);
      }
      opt.drives.setpoint_timeout_ms = static_cast<int>(number);
    } else if (a == "--exchange-ms" && has_value) {
      if (!parse_number(argv[++i], number) || number < 1.0 || number > 100.0 || number != std::floor(number)) {
        return usage_error("--exchange-ms needs a whole number of milliseconds from 1 to 100, got", argv[i]);
      }
      opt.drives.exchange_ms = static_cast<int>(number);
    } else if (a == "--duration" && has_value) {
      if (!parse_number(argv[++i], number) || number <= 0.0 || number > 1e6) {
        return usage_error("--duration needs a positive number of seconds, got", argv[i]);
      }
      opt.duration = number;
    } else if (a == "--speed" && has_value) {
      if (!parse_number(argv[++i], number) || number < 0.0 || number > 1.0) {
        return usage_error("--speed needs a factor from 0 to 1, got", argv[i]);
      }
      opt.speed = number;
    } else if (a == "--max-error" && has_value) {
      const std::string v = argv[++i];
      const std::size_t comma = v.find(',');
      if (comma == std::string::npos ||
          !parse_decimal_in(std::string_view(v).substr(0, comma), 1e-6, 1.0, opt.max_position_error) ||
          !parse_decimal_in(std::string_view(v).substr(comma + 1), 1e-6, 3.0, opt.max_orientation_error)) {
        return usage_error("--max-error needs M,RAD (metres up to 1, radians up to 3), got", argv[i]);
      }
    } else if (a == "--late-cycles" && has_value) {
      if (!parse_number(argv[++i], number) || number < 1.0 || number > 1000.0 || number != std::floor(number)) {
        return usage_error("--late-cycles needs a whole number from 1 to 1000, got", argv[i]);
      }
      opt.late_cycles = static_cast<std::uint32_t>(number);
    } else if ((a == "--cpu" || a == "--stop-after-overruns") && has_value) {
      if (!parse_number(argv[++i], number) || number < 0.0 || number > 4294967295.0 || number != std::floor(number) ||
          (a == "--stop-after-overruns" && number == 0.0) ||
          (a == "--cpu" && !(number < CPU_SETSIZE && cpu_allowed(static_cast<int>(number))))) {
        return usage_error(a == "--cpu" ? "--cpu needs a CPU this process may run on, got"
                                        : "--stop-after-overruns needs N from 1 to 4294967295, got",
                           argv[i]);
      }
      if (a == "--cpu") opt.cpu = static_cast<int>(number);
      if (a == "--stop-after-overruns") opt.stop_after_overruns = static_cast<std::uint32_t>(number);
    } else if (a == "--stream" && has_value && opt.stream.empty()) {
      opt.stream = argv[++i];
    } else if (!a.empty() && a[0] != '-' && opt.input.empty()) {
      opt.input = a;
    } else {
      return usage_error("unexpected argument", argv[i]);
    }
  }
  if (opt.has_move_to) {
    if (!opt.input.empty() || !opt.task.empty() || !opt.stream.empty() || opt.print_start) {
      std::fprintf(stderr, "spb run: --move-to is the move alone: no waypoint file, --task, --stream or --print-start\n");
      return 2;
    }
  } else if (opt.input.empty() + opt.task.empty() + opt.stream.empty() != 2) {
    std::fprintf(stderr, "spb run: give one of a waypoint file, --task NAME or --stream PATH (see spb run --help)\n");
    return 2;
  }
  if (!opt.stream.empty() && opt.move_to_start) {
    std::fprintf(stderr, "spb run: --stream does not take --move-to-start\n");
    return 2;
  }
  if (!opt.log.empty() && !opt.input.empty() && same_file(opt.log, opt.input)) {
    return usage_error("--log names the input file:", opt.log.c_str());
  }
  if (opt.drives.iface.size() >= IFNAMSIZ) {
    return usage_error("--iface needs an interface name of at most 15 characters, got", opt.drives.iface.c_str());
  }
  if (opt.print_start) return -1;
  const std::string& drives = opt.drives.name;
  if (drives.empty()) {
    std::fprintf(stderr, "spb run: --drives is required (available: %s)\n", kRunDriveNames);
    return 2;
  }
  if (drives != "sim" && drives != "canopen") {
    std::fprintf(stderr, "spb run: unknown drives %s (available: %s)\n", in_quotes(drives).c_str(), kRunDriveNames);
    return 2;
  }
  if (opt.has_from && (drives != "sim" || !opt.move_to_start)) {
    std::fprintf(stderr, "spb run: --from-deg applies to --drives sim with --move-to-start only\n");
    return 2;
  }
  if ((drives == "canopen") == opt.drives.iface.empty()) {
    std::fprintf(stderr, drives == "canopen" ? "spb run: --drives canopen needs --iface IFACE (e.g. can0, vcan0)\n"
                                             : "spb run: --iface applies to --drives canopen only\n");
    return 2;
  }
  if (drives == "canopen" && opt.drives.setpoint_timeout_ms != 0) {
    const int periods = opt.drives.setpoint_timeout_ms / opt.drives.exchange_ms;
    if (periods < 2 || periods > 255) {
      std::fprintf(stderr, "spb run: --setpoint-timeout-ms %d with --exchange-ms %d would write 0x200E = %d exchange "
                   "periods; it takes 2 to 255\n", opt.drives.setpoint_timeout_ms, opt.drives.exchange_ms, periods);
      return 2;
    }
  }
  if (!drive_config_path.empty()) {
    if (drives != "canopen") {
      std::fprintf(stderr, "spb run: --drive-config applies to --drives canopen only\n");
      return 2;
    }
    std::string error;
    if (!load_drive_config(drive_config_path, opt.drives.drive_config, error)) {
      std::fprintf(stderr, "spb run: %s\n", error.c_str());
      return 2;
    }
    const hal::canopen::DriveConfigFile& dc = opt.drives.drive_config;
    if (mode_given && dc.mode != opt.drives.mode) {
      std::fprintf(stderr, "spb run: --mode %s but %s selects %s (0x6060); give one of them\n",
                   hal::canopen::mode_name(opt.drives.mode), drive_config_path.c_str(), hal::canopen::mode_name(dc.mode));
      return 2;
    }
    if (dc.interpolation_period_ms != 0 && dc.interpolation_period_ms != opt.drives.exchange_ms) {
      std::fprintf(stderr, "spb run: %s sets 0x60C2 to %u ms but the exchange period (--exchange-ms) is %d ms: the "
                   "drives interpolate each set-point over the SYNC period\n", drive_config_path.c_str(),
                   static_cast<unsigned>(dc.interpolation_period_ms), opt.drives.exchange_ms);
      return 2;
    }
    opt.drives.mode = dc.mode;
    opt.drives.has_drive_config = true;
    opt.drives.drive_config_path = drive_config_path;
  }
  return -1;
}

// One cycle of telemetry: fixed size, trivially copyable, pushed by the RT loop.
struct Record {
  std::uint64_t cycle;
  double t;                  // time since the start of the run (s)
  std::int64_t jitter_ns;    // start - release
  std::int64_t compute_ns;   // the tracking cycle's update()
  std::uint8_t state;        // TrackingState
  double phi[kLwa4dDofs];    // measured joint angles (rad)
  double command[kLwa4dDofs];  // joint velocity command sent (rad/s)
  double x[3];               // reference flange position (m)
  double q[4];               // reference flange orientation qw,qx,qy,qz
  double position_error;     // m
  double orientation_error;  // rad
  double tau;                // trajectory clock time (s)
  double sigma;              // speed factor
  std::int8_t limiting_joint;  // 1-7, 0: none
};

using Ring = SpscRing<Record, kRingCapacity>;
using Writer = port::linux_::TelemetryWriter<Record, kRingCapacity>;
Ring g_ring;  // static storage: no heap, locked by mlockall

// An operator command read from standard input, for the RT loop.
struct OperatorMessage {
  OperatorCommand command;
  double speed;
};
SpscRing<OperatorMessage, 64> g_operator;

int format_record(const Record& r, char* buf, std::size_t size) noexcept {
  int n = std::snprintf(buf, size, "%" PRIu64 ",%.6f,%.3f,%.3f,%u", r.cycle, r.t,
                        static_cast<double>(r.jitter_ns) / 1e3, static_cast<double>(r.compute_ns) / 1e3,
                        static_cast<unsigned>(r.state));
  const auto put = [&](double v) {
    if (n >= 0 && static_cast<std::size_t>(n) < size) {
      const int k = std::snprintf(buf + n, size - static_cast<std::size_t>(n), ",%.9g", v);
      n = k < 0 ? -1 : n + k;
    }
  };
  for (double v : r.phi) put(v);
  for (double v : r.command) put(v);
  for (double v : r.x) put(v);
  for (double v : r.q) put(v);
  put(r.position_error);
  put(r.orientation_error);
  put(r.tau);
  put(r.sigma);
  put(r.limiting_joint);
  if (n >= 0 && static_cast<std::size_t>(n) + 1 < size) {
    buf[n++] = '\n';
    buf[n] = '\0';
  } else {
    n = -1;
  }
  return n;
}

volatile sig_atomic_t g_signal = 0;
std::atomic<int> g_signals{0};  // signals received; the RT loop acts on the count

// The run's tracking cycle: on the trajectory, or (--stream) on the stream.
struct RunCycle {
  Cycle* offline = nullptr;
  StreamCycle* streamed = nullptr;
  const TaskTrajectory* trajectory = nullptr;
  AppStream* stream = nullptr;
  StreamWatch watch;  // --stream: when it ran dry

  Status configure(const Cycle::Config& config, const JointLimits<kLwa4dDofs, double>& limits,
                   const Lwa4dVector& nominal) {
    return streamed != nullptr ? streamed->configure(config, {}, limits, nominal)
                               : offline->configure(config, {}, limits, nominal);
  }
  Status start(double speed) { return streamed != nullptr ? streamed->start(*stream, speed) : offline->start(*trajectory, speed); }
  void update(const Cycle::Input& in, Cycle::Output& out) {
    if (streamed != nullptr) {
      streamed->update(in, out);
      watch.observe(*stream, out.reference, static_cast<double>(in.cycle) * kPeriod, kPeriod);
    } else {
      offline->update(in, out);
    }
  }
  void request_stop(StopReason r) {
    if (streamed != nullptr) {
      streamed->request_stop(r);
    } else {
      offline->request_stop(r);
    }
  }
  void abort(StopReason r) {
    if (streamed != nullptr) {
      streamed->abort(r);
    } else {
      offline->abort(r);
    }
  }
  [[nodiscard]] TrackingState state() const { return streamed != nullptr ? streamed->state() : offline->state(); }
  [[nodiscard]] StopReason reason() const { return streamed != nullptr ? streamed->reason() : offline->reason(); }
};

// Everything the cycle touches. Built before the loop; the loop itself never allocates.
struct Loop {
  hal::Clock* clock = nullptr;
  RunCycle* cycle = nullptr;
  Drives* drives = nullptr;
  Cycle::Input in;
  Cycle::Output out;
  Status drive_status;
  std::uint64_t end_cycle = 0;   // --duration: the stop on the path starts here (0: at the end)
  std::uint64_t stop_cycle = 0;  // cycle at which the tracking cycle started to stop
  int signals_seen = 0;
  bool log = false;
  Record record{};
  // --move-to-start: the move runs first; then the tracking cycle starts.
  MoveCycle* move = nullptr;
  bool moving = false;
  double speed = 1.0;
  std::uint64_t duration_cycles = 0;   // --duration in cycles (0: none)
  std::uint64_t move_end_cycle = 0;    // the cycle the move arrived in
  bool move_arrived = false;
  bool move_only = false;              // --move-to: the run ends on arrival
  bool move_paused = false;            // an operator's pause during the move
  bool move_ending = false;            // a stop, fault or stale measurement: the run ends
  int move_pauses = 0;
  double move_planned = 0.0;           // s, the first plan (a resume plans the rest anew)
  StopReason move_stop = StopReason::None;  // why the run ended during the move
  std::uint64_t move_last_cycle = 0;
  std::uint32_t late_cycles = 20;
  std::uint32_t stale_limit = 5;       // cycles without a fresh measurement that stop the move
  std::uint32_t move_stale = 0;        // consecutive cycles without one
  Lwa4dVector move_position = Lwa4dVector::Zero();  // the last fresh measurement
  Status start_status;                 // of the tracking cycle's start after the move
  Lwa4dVector move_last_velocity = Lwa4dVector::Zero();
  Lwa4dVector move_last_acceleration = Lwa4dVector::Zero();
  double move_peak[3] = {};            // velocity, acceleration, jerk: largest share of the limit
  int move_peak_joint[3] = {-1, -1, -1};
  JointLimits<kLwa4dDofs, double> limits{};
  // Read by the progress thread.
  std::atomic<std::uint64_t> cycles{0};
  std::atomic<int> waypoint{0};
};

void drives_task(Loop& loop, CycleContext& c) {
  const Status s = loop.drives->update(c.start());
  if (!s.ok()) loop.drive_status = s;
}

// One cycle of the move to the start against the drives; true once the drives are disabled.
// On arrival the tracking cycle starts (real-time safe) and takes over from the next cycle.
bool move_step(Loop& loop, CycleContext& c, bool stop) {
  const std::uint64_t k = c.cycle();
  const auto m = loop.drives->read();
  // Operator commands during the move: stop ends the run; pause brings the move to rest
  // (jerk-bounded, as a stop) and holds there, drives enabled; resume plans the rest of the move
  // from where the arm stands; speed F is the task's speed factor once it starts.
  OperatorMessage message{};
  if (g_operator.try_pop(message)) {
    if (message.command == OperatorCommand::Stop) stop = true;
    if (message.command == OperatorCommand::Pause && !loop.move_paused) {
      loop.move_paused = true;
      ++loop.move_pauses;
    }
    if (message.command == OperatorCommand::Resume) loop.move_paused = false;
    if (message.command == OperatorCommand::Speed) loop.speed = message.speed;
  }
  const int signals = g_signals.load(std::memory_order_relaxed);
  if (signals != loop.signals_seen) {
    stop = true;
    loop.signals_seen = signals;
  }
  const bool fault = loop.drives->status().state == hal::DriveState::Fault || !loop.drive_status.ok();
  MoveCycle::Output out;
  if (loop.move_stop == StopReason::None && (stop || fault)) {
    loop.move_stop = fault ? StopReason::DriveFault : c.stop_reason() != StopReason::None ? c.stop_reason() : StopReason::Request;
  }
  // As in the tracking cycle: the last fresh measurement stands in for up to stale_limit - 1
  // cycles without one (a CANopen exchange whose TPDOs came late); then the move stops.
  bool valid = m.valid;
  if (m.valid) {
    loop.move_stale = 0;
    loop.move_position = m.position;
  } else if (++loop.move_stale < loop.stale_limit) {
    valid = true;
  }
  if (!valid && loop.move_stop == StopReason::None) loop.move_stop = StopReason::StaleMeasurement;
  // Releases skipped within the late window pass, as the drives' time does.
  const std::uint64_t gap = k > loop.move_last_cycle && k - loop.move_last_cycle <= loop.late_cycles ? k - loop.move_last_cycle : 1;
  loop.move_last_cycle = k;
  const double dt = kPeriod * static_cast<double>(gap);
  if (stop || fault || !valid) loop.move_ending = true;
  if (!loop.move_ending && !loop.move_paused && loop.move->state() == JointMoveState::Stopped) {
    // Resumed after a pause, at rest: the rest of the move, planned from here.
    const Lwa4dVector target = loop.move->move().target();
    if (!loop.move->start(loop.move_position, target, loop.limits).ok()) {
      loop.move_stop = StopReason::ControllerError;
      loop.move_ending = true;
    }
  }
  loop.move->update(valid ? loop.move_position : Lwa4dVector::Constant(std::nan("")),
                    loop.move_ending || loop.move_paused, out, dt);
  // At rest after a pause (or a resume that came while it was coming to rest): held there.
  const bool held = !loop.move_ending && out.state == JointMoveState::Stopped;
  if (held) {
    if (!loop.drives->command_velocity(Lwa4dVector::Zero()).ok()) loop.drive_status = Error::DriveFault;
  } else if (fault || out.state == JointMoveState::Stopped || out.state == JointMoveState::Idle) {
    loop.drives->disable();  // (Idle: the plan from a pause failed, the arm at rest)
  } else if (!loop.drives->command_velocity(out.velocity).ok()) {
    loop.drive_status = Error::DriveFault;
  }
  for (int i = 0; i < kLwa4dDofs; ++i) {
    const double a = (out.velocity(i) - loop.move_last_velocity(i)) / dt;
    const double shares[3] = {std::abs(out.velocity(i)) / loop.limits.velocity(i), std::abs(a) / loop.limits.acceleration(i),
                              std::abs(a - loop.move_last_acceleration(i)) / dt / loop.limits.jerk(i)};
    for (int q = 0; q < 3; ++q) {
      if (shares[q] > loop.move_peak[q]) {
        loop.move_peak[q] = shares[q];
        loop.move_peak_joint[q] = i;
      }
    }
    loop.move_last_acceleration(i) = a;
  }
  loop.move_last_velocity = out.velocity;
  Record& r = loop.record;
  r = Record{};
  r.cycle = k;
  r.t = static_cast<double>(k) * kPeriod;
  r.jitter_ns = (c.start() - c.release()).count();
  r.state = static_cast<std::uint8_t>(TrackingState::Running);
  for (int i = 0; i < kLwa4dDofs; ++i) {
    r.phi[i] = loop.move_position(i);
    r.command[i] = out.velocity(i);
  }
  r.q[0] = 1.0;
  loop.cycles.store(k, std::memory_order_relaxed);
  if (out.state == JointMoveState::Arrived) {
    loop.moving = false;
    loop.move_arrived = true;
    loop.move_end_cycle = k;
    if (loop.move_only) {
      loop.move_stop = StopReason::Completed;
      loop.drives->disable();
      return true;
    }
    if (loop.duration_cycles > 0) loop.end_cycle = k + loop.duration_cycles;
    loop.start_status = loop.cycle->start(loop.speed);
    if (!loop.start_status.ok()) {
      loop.move_stop = StopReason::ControllerError;
      loop.drives->disable();
      return true;
    }
  }
  return !held && (fault || out.state == JointMoveState::Stopped || out.state == JointMoveState::Idle);
}

// One tracking cycle against the drives; true once the drives are disabled.
bool track(Loop& loop, CycleContext& c) {
  if (loop.moving) return move_step(loop, c, false);
  const std::uint64_t k = c.cycle();
  const auto m = loop.drives->read();
  Cycle::Input& in = loop.in;
  in.position = m.position;
  in.valid = m.valid;
  in.stamp = m.stamp;
  in.drive_fault = loop.drives->status().state == hal::DriveState::Fault;
  in.drive_error = !loop.drive_status.ok();
  in.cycle = k;
  in.lateness = std::chrono::duration<double>(c.start() - c.release()).count();
  in.command = OperatorCommand::None;
  OperatorMessage message{};
  if (g_operator.try_pop(message)) {
    in.command = message.command;
    in.speed = message.speed;
  }
  const int signals = g_signals.load(std::memory_order_relaxed);
  if (signals != loop.signals_seen) {
    if (loop.signals_seen == 0) in.command = OperatorCommand::Stop;
    if (signals > 1) loop.cycle->abort(StopReason::Request);
    loop.signals_seen = signals;
  }
  if ((loop.end_cycle > 0 && k >= loop.end_cycle) || (loop.end_cycle == 0 && loop.out.finished)) {
    loop.cycle->request_stop(StopReason::Completed);
  }
  const hal::Nanoseconds tic = loop.clock->now();
  loop.cycle->update(in, loop.out);
  const Cycle::Output& out = loop.out;
  if (out.state == TrackingState::Stopping && loop.stop_cycle == 0) loop.stop_cycle = k;
  if (out.disable) {
    loop.drives->disable();
  } else if (!loop.drives->command_velocity(out.velocity).ok()) {
    loop.drive_status = Error::DriveFault;
  }
  Record& r = loop.record;
  r.cycle = k;
  r.t = static_cast<double>(k) * kPeriod;
  r.jitter_ns = (c.start() - c.release()).count();
  r.compute_ns = (loop.clock->now() - tic).count();
  r.state = static_cast<std::uint8_t>(out.state);
  for (int i = 0; i < kLwa4dDofs; ++i) {
    r.phi[i] = m.position(i);
    r.command[i] = out.velocity(i);
  }
  for (int i = 0; i < 3; ++i) r.x[i] = out.reference.x(i);
  r.q[0] = out.reference.q.w();
  r.q[1] = out.reference.q.x();
  r.q[2] = out.reference.q.y();
  r.q[3] = out.reference.q.z();
  r.position_error = out.position_error;
  r.orientation_error = out.orientation_error;
  r.tau = out.clock_time;
  r.sigma = out.sigma;
  r.limiting_joint = static_cast<std::int8_t>(out.limiting_joint + 1);
  loop.waypoint.store(out.reference.index, std::memory_order_relaxed);
  loop.cycles.store(k, std::memory_order_relaxed);
  return out.disable;
}

void control_task(Loop& loop, CycleContext& c) {
  if (track(loop, c)) {
    c.request_stop(loop.out.reason != StopReason::None ? loop.out.reason : loop.move_stop);
  }
  c.kick_watchdog();
}

// The executive's stop (its overrun policy or watchdog, or the end of the tracking cycle):
// the tracking cycle's joint-space stop unless it has already stopped.
bool safe_state(Loop& loop, CycleContext& c) {
  if (loop.moving) return move_step(loop, c, true);
  if ((!loop.move_arrived || loop.move_only) && loop.move != nullptr) {
    loop.drives->disable();  // the tracking cycle never started (its start failed, or --move-to)
    return true;
  }
  if (loop.cycle->state() != TrackingState::Stopped) loop.cycle->abort(c.stop_reason());
  return track(loop, c);
}

void telemetry_task(Loop& loop, CycleContext&) {
  if (loop.log) (void)g_ring.try_push(loop.record);
}

constexpr Task<Loop> kTasks[] = {
    {"drives", 1, 0, drives_task, true},
    {"control", 1, 0, control_task, false},
    {"telemetry", 1, 0, telemetry_task, true},
};

using Executive = CyclicExecutive<Loop, hal::Clock>;

void on_signal(int sig) {
  g_signal = sig;
  g_signals.fetch_add(1, std::memory_order_relaxed);
}

// Installed before start-up, so that a signal during the CANopen start-up is not fatal.
void install_signal_handlers() {
  struct sigaction action {};
  action.sa_handler = on_signal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGHUP, &action, nullptr);
  signal(SIGXFSZ, SIG_IGN);  // an exceeded file-size limit is a write error of the log
}

const char* signal_name(int sig) {
  return sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : sig == SIGHUP ? "SIGHUP" : "signal";
}

// Operator commands from standard input, until `done` or end of input: one per line (pause,
// resume, speed F, stop); anything else gets one line on stderr and is ignored.
void read_operator_commands(const std::atomic<bool>& done) {
  std::string line;
  char buf[256];
  while (!done.load()) {
    pollfd p{STDIN_FILENO, POLLIN, 0};
    const int ready = poll(&p, 1, 100);
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) {
      if (ready < 0) return;
      continue;
    }
    const ssize_t n = read(STDIN_FILENO, buf, sizeof buf);
    if (n <= 0) return;  // end of input (or an error): no more commands
    for (ssize_t i = 0; i < n; ++i) {
      if (buf[i] != '\n') {
        if (line.size() < 256) line += buf[i];
        continue;
      }
      OperatorMessage m{OperatorCommand::None, 1.0};
      double speed = 0.0;
      if (line == "pause") {
        m.command = OperatorCommand::Pause;
      } else if (line == "resume") {
        m.command = OperatorCommand::Resume;
      } else if (line == "stop") {
        m.command = OperatorCommand::Stop;
      } else if (line.rfind("speed ", 0) == 0 && parse_number(line.c_str() + 6, speed) && speed >= 0.0 &&
                 speed <= 1.0) {
        m = {OperatorCommand::Speed, speed};
      }
      if (m.command == OperatorCommand::None) {
        if (!line.empty()) std::fprintf(stderr, "spb run: unknown command (pause, resume, speed F with F in [0, 1], stop)\n");
      } else if (!g_operator.try_push(m)) {
        std::fprintf(stderr, "spb run: too many commands at once; one was dropped\n");
      }
      line.clear();
    }
  }
}

// One statistics line; a quantile past the histogram's range prints as "> range".
void print_latency(const char* name, const Executive::Histogram& h) {
  const LatencySummary s = h.summary();
  const double range_us = static_cast<double>(h.bin_width().count()) * static_cast<double>(h.bins()) / 1e3;
  const auto field = [&](double q, std::chrono::nanoseconds d) {
    const auto beyond = static_cast<double>(h.overflow()) > (1.0 - q) * static_cast<double>(s.count);
    if (beyond) {
      std::printf("  p%02d >%7.0f", static_cast<int>(q * 100.0 + 0.5), range_us);
    } else {
      std::printf("  p%02d %8.1f", static_cast<int>(q * 100.0 + 0.5), static_cast<double>(d.count()) / 1e3);
    }
  };
  std::printf("%-16s min %8.1f", name, static_cast<double>(s.min.count()) / 1e3);
  field(0.50, s.p50);
  field(0.99, s.p99);
  std::printf("  max %8.1f  (us, %" PRIu64 " cycles)\n", static_cast<double>(s.max.count()) / 1e3, s.count);
}

// Joint angles in degrees, comma-separated (the form `spb virtual-arm --initial-deg` takes).
void print_degrees(std::FILE* out, const Lwa4dVector& phi) {
  for (int i = 0; i < kLwa4dDofs; ++i) std::fprintf(out, "%s%.3f", i > 0 ? "," : "", phi(i) * 180.0 / std::numbers::pi);
}

// Refuses to start when the measured flange pose is not on the first waypoint: the
// controller would otherwise close a large error at full speed. Returns -1 or exit status 1.
int check_start_pose(const Chain<kLwa4dDofs, double>& chain, const StartConfiguration& start, Drives& drives) {
  constexpr double kPositionTolerance = 1e-3;                        // m
  constexpr double kOrientationTolerance = 0.5 * std::numbers::pi / 180.0;  // rad
  const auto m = drives.read();
  const Pose<double> pose = chain.forward_kinematics(m.position);
  const double dx = (pose.x - start.target.x).norm();
  const double dq = rotation_vector(pose.q * start.target.q.conjugate()).norm();
  if (m.valid && dx <= kPositionTolerance && dq <= kOrientationTolerance) return -1;
  if (!m.valid) {
    std::fprintf(stderr, "spb run: no valid joint measurement after enabling the drives\n");
    return 1;
  }
  std::fprintf(stderr, "spb run: the flange is %.1f mm and %.2f degrees from the first waypoint; move the arm to the "
               "start configuration first (degrees: ", dx * 1e3, dq * 180.0 / std::numbers::pi);
  print_degrees(stderr, start.phi);
  std::fprintf(stderr, "; measured: ");
  print_degrees(stderr, m.position);
  std::fprintf(stderr, ")\n");
  return 1;
}

}  // namespace

int run_main(int argc, char** argv) {
  RunOptions opt;
  if (const int status = parse_options(argc, argv, opt); status >= 0) return status;
  install_signal_handlers();
  auto trajectory = std::make_unique<TaskTrajectory>();
  const bool streaming = !opt.stream.empty();
  auto reader = std::make_unique<StreamReader>();
  auto stream = std::make_unique<AppStream>(opt.profile);
  if (streaming) {
    if (std::string error; !reader->open(opt.stream, error)) {
      std::fprintf(stderr, "%s\n", error.c_str());
      return 2;
    }
  } else if (opt.has_move_to) {
    // The move alone: no task, its target given.
  } else if (const int status = load_task_or_file("run", opt.task, opt.input, *trajectory, opt.profile); status >= 0) {
    return status;
  }

  const auto chain = lwa4d_chain<double>();
  const Lwa4dVector nominal = lwa4d_nominal<double>();
  StartConfiguration start;
  if (opt.has_move_to) {
    start.phi = opt.move_to;
    const JointLimits<kLwa4dDofs, double> bounds = run_joint_limits(opt.drives);
    for (int i = 0; i < kLwa4dDofs; ++i) {
      if (start.phi(i) < bounds.lower(i) || start.phi(i) > bounds.upper(i)) {
        constexpr double kDeg = 180.0 / std::numbers::pi;
        std::fprintf(stderr, "spb run: --move-to: joint %d at %.3f deg is outside its limits [%.3f, %.3f] deg\n", i + 1,
                     start.phi(i) * kDeg, bounds.lower(i) * kDeg, bounds.upper(i) * kDeg);
        return 2;
      }
    }
  } else if (const int status = streaming ? start_configuration_of("run", reader->first(), start)
                                          : start_configuration_of("run", *trajectory, start);
             status >= 0) {
    return status;
  }
  if (opt.print_start) {
    print_degrees(stdout, start.phi);
    std::printf("\n");
    return 0;
  }
  auto offline_cycle = std::make_unique<Cycle>(chain);
  auto stream_cycle = std::make_unique<StreamCycle>(chain);
  auto cycle = std::make_unique<RunCycle>();
  if (streaming) {
    cycle->streamed = stream_cycle.get();
    cycle->stream = stream.get();
  } else {
    cycle->offline = offline_cycle.get();
    cycle->trajectory = trajectory.get();
  }
  const JointLimits<kLwa4dDofs, double> limits = run_joint_limits(opt.drives);

  port::linux_::PosixClock clock;
  auto loop = std::make_unique<Loop>();
  loop->clock = &clock;
  loop->cycle = cycle.get();
  loop->log = !opt.log.empty();
  if (opt.duration > 0.0) loop->end_cycle = static_cast<std::uint64_t>(std::llround(opt.duration / kPeriod));
  auto move = std::make_unique<MoveCycle>();
  if (opt.move_to_start) {
    loop->move_only = opt.has_move_to;
    loop->move = move.get();
    loop->moving = true;
    loop->speed = opt.speed;
    loop->duration_cycles = loop->end_cycle;
    loop->late_cycles = opt.late_cycles;
    loop->end_cycle = 0;
  }

  const double duration = opt.duration > 0.0 ? opt.duration
                          : streaming        ? 0.0
                                             : trajectory->end_time() - trajectory->start_time();
  ExecutiveConfig config;
  config.period = std::chrono::milliseconds(1);
  config.watchdog_cycles = kWatchdogCycles;
  if (opt.stop_after_overruns > 0) {
    config.overrun_policy = OverrunPolicy::StopAfterConsecutive;
    config.max_consecutive_overruns = opt.stop_after_overruns;
  }
  auto executive = std::make_unique<Executive>(clock, Schedule<Loop>{kTasks, safe_state});
  if (const Status s = executive->init(config); !s.ok()) {
    std::fprintf(stderr, "spb run: executive configuration: %s\n", to_string(s.error()));
    return 1;
  }

  // Non-RT threads first, so they inherit neither the CPU pin nor SCHED_FIFO.
  std::FILE* log = nullptr;
  std::unique_ptr<Writer> writer;
  if (loop->log) {
    log = std::fopen(opt.log.c_str(), "w");
    if (log == nullptr || std::fputs(kRunLogHeader, log) < 0) {
      std::fprintf(stderr, "spb run: cannot write '%s': %s\n", opt.log.c_str(), std::strerror(errno));
      if (log != nullptr) std::fclose(log);
      return 1;
    }
    writer = std::make_unique<Writer>(g_ring, log, format_record);
    if (!writer->start().ok()) {
      std::fprintf(stderr, "spb run: cannot start the telemetry thread\n");
      std::fclose(log);
      return 1;
    }
  }
  std::atomic<bool> done{false};
  std::thread progress;
  // With --stream - standard input carries the waypoints, not commands.
  std::thread commands;
  if (opt.stream != "-") commands = std::thread([&done] { read_operator_commands(done); });
  std::thread stream_reader;
  if (streaming) {
    reader->push_first(*stream);
    stream_reader = std::thread([&] { reader->run(*stream, done); });
  }
  // Ends the helper threads on an early exit; returns `status`.
  const auto stop_threads = [&](int status) {
    done.store(true);
    if (progress.joinable()) progress.join();
    if (commands.joinable()) commands.join();
    if (stream_reader.joinable()) stream_reader.join();
    if (writer) (void)writer->stop();
    if (log != nullptr) std::fclose(log);
    return status;
  };
  const bool terminal = isatty(STDOUT_FILENO) == 1;
  if (terminal) {
    progress = std::thread([&] {
      char n[32] = " (streamed)";
      if (!streaming) std::snprintf(n, sizeof n, "/%d", trajectory->size());
      while (!done.load()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
        const double elapsed = static_cast<double>(loop->cycles.load(std::memory_order_relaxed)) * kPeriod;
        std::printf("\r\033[K%7.1f / %.1f s   waypoint %d%s", elapsed, duration,
                    loop->waypoint.load(std::memory_order_relaxed) + 1, n);
        std::fflush(stdout);
      }
      std::printf("\r\033[K");
      std::fflush(stdout);
    });
  }

  port::linux_::RtReport rt_report;
  if (opt.rt) {
    port::linux_::RtOptions rt;
    rt.lock_memory = true;
    rt.prefault_stack = kRtStackPrefault;
    rt.timer_slack_1ns = true;
    rt.cpu = opt.cpu;
    rt.fifo_priority = kRtPriority;
    rt_report = port::linux_::apply_rt_setup(rt);
    const port::linux_::RtReport& report = rt_report;
    const int failures = port::linux_::print_rt_failures(
        report, stderr, opt.require_rt ? "spb run: error: real-time setup: " : "spb run: warning: real-time setup: ");
    if (failures > 0 && opt.require_rt) return stop_threads(1);
    if (failures > 0) std::fprintf(stderr, "spb run: continuing without it (--require-rt makes this fatal)\n");
  } else if (opt.cpu >= 0) {
    port::linux_::RtOptions rt;
    rt.cpu = opt.cpu;
    const auto report = port::linux_::apply_rt_setup(rt);
    (void)port::linux_::print_rt_failures(report, stderr, "spb run: warning: ");
  }

  // The drives last: once CANopen drives are enabled they expect the exchange every period.
  RunDrives run_drives;
  if (const int status = run_drives.open(opt.drives, opt.move_to_start ? opt.from : start.phi, clock); status >= 0) {
    return stop_threads(status);
  }
  Drives& drives = run_drives.drives();
  loop->limits = limits;
  loop->stale_limit = run_drives.stale_cycles();
  if (opt.move_to_start) {
    const auto m = drives.read();
    loop->move_position = m.position;
    const Status s = m.valid ? move->start(m.position, start.phi, limits) : Status(Error::NonFinite);
    if (!s.ok()) {
      std::string joint;
      if (s.index() >= 0 && m.valid) joint.append(" (joint ").append(std::to_string(s.index() + 1)).append(")");
      std::fprintf(stderr, "spb run: no move to the %s: %s%s\n", opt.has_move_to ? "target" : "start configuration",
                   m.valid ? to_string(s.error()) : "no valid joint measurement after enabling the drives", joint.c_str());
      drives.disable();
      run_drives.drain(clock, 0.05);
      return stop_threads(1);
    }
    std::printf("%s: from ", opt.has_move_to ? "move" : "move to start");
    print_degrees(stdout, m.position);
    std::printf(" to ");
    print_degrees(stdout, start.phi);
    loop->move_planned = move->move().duration();
    std::printf(" degrees, %.3f s planned (joint %d sets it)\n", move->move().duration(), move->move().slowest_joint() + 1);
  } else if (const int status = check_start_pose(chain, start, drives); status >= 0) {
    drives.disable();
    run_drives.drain(clock, 0.05);
    return stop_threads(status);
  }
  loop->drives = &drives;
  Cycle::Config cycle_config;
  cycle_config.period = kPeriod;
  cycle_config.stale_limit = run_drives.stale_cycles();
  cycle_config.late_cycles = opt.late_cycles;
  cycle_config.max_position_error = opt.max_position_error;
  cycle_config.max_orientation_error = opt.max_orientation_error;
  if (const Status s = cycle->configure(cycle_config, limits, nominal); !s.ok()) {
    std::fprintf(stderr, "spb run: tracking cycle configuration: %s\n", to_string(s.error()));
    drives.disable();
    run_drives.drain(clock, 0.05);
    return stop_threads(1);
  }
  if (const Status s = opt.move_to_start ? Status() : cycle->start(opt.speed); !s.ok()) {
    std::fprintf(stderr, "spb run: tracking cycle start: %s\n", to_string(s.error()));
    drives.disable();
    run_drives.drain(clock, 0.05);
    return stop_threads(1);
  }
  std::printf("drives: %s\n", run_drives.description().c_str());
  std::fflush(stdout);
  if (g_signals.load() > 0) {
    std::printf("ended: stop requested (%s) during start-up; drives disabled\n", signal_name(g_signal));
    drives.disable();
    run_drives.drain(clock, 0.05);
    return stop_threads(0);
  }

  const Result<ExecutiveReport> result = executive->run(*loop);
  run_drives.drain(clock, 0.05);  // the stop's disable reaches CANopen drives

  done.store(true);
  if (progress.joinable()) progress.join();
  if (commands.joinable()) commands.join();
  if (stream_reader.joinable()) stream_reader.join();
  // The writer counts what went into the stdio buffer; after a write error the file holds an
  // unknown part of it, so no count is claimed then.
  bool log_ok = true;
  if (writer) {
    log_ok = writer->stop().ok();
    log_ok = std::ferror(log) == 0 && log_ok;
    log_ok = std::fclose(log) == 0 && log_ok;
  }
  if (!result.ok()) {
    std::fprintf(stderr, "spb run: executive: %s\n", to_string(result.error()));
    return 1;
  }
  const ExecutiveReport& r = result.value();
  if (opt.move_to_start) {
    const char* names[3] = {"velocity", "acceleration", "jerk"};
    char pauses[32] = "";
    if (loop->move_pauses > 0) std::snprintf(pauses, sizeof pauses, "; %d pause%s", loop->move_pauses, loop->move_pauses > 1 ? "s" : "");
    std::printf("%s: %s after %.3f s (planned %.3f s%s); peak command", opt.has_move_to ? "move" : "move to start",
                loop->move_arrived ? "arrived" : "STOPPED",
                static_cast<double>(loop->move_arrived ? loop->move_end_cycle + 1 : r.last_cycle + 1) * kPeriod,
                loop->move_planned, pauses);
    for (int q = 0; q < 3; ++q) {
      std::printf("%s %s %.1f %% of its limit (joint %d)", q ? "," : "", names[q], 100.0 * loop->move_peak[q],
                  loop->move_peak_joint[q] + 1);
    }
    std::printf("\n");
    if (!loop->start_status.ok()) {
      std::fprintf(stderr, "spb run: tracking cycle start: %s\n", to_string(loop->start_status.error()));
      return 1;
    }
  }
  // The tracking cycle's reason, or the executive's when it stopped first (overrun, watchdog).
  const StopReason reason = cycle->reason() != StopReason::None ? cycle->reason()
                            : loop->move_stop != StopReason::None ? loop->move_stop
                                                                   : r.reason;
  const std::uint64_t stop_cycle = loop->stop_cycle != 0 ? loop->stop_cycle : r.stop_cycle;
  std::printf("ended: %s", to_string(reason));
  if (reason == StopReason::Request && g_signal != 0) std::printf(" (%s)", signal_name(g_signal));
  if (reason == StopReason::OutOfReach) std::printf(" (waypoint %d)", loop->out.reason_index + 1);
  if (reason == StopReason::PositionLimit) std::printf(" (joint %d)", loop->out.reason_index + 1);
  const hal::DriveState end_state = drives.status().state;
  std::printf(" at cycle %" PRIu64 "; stop %" PRIu64 " cycles, drives %s\n", stop_cycle, r.last_cycle - stop_cycle,
              end_state == hal::DriveState::Disabled ? "disabled"
              : end_state == hal::DriveState::Fault  ? "faulted (held in their safe state)"
                                                      : "NOT disabled");
  if (end_state == hal::DriveState::Fault) std::printf("drive fault: %s\n", run_drives.fault_description().c_str());
  std::printf("cycles: %" PRIu64 " run, %" PRIu64 " releases skipped; overruns: %" PRIu64 " (max %u in a row)\n",
              r.cycles_run, r.skipped_releases, r.overruns, r.max_consecutive_overruns);
  if (streaming) {
    std::printf("stream: %" PRIu64 " waypoints read from %s%s, %" PRIu64 " bad lines skipped, %" PRIu64
                " refused by the stream; %s\n",
                reader->pushed(), printable(opt.stream, kPathEchoBytes).c_str(), reader->ended() ? "" : " (input not ended)",
                reader->bad_lines(), stream->refused(), cycle->watch.describe().c_str());
    if (stream->refused() > 0) {
      const Status last = stream->last_refusal();
      std::fprintf(stderr, "%s:%d: refused by the stream: %s\n", printable(opt.stream, kPathEchoBytes).c_str(),
                   reader->line_of(last.index()), to_string(last.error()));
    }
  }
  print_latency("release jitter", executive->jitter());
  print_latency("execution time", executive->execution());
  if (loop->log && log_ok) {
    std::printf("telemetry: %" PRIu64 " records written to %s, %zu dropped\n", writer->written(),
                printable(opt.log, kPathEchoBytes).c_str(), g_ring.dropped());
  } else if (loop->log) {
    std::printf("telemetry: writing %s FAILED (see stderr), %zu dropped\n", printable(opt.log, kPathEchoBytes).c_str(),
                g_ring.dropped());
  } else {
    std::printf("telemetry: off (no --log)\n");
  }
  std::printf("real-time:");
  bool any_step = false;
  for (const auto& step : rt_report.steps) {
    if (!step.requested) continue;
    std::printf("%s %s %s", any_step ? "," : "", port::linux_::to_string(step.step), step.status.ok() ? "ok" : "FAILED");
    any_step = true;
  }
  std::printf("%s\n", any_step ? "" : " off (no --rt)");
  if (!log_ok) {
    std::fprintf(stderr, "spb run: cannot write %s: write error; the log is incomplete\n",
                 in_quotes(opt.log, kPathEchoBytes).c_str());
    return 1;
  }
  return reason == StopReason::Completed || reason == StopReason::Request ? 0 : 1;
}

}  // namespace spb::app
