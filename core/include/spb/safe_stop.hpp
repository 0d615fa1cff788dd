#pragma once
// The defined stop of the arm: why it was entered, and the ramp that brings the joint velocity
// command to zero with a bounded deceleration before the drives are disabled.
//
// One state machine: Armed -> Ramping -> Stopped. It is entered (first reason wins, with the
// cycle recorded) on a request, the executive's overrun policy or watchdog, a drive fault or
// error, a stale measurement for K cycles, or a non-finite or failed controller output. While Ramping, every
// cycle commands v_k+1 = v_k * max(0, 1 - a*dt/|v_k|_inf): every joint decelerates at most
// a (rad/s^2), all joints reach zero on the same cycle, and the joint-space direction is
// kept. The first zero command is sent once; the step after it disables the drives. A drive
// fault skips the ramp (a faulted drive follows no command; its own fault reaction applies).

#include <Eigen/Core>
#include <chrono>
#include <cmath>
#include <cstdint>

#include "spb/result.hpp"
#include "spb/stop_reason.hpp"

namespace spb {

/// State of the stop machine.
enum class SafeStopState : std::uint8_t {
  Armed,    ///< normal operation; supervision active
  Ramping,  ///< commanding the deceleration ramp
  Stopped,  ///< drives disabled; terminal
};

/// Short, stable name of a stop state (never null).
constexpr const char* to_string(SafeStopState s) noexcept {
  switch (s) {
    case SafeStopState::Armed: return "armed";
    case SafeStopState::Ramping: return "ramping";
    case SafeStopState::Stopped: return "stopped";
  }
  return "unknown";
}

/// Supervision and stop ramp for Dofs joints commanded in velocity (rad/s). No heap; every
/// member function is real-time safe.
template <int Dofs, class Scalar = double>
class SafeStop {
 public:
  using Vector = Eigen::Matrix<Scalar, Dofs, 1>;

  /// Parameters; see configure().
  struct Config {
    Scalar max_deceleration = Scalar(2);  ///< ramp bound per joint (rad/s^2), > 0
    Scalar period = Scalar(0.001);        ///< cycle time of step() (s), > 0
    std::uint32_t stale_limit = 5;        ///< cycles without a fresh measurement that stop, >= 1
  };

  /// What to do this cycle while stopping.
  struct Action {
    Vector command = Vector::Zero();  ///< joint velocity to command (rad/s); finite
    bool disable = false;             ///< true: disable the drives now (command is zero)
  };

  SafeStop() noexcept = default;

  /// Validates and applies config; resets to Armed. Errors: InvalidArgument (deceleration or
  /// period not finite and > 0, stale_limit 0). On error the previous config is kept.
  Status configure(const Config& config) noexcept {
    if (!(std::isfinite(config.max_deceleration) && config.max_deceleration > Scalar(0)) ||
        !(std::isfinite(config.period) && config.period > Scalar(0)) || config.stale_limit == 0) {
      return Error::InvalidArgument;
    }
    config_ = config;
    reset();
    return {};
  }

  /// Back to Armed with a zero last command and no measurement seen.
  void reset() noexcept {
    state_ = SafeStopState::Armed;
    reason_ = StopReason::None;
    stop_cycle_ = 0;
    last_command_.setZero();
    ramp_.setZero();
    zero_sent_ = false;
    stale_cycles_ = 0;
    have_stamp_ = false;
    last_stamp_ = std::chrono::nanoseconds(0);
  }

  /// Enters the stop at `cycle` for `reason` (ignored when None or when already stopping:
  /// the first reason wins). The ramp starts from the last finite command accepted by
  /// check_command().
  void trigger(StopReason reason, std::uint64_t cycle) noexcept {
    if (state_ != SafeStopState::Armed || reason == StopReason::None) return;
    state_ = SafeStopState::Ramping;
    reason_ = reason;
    stop_cycle_ = cycle;
    ramp_ = reason == StopReason::DriveFault ? Vector::Zero() : last_command_;
    zero_sent_ = reason == StopReason::DriveFault;
  }

