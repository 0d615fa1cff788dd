#include "spb/port/sim/kinematic_arm.hpp"

#include <cmath>
#include <numbers>

namespace spb::port::sim {

namespace {

bool valid_option(double value) noexcept { return std::isfinite(value) && value >= 0.0; }

KinematicArmConfig sanitised(const KinematicArmConfig& c) noexcept {
  KinematicArmConfig r = c;
  if (!valid_option(r.velocity_lag)) r.velocity_lag = 0.0;
  if (!valid_option(r.position_noise)) r.position_noise = 0.0;
  if (!valid_option(r.velocity_noise)) r.velocity_noise = 0.0;
  return r;
}

// splitmix64: small, fast, portable; the same sequence on every platform.
std::uint64_t next_random(std::uint64_t& state) noexcept {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// Uniform in (0, 1]: never 0, so log() below is finite.
double uniform(std::uint64_t& state) noexcept {
  return (static_cast<double>(next_random(state) >> 11) + 1.0) * 0x1.0p-53;
}

}  // namespace

KinematicArm::KinematicArm(const Vector& start, const KinematicArmConfig& config) noexcept
    : config_(sanitised(config)), rng_state_(config.seed) {
  if (start.allFinite()) position_ = start;
}

Status KinematicArm::configure(const KinematicArmConfig& config) noexcept {
  if (!std::isfinite(config.velocity_lag) || !std::isfinite(config.position_noise) ||
      !std::isfinite(config.velocity_noise)) {
    return Status(Error::NonFinite);
  }
  if (!valid_option(config.velocity_lag) || !valid_option(config.position_noise) ||
      !valid_option(config.velocity_noise)) {
    return Status(Error::InvalidArgument);
  }
  config_ = config;
  rng_state_ = config.seed;
  has_spare_ = false;
  return Status();
}

Status KinematicArm::reset(const Vector& position) noexcept {
  if (!position.allFinite()) return Status(Error::NonFinite);
  position_ = position;
  velocity_.setZero();
  command_.setZero();
  measurement_ = Measurement{};
  started_ = false;
  return Status();
}

double KinematicArm::gaussian() noexcept {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  const double r = std::sqrt(-2.0 * std::log(uniform(rng_state_)));
  const double a = 2.0 * std::numbers::pi * uniform(rng_state_);
  spare_ = r * std::sin(a);
  has_spare_ = true;
  return r * std::cos(a);
}

Status KinematicArm::do_update(hal::Nanoseconds now) noexcept {
  if (started_ && now < last_) return Status(Error::InvalidArgument);
  const double dt = started_ ? std::chrono::duration<double>(now - last_).count() : 0.0;
  started_ = true;
  last_ = now;
  const Vector target = state_ == hal::DriveState::Enabled ? command_ : Vector::Zero();
  if (config_.velocity_lag > 0.0) {
    // Exact solution of tau v' = target - v over dt; its integral moves the position.
    const double decay = std::exp(-dt / config_.velocity_lag);
    const Vector v0 = velocity_;
    velocity_ = target + (v0 - target) * decay;
    position_ += target * dt + (v0 - target) * (config_.velocity_lag * (1.0 - decay));
  } else {
    velocity_ = target;
    position_ += target * dt;
  }
  measurement_.position = position_;
  measurement_.velocity = velocity_;
  if (config_.position_noise > 0.0) {
    for (int i = 0; i < 7; ++i) measurement_.position(i) += config_.position_noise * gaussian();
  }
  if (config_.velocity_noise > 0.0) {
    for (int i = 0; i < 7; ++i) measurement_.velocity(i) += config_.velocity_noise * gaussian();
  }
  measurement_.stamp = now;
  measurement_.valid = true;
  return Status();
}

Status KinematicArm::do_enable() noexcept {
  state_ = hal::DriveState::Enabled;
  return Status();
}

void KinematicArm::do_disable() noexcept {
  state_ = hal::DriveState::Disabled;
  command_.setZero();
}

KinematicArm::Measurement KinematicArm::do_read() const noexcept { return measurement_; }

Status KinematicArm::do_command_velocity(const Vector& velocity) noexcept {
  if (!velocity.allFinite()) return Status(Error::NonFinite);
  if (state_ != hal::DriveState::Enabled) return Status(Error::InvalidArgument);
  command_ = velocity;
  return Status();
}

hal::DriveStatus KinematicArm::do_status() const noexcept {
  hal::DriveStatus s;
  s.state = state_;
  return s;
}

}  // namespace spb::port::sim
