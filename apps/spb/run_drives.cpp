#include "spb/run_drives.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdio>

namespace spb::app {

namespace co = hal::canopen;
using namespace std::chrono_literals;

namespace {

constexpr hal::Nanoseconds kTick = 1ms;  // update() rate outside the loop, as inside it

// Calls step(now) once per millisecond on `clock` for at most `span`, until it returns true.
// True when step ended it.
template <class Step>
bool every_tick(hal::Clock& clock, hal::Nanoseconds span, Step step) {
  const hal::Nanoseconds t0 = clock.now();
  hal::Nanoseconds next = t0;
  while (clock.now() - t0 < span) {
    if (step(clock.now())) return true;
    next += kTick;
    clock.sleep_until(next);
  }
  return false;
}

hal::Nanoseconds seconds(double s) {
  return std::chrono::duration_cast<hal::Nanoseconds>(std::chrono::duration<double>(s));
}

// Joint i, its node id, phase and fault, for error lines.
std::string describe_joint(const co::CanopenDrives<kLwa4dDofs>& drives, int i) {
  const co::CanopenJoint& j = drives.joint(i);
  char text[160];
  int n = std::snprintf(text, sizeof text, "joint %d (node %u) %s", i + 1, static_cast<unsigned>(j.node_id()),
                        co::to_string(j.phase()));
  if (j.fault_cause() != co::JointFault::None && n > 0 && static_cast<std::size_t>(n) < sizeof text) {
    n += std::snprintf(text + n, sizeof text - static_cast<std::size_t>(n), ": %s (code 0x%08X)",
                       co::to_string(j.fault_cause()), static_cast<unsigned>(j.fault_code()));
  }
  return text;
}

// The first joint that is not Operation Enabled, or the faulted one.
int first_problem_joint(const co::CanopenDrives<kLwa4dDofs>& drives) {
  const hal::DriveStatus s = drives.status();
  if (s.state == hal::DriveState::Fault && s.fault_joint >= 0) return s.fault_joint;
  for (int i = 0; i < kLwa4dDofs; ++i) {
    if (drives.joint(i).phase() != co::JointPhase::Enabled) return i;
  }
  return 0;
}

}  // namespace

JointLimits<kLwa4dDofs, double> run_joint_limits(const RunDriveOptions& options) {
  JointLimits<kLwa4dDofs, double> limits = lwa4d_limits<double>();
  if (options.name == "canopen" && options.mode == co::OperationMode::Velocity) {
    const double vl_max = co::millidegrees_to_rad<double>(co::kVlLimit);
    limits.velocity = limits.velocity.cwiseMin(vl_max);
  }
  return limits;
}

co::CanopenConfig<kLwa4dDofs> run_canopen_config(const RunDriveOptions& options) {
  auto c = co::consecutive_nodes<kLwa4dDofs>(static_cast<std::uint8_t>(options.first_node));
  c.joint.mode = options.mode;
  c.exchange_period = std::chrono::milliseconds(options.exchange_ms);
  c.master_heartbeat = 20ms;
  c.joint.boot_timeout = 2000ms;
  c.joint.sdo_timeout = 300ms;
  c.joint.node_heartbeat = 50ms;
  c.joint.node_heartbeat_timeout = 500ms;
  c.joint.master_heartbeat_timeout = 300ms;
  // 0x200E counts interpolation periods (= exchange periods, 0x60C2) without a new set-point
  // before the drive quick-stops on its own (README): 100 ms by default, past a host's stalls
  // of tens of ms (FZI raised its 20 to 100 for quick stops during start-up), inside the
  // master-heartbeat timeout below. A --drive-config file's 0x200E replaces it, and an explicit
  // --setpoint-timeout-ms (kept to 2..255 periods by the parser) replaces both.
  c.joint.sync_timeout_factor = static_cast<std::uint8_t>(std::max(2, 100 / options.exchange_ms));
  // The drives' software limits 0x607D must leave the model's whole range to the controller.
  const JointLimits<kLwa4dDofs, double> model = lwa4d_limits<double>();
  for (int i = 0; i < kLwa4dDofs; ++i) {
    c.required_limits_mdeg[static_cast<std::size_t>(i)] = {
        static_cast<std::int32_t>(std::floor(model.lower(i) * co::kMilliDegreesPerRadian<double>)),
        static_cast<std::int32_t>(std::ceil(model.upper(i) * co::kMilliDegreesPerRadian<double>))};
  }
  // A configuration file replaces the built-in mode, 0x200E, 0x604C, 0x6065, PDO mappings
  // and extra objects (its 0x60C2 has been checked against the exchange period).
  if (options.has_drive_config) co::apply_drive_config(options.drive_config, c.joint);
  if (options.setpoint_timeout_ms != 0) {
    c.joint.sync_timeout_factor = static_cast<std::uint8_t>(options.setpoint_timeout_ms / options.exchange_ms);
  }
  c.joint.stale_limit = static_cast<std::uint8_t>(options.stale_exchanges);
  c.joint.enable_timeout_cycles = static_cast<std::uint16_t>(2000 / options.exchange_ms);
  return c;
}

int RunDrives::open(const RunDriveOptions& options, const Lwa4dVector& start_phi, hal::Clock& clock) {
  if (options.name == "canopen") return open_canopen(options, clock);
  sim_ = std::make_unique<port::sim::KinematicArm>(start_phi);
  drives_ = sim_.get();
  stale_cycles_ = 5;
  description_ = "kinematic LWA4D (port/sim)";
  if (const Status s = drives_->enable(); !s.ok()) {
    std::fprintf(stderr, "spb run: enabling the drives: %s\n", to_string(s.error()));
    return 1;
  }
  (void)drives_->update(clock.now());  // the first measurement
  return -1;
}

int RunDrives::open_canopen(const RunDriveOptions& options, hal::Clock& clock) {
  const co::CanopenConfig<kLwa4dDofs> config = run_canopen_config(options);
  const Result<co::BusLoad> load = co::compute_bus_load(co::bus_traffic(config));
  if (const Status s = co::validate(config); !s.ok()) {
    if (s.error() == Error::CapacityExceeded) {
      std::fprintf(stderr,
                   "spb run: --exchange-ms %d: the CAN bus would be %.0f %% loaded in the worst case at %u bit/s "
                   "(limit %.0f %%); use a longer exchange period\n",
                   options.exchange_ms, load.ok() ? load.value().worst_case * 100.0 : 0.0, config.bitrate,
                   config.max_bus_load * 100.0);
    } else {
      std::fprintf(stderr, "spb run: invalid CANopen configuration (joint %d, --first-node %d): %s\n", s.index() + 1,
                   options.first_node, to_string(s.error()));
    }
    return 2;
  }
  bus_ = std::make_unique<port::linux_::SocketCanBus>();
  port::linux_::SocketCanConfig bus_config;
  bus_config.interface = options.iface.c_str();
  if (const Status s = bus_->open(bus_config); !s.ok()) {
    std::fprintf(stderr, "spb run: --iface %s: %s\n", options.iface.c_str(), bus_->error_message());
    return 1;
  }
  canopen_ = std::make_unique<co::CanopenDrives<kLwa4dDofs>>(*bus_, config);
  drives_ = canopen_.get();
  stale_cycles_ = static_cast<std::uint32_t>(options.exchange_ms) * (config.joint.stale_limit + 1U);

  const hal::Nanoseconds t0 = clock.now();
  (void)drives_->enable();
  bool bus_off = false;
  every_tick(clock, seconds(options.enable_timeout), [&](hal::Nanoseconds now) {
    const Status s = drives_->update(now);
    bus_off = !s.ok() && s.error() == Error::BusOff;
    return bus_off || drives_->status().state != hal::DriveState::Enabling;
  });
  if (bus_off) {
    std::fprintf(stderr, "spb run: CANopen start-up on %s: the bus went bus-off\n", options.iface.c_str());
    return 1;
  }
  // Enabled, and one exchange has brought a measurement from every joint.
  const bool enabled = drives_->status().state == hal::DriveState::Enabled &&
                       every_tick(clock, config.exchange_period * 3 + 100ms, [&](hal::Nanoseconds now) {
                         (void)drives_->update(now);
                         return drives_->read().valid;
                       });
  if (!enabled) {
    std::fprintf(stderr, "spb run: CANopen start-up on %s %s: ", options.iface.c_str(),
                 drives_->status().state == hal::DriveState::Fault ? "failed" : "timed out");
    std::fprintf(stderr, "%s after %.2f s\n", describe_joint(*canopen_, first_problem_joint(*canopen_)).c_str(),
                 static_cast<double>((clock.now() - t0).count()) * 1e-9);
    drives_->disable();
    drain(clock, 0.05);
    return 1;
  }
  char text[320];
  int n = std::snprintf(text, sizeof text,
                        "CANopen CiA 402 in %s mode, nodes %d-%d on %s, exchange every %d ms (bus load %.0f %% "
                        "worst case), enabled in %.0f ms; vendor 0x%08X, firmware revisions",
                        options.mode == co::OperationMode::Velocity             ? "vl"
                        : options.mode == co::OperationMode::CyclicSyncPosition ? "cyclic synchronous position"
                                                                                : "interpolated position",
                        options.first_node, options.first_node + kLwa4dDofs - 1, options.iface.c_str(),
                        options.exchange_ms, load.ok() ? load.value().worst_case * 100.0 : 0.0,
                        static_cast<double>((clock.now() - t0).count()) * 1e-6,
                        static_cast<unsigned>(canopen_->joint(0).identity().vendor_id));
  // The firmware revision (0x1018:3) behind unit quirks such as 0.62's INT16_MIN, per joint.
  for (int i = 0; i < kLwa4dDofs && n > 0 && static_cast<std::size_t>(n) < sizeof text; ++i) {
    n += std::snprintf(text + n, sizeof text - static_cast<std::size_t>(n), "%s%u", i == 0 ? " " : ",",
                       static_cast<unsigned>(canopen_->joint(i).identity().revision));
  }
  description_ = text;
  description_ += options.has_drive_config ? "; start-up objects and PDO mappings from " : "; built-in start-up objects";
  if (options.has_drive_config) description_ += options.drive_config_path;
  return -1;
}

RunDrives::~RunDrives() {
  if (!canopen_) return;  // created only once its configuration has been validated
  if (const Status s = canopen_->release(); !s.ok()) {
    std::fprintf(stderr, "spb run: warning: NMT reset communication to joint %d failed (%s): its drive will "
                 "register the master's silence as a heartbeat loss\n", s.index() + 1, to_string(s.error()));
  }
}

std::string RunDrives::fault_description() const {
  if (drives_ == nullptr || drives_->status().state != hal::DriveState::Fault) return "";
  if (!canopen_) return "drive fault";
  return describe_joint(*canopen_, first_problem_joint(*canopen_));
}

void RunDrives::drain(hal::Clock& clock, double span) {
  if (!canopen_) return;
  every_tick(clock, app::seconds(span), [&](hal::Nanoseconds now) {
    (void)canopen_->update(now);
    return false;
  });
}

}  // namespace spb::app
