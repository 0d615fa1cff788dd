#pragma once
// Joint drives interface: what the executive and controller see of the arm's motors. The
// controller never knows whether the drives are simulated, on CANopen or something else.

#include <Eigen/Core>
#include <cstdint>

#include "spb/hal/clock.hpp"
#include "spb/result.hpp"

namespace spb::hal {

/// Power state of the drive group as a whole.
enum class DriveState : std::uint8_t {
  Disabled,  ///< no torque; safe
  Enabling,  ///< enable requested, not all joints operational yet
  Enabled,   ///< all joints accept velocity commands
  Fault,     ///< at least one joint reports a fault; see DriveStatus
};

/// State of the drive group and, in Fault, which joint and what code.
struct DriveStatus {
  DriveState state = DriveState::Disabled;
  std::int32_t fault_joint = -1;  ///< index of the first faulted joint, or -1
  std::uint32_t fault_code = 0;   ///< implementation-specific code (CiA 402: EMCY error code)
};

/// Measured joint positions (rad) and velocities (rad/s) with the time they were taken.
template <int Dofs, class Scalar = double>
struct JointMeasurement {
  Eigen::Matrix<Scalar, Dofs, 1> position = Eigen::Matrix<Scalar, Dofs, 1>::Zero();
  Eigen::Matrix<Scalar, Dofs, 1> velocity = Eigen::Matrix<Scalar, Dofs, 1>::Zero();
  Nanoseconds stamp{0};  ///< when the measurement was taken, on the executive's clock
  bool valid = false;    ///< false until the first measurement and whenever data is stale
};

/// A group of Dofs joint drives commanded in velocity. Calls are real-time safe.
/// Allocated statically by the application; protected non-virtual destructor (see Clock).
template <int Dofs, class Scalar = double>
class JointDrives {
 public:
  using Vector = Eigen::Matrix<Scalar, Dofs, 1>;
  using Measurement = JointMeasurement<Dofs, Scalar>;

  JointDrives(const JointDrives&) = delete;
  JointDrives& operator=(const JointDrives&) = delete;

  /// Advances the drives' own machinery (bus exchange, simulation) to time `now`; called by
  /// the owner at its configured rate. Errors: implementation-specific (BusOff, Timeout...).
  Status update(Nanoseconds now) noexcept { return do_update(now); }
  /// Requests the Enabled state; progress is reported by status(). Errors: DriveFault.
  Status enable() noexcept { return do_enable(); }
  /// Removes power from all joints (always accepted).
  void disable() noexcept { do_disable(); }
  /// Latest measurement (valid=false when stale or not yet received).
  [[nodiscard]] Measurement read() const noexcept { return do_read(); }
  /// Commands joint velocities (rad/s). Errors: NonFinite, DriveFault, InvalidArgument
  /// (not Enabled).
  Status command_velocity(const Vector& velocity) noexcept { return do_command_velocity(velocity); }
  /// Group state and fault information.
  [[nodiscard]] DriveStatus status() const noexcept { return do_status(); }

 protected:
  JointDrives() = default;
  ~JointDrives() = default;

 private:
  virtual Status do_update(Nanoseconds now) noexcept = 0;
  virtual Status do_enable() noexcept = 0;
  virtual void do_disable() noexcept = 0;
  virtual Measurement do_read() const noexcept = 0;
  virtual Status do_command_velocity(const Vector& velocity) noexcept = 0;
  virtual DriveStatus do_status() const noexcept = 0;
};

}  // namespace spb::hal