  /// Supervises the measurement of `cycle`: fresh when valid and stamped later than the last
  /// fresh one. stale_limit consecutive cycles without a fresh one trigger StaleMeasurement.
  /// Returns true while Armed.
  bool check_measurement(std::uint64_t cycle, bool valid, std::chrono::nanoseconds stamp) noexcept {
    if (state_ != SafeStopState::Armed) return false;
    if (valid && (!have_stamp_ || stamp > last_stamp_)) {
      have_stamp_ = true;
      last_stamp_ = stamp;
      stale_cycles_ = 0;
    } else if (++stale_cycles_ >= config_.stale_limit) {
      trigger(StopReason::StaleMeasurement, cycle);
    }
    return armed();
  }

  /// Supervises the drive state of `cycle`: a fault triggers DriveFault. Returns true while
  /// Armed.
  bool check_drives(std::uint64_t cycle, bool fault) noexcept {
    if (fault) trigger(StopReason::DriveFault, cycle);
    return armed();
  }

  /// Supervises the controller output of `cycle`: any non-finite entry triggers
  /// NonFiniteCommand (the command is then not remembered); a finite one becomes the ramp's
  /// starting point. Returns true while Armed, i.e. when `command` may be sent.
  bool check_command(std::uint64_t cycle, const Vector& command) noexcept {
    if (state_ != SafeStopState::Armed) return false;
    if (!command.allFinite()) {
      trigger(StopReason::NonFiniteCommand, cycle);
      return false;
    }
    last_command_ = command;
    return true;
  }

  /// One cycle of the stop. Ramping: the next ramp command, then (the cycle after the first
  /// zero command) disable=true and the state becomes Stopped. Stopped: zero and disable.
  /// Armed: zero command, no disable (nothing to do; call trigger() first).
  Action step() noexcept {
    Action action;
    if (state_ == SafeStopState::Armed) return action;
    if (state_ == SafeStopState::Stopped || zero_sent_) {
      state_ = SafeStopState::Stopped;
      action.disable = true;
      return action;
    }
    const Scalar peak = ramp_.cwiseAbs().maxCoeff();
    const Scalar dv = config_.max_deceleration * config_.period;
    if (peak <= dv) {
      ramp_.setZero();
    } else {
      ramp_ *= Scalar(1) - dv / peak;
    }
    zero_sent_ = ramp_.isZero(Scalar(0));
    action.command = ramp_;
    return action;
  }

  /// Skips the rest of the ramp: the next step() disables (for a refused ramp command).
  void abort_ramp() noexcept {
    if (state_ == SafeStopState::Ramping) {
      ramp_.setZero();
      zero_sent_ = true;
    }
  }

  [[nodiscard]] SafeStopState state() const noexcept { return state_; }
  [[nodiscard]] bool armed() const noexcept { return state_ == SafeStopState::Armed; }
  /// Reason of the stop, None while Armed.
  [[nodiscard]] StopReason reason() const noexcept { return reason_; }
  /// Cycle passed to the trigger that started the stop (0 while Armed).
  [[nodiscard]] std::uint64_t stop_cycle() const noexcept { return stop_cycle_; }
  /// Command the ramp will start from if triggered now (rad/s).
  [[nodiscard]] const Vector& last_command() const noexcept { return last_command_; }
  /// Consecutive cycles without a fresh measurement.
  [[nodiscard]] std::uint32_t stale_cycles() const noexcept { return stale_cycles_; }
  [[nodiscard]] const Config& config() const noexcept { return config_; }

 private:
  Config config_{};
  SafeStopState state_ = SafeStopState::Armed;
  StopReason reason_ = StopReason::None;
  std::uint64_t stop_cycle_ = 0;
  Vector last_command_ = Vector::Zero();
  Vector ramp_ = Vector::Zero();
  bool zero_sent_ = false;
  std::uint32_t stale_cycles_ = 0;
  bool have_stamp_ = false;
  std::chrono::nanoseconds last_stamp_{0};
};

}  // namespace spb
