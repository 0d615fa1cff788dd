#pragma once
// Kinematic simulation of a 7-joint arm behind the JointDrives interface: each update(now)
// integrates the commanded joint velocities over the time since the previous update. Options,
// off by default: a first-order lag between commanded and actual velocity, and Gaussian
// measurement noise from a seeded generator (deterministic, no heap). No joint limits are
// enforced: the simulated arm goes where it is commanded, so tests can see limit violations.

#include <Eigen/Core>
#include <cstdint>

#include "spb/hal/joint_drives.hpp"
#include "spb/result.hpp"

namespace spb::port::sim {

/// Options of KinematicArm. All zero: ideal integrator, exact measurements.
struct KinematicArmConfig {
  double velocity_lag = 0.0;     ///< time constant (s) of actual velocity following the command; 0: none
  double position_noise = 0.0;   ///< standard deviation (rad) added to measured positions
  double velocity_noise = 0.0;   ///< standard deviation (rad/s) added to measured velocities
  std::uint64_t seed = 1;        ///< noise generator seed
};

/// A 7-joint kinematic arm commanded in velocity (rad/s), measured in position (rad) and
/// velocity. Starts Disabled at the configured position with zero velocity. Real-time safe.
class KinematicArm final : public hal::JointDrives<7, double> {
 public:
  /// Arm at joint angles `start` (rad). Invalid options (negative or non-finite) are replaced
  /// by zero; check with configure() to get an error instead.
  explicit KinematicArm(const Vector& start = Vector::Zero(), const KinematicArmConfig& config = {}) noexcept;

  /// Sets the options. Errors: NonFinite, InvalidArgument (a negative value); then unchanged.
  Status configure(const KinematicArmConfig& config) noexcept;
  /// Teleports the arm to `position` (rad) at rest and restarts the time base; measurements
  /// are invalid until the next update(). Errors: NonFinite.
  Status reset(const Vector& position) noexcept;
  /// True joint angles (rad), without measurement noise.
  [[nodiscard]] const Vector& true_position() const noexcept { return position_; }
  /// True joint velocities (rad/s), without measurement noise.
  [[nodiscard]] const Vector& true_velocity() const noexcept { return velocity_; }

 private:
  Status do_update(hal::Nanoseconds now) noexcept override;
  Status do_enable() noexcept override;
  void do_disable() noexcept override;
  Measurement do_read() const noexcept override;
  Status do_command_velocity(const Vector& velocity) noexcept override;
  hal::DriveStatus do_status() const noexcept override;

  double gaussian() noexcept;

  KinematicArmConfig config_{};
  Vector position_ = Vector::Zero();
  Vector velocity_ = Vector::Zero();
  Vector command_ = Vector::Zero();
  Measurement measurement_{};
  hal::Nanoseconds last_{0};
  bool started_ = false;
  hal::DriveState state_ = hal::DriveState::Disabled;
  std::uint64_t rng_state_ = 1;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace spb::port::sim
