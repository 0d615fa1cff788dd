#pragma once
// The joint drives behind `spb run --drives NAME`: the kinematic arm of port/sim, or the
// LWA4's CiA 402 modules over CANopen on a SocketCAN interface. Built, configured and brought
// to Operation Enabled here, before the real-time loop starts; the loop then sees only
// hal::JointDrives.

#include <cstdint>
#include <memory>
#include <string>

#include "spb/hal/canopen/canopen_drives.hpp"
#include "spb/hal/canopen/drive_config.hpp"
#include "spb/hal/clock.hpp"
#include "spb/hal/joint_drives.hpp"
#include "spb/port/linux/socket_can_bus.hpp"
#include "spb/port/sim/kinematic_arm.hpp"
#include "spb/tasks.hpp"

namespace spb::app {

/// Names --drives accepts, for help and error texts.
inline constexpr const char* kRunDriveNames = "sim, canopen";

/// What --drives and its options ask for.
struct RunDriveOptions {
  std::string name;        ///< "sim" or "canopen"
  std::string iface;       ///< canopen: SocketCAN interface (can0, vcan0...)
  int first_node = 3;      ///< canopen: node id of joint 1; joints are consecutive
  int exchange_ms = 4;     ///< canopen: SYNC/PDO exchange period (ms)
  int stale_exchanges = 5; ///< canopen: exchanges in a row without TPDOs before a joint faults
  /// canopen: the drives quick-stop on their own after this long without a new set-point
  /// (0x200E, written in exchange periods: 2 to 255 of them); 0 = 100 ms, at least 2 periods
  int setpoint_timeout_ms = 0;
  /// canopen: interpolated position (0x60C1, INT32 milli-degrees: the joints' full speed) or
  /// velocity "vl" (0x6042, INT16 milli-degrees/s: at most 32.767 degrees/s), or cyclic
  /// synchronous position "csp" (0x607A, INT32 milli-degrees, for drives that have it)
  hal::canopen::OperationMode mode = hal::canopen::OperationMode::InterpolatedPosition;
  double enable_timeout = 10.0;  ///< canopen: s allowed from start-up to Operation Enabled
  /// canopen: the start-up objects and PDO mappings of --drive-config FILE (when has_drive_config);
  /// otherwise the built-in values, which config/prl_plus.dcf repeats.
  bool has_drive_config = false;
  std::string drive_config_path;
  hal::canopen::DriveConfigFile drive_config{};
};

/// The CANopen group settings spb run uses for the LWA4 (node ids, exchange period, and
/// timeouts that tolerate a non-real-time host such as the test VM).
hal::canopen::CanopenConfig<kLwa4dDofs> run_canopen_config(const RunDriveOptions& options);

/// The joint limits the controller must respect with these drives: the LWA4D's, with the
/// velocities capped to what a vl target can express in vl mode (the controller then scales
/// the whole command, keeping its direction, instead of the drive clamping single joints).
JointLimits<kLwa4dDofs, double> run_joint_limits(const RunDriveOptions& options);

/// Owns the chosen back-end.
class RunDrives {
 public:
  using Drives = hal::JointDrives<kLwa4dDofs, double>;

  RunDrives() = default;
  RunDrives(const RunDrives&) = delete;
  RunDrives& operator=(const RunDrives&) = delete;
  /// CANopen: hands the drives back (CanopenDrives::release()), in whatever state the run
  /// left them, so they do not fault on the master's silence once spb run has exited.
  ~RunDrives();

  /// Builds the back-end and enables it: the kinematic arm starts at `start_phi`; CANopen
  /// opens the interface, validates the configuration (bus load included), runs the NMT/SDO
  /// start-up and waits for every joint to be Operation Enabled, calling update() once per
  /// millisecond on `clock`. Returns -1 when enabled, else the exit status (2: invalid
  /// options or configuration, 1: the bus or a drive failed) after one line on stderr.
  int open(const RunDriveOptions& options, const Lwa4dVector& start_phi, hal::Clock& clock);

  /// The enabled drives (after open() returned -1).
  [[nodiscard]] Drives& drives() noexcept { return *drives_; }
  /// Loop cycles (1 ms) without a new measurement before the safe stop: a little more than
  /// the back-end's own staleness limit, since CANopen measurements arrive once per exchange.
  [[nodiscard]] std::uint32_t stale_cycles() const noexcept { return stale_cycles_; }
  /// One line describing the drives, for the run summary.
  [[nodiscard]] const std::string& description() const noexcept { return description_; }
  /// Which joint faulted and why, when the drives are in Fault ("" otherwise).
  [[nodiscard]] std::string fault_description() const;
  /// After the loop: keeps the exchange running for `seconds` so the last command (the
  /// safe stop's disable) reaches the drives. Nothing to do for the kinematic arm.
  void drain(hal::Clock& clock, double span);

 private:
  int open_canopen(const RunDriveOptions& options, hal::Clock& clock);

  std::unique_ptr<port::sim::KinematicArm> sim_;
  std::unique_ptr<port::linux_::SocketCanBus> bus_;
  std::unique_ptr<hal::canopen::CanopenDrives<kLwa4dDofs>> canopen_;
  Drives* drives_ = nullptr;
  std::uint32_t stale_cycles_ = 5;
  std::string description_;
};

}  // namespace spb::app
