#pragma once
// Unit scaling between spb's SI joint units and the PRL+ drive units: positions (0x6064,
// 0x60C1:1) in milli-degrees INT32, velocities (0x606C, 0x6042) in milli-degrees per second.
// The vl target is INT16 and is clamped to +-32767 (never INT16_MIN: firmware 0.62 misreads
// it); every clamp is reported to the caller.

#include <cmath>
#include <cstdint>
#include <limits>

#include "spb/result.hpp"

namespace spb::hal::canopen {

/// Milli-degrees per radian.
template <class Scalar>
inline constexpr Scalar kMilliDegreesPerRadian = static_cast<Scalar>(180000.0 / 3.14159265358979323846);

/// Largest magnitude sent as a vl target (INT16_MIN is never sent).
inline constexpr std::int16_t kVlLimit = 32767;

/// A value converted to a drive integer, and whether it had to be clamped to fit.
template <class Int>
struct Scaled {
  Int value = 0;
  bool clamped = false;
};

/// rad/s to a vl target in milli-degrees/s, rounded to nearest and clamped to +-32767 (about
/// +-0.572 rad/s). Errors: NonFinite. Real-time safe.
template <class Scalar>
Result<Scaled<std::int16_t>> velocity_to_vl(Scalar rad_per_s) noexcept {
  if (!std::isfinite(rad_per_s)) return Error::NonFinite;
  const Scalar mdeg = std::round(rad_per_s * kMilliDegreesPerRadian<Scalar>);
  if (mdeg > static_cast<Scalar>(kVlLimit)) return Scaled<std::int16_t>{kVlLimit, true};
  if (mdeg < -static_cast<Scalar>(kVlLimit)) return Scaled<std::int16_t>{static_cast<std::int16_t>(-kVlLimit), true};
  return Scaled<std::int16_t>{static_cast<std::int16_t>(mdeg), false};
}

/// rad to milli-degrees INT32, rounded and clamped to the INT32 range (about +-37479 rad).
/// Errors: NonFinite. Real-time safe.
template <class Scalar>
Result<Scaled<std::int32_t>> position_to_millidegrees(Scalar rad) noexcept {
  if (!std::isfinite(rad)) return Error::NonFinite;
  const double mdeg = std::round(static_cast<double>(rad) * kMilliDegreesPerRadian<double>);
  constexpr double kMax = std::numeric_limits<std::int32_t>::max();
  constexpr double kMin = std::numeric_limits<std::int32_t>::min();
  if (mdeg > kMax) return Scaled<std::int32_t>{std::numeric_limits<std::int32_t>::max(), true};
  if (mdeg < kMin) return Scaled<std::int32_t>{std::numeric_limits<std::int32_t>::min(), true};
  return Scaled<std::int32_t>{static_cast<std::int32_t>(mdeg), false};
}

/// Milli-degrees (or milli-degrees/s) to rad (or rad/s). Real-time safe.
template <class Scalar>
constexpr Scalar millidegrees_to_rad(std::int32_t mdeg) noexcept {
  return static_cast<Scalar>(static_cast<double>(mdeg) / kMilliDegreesPerRadian<double>);
}

}  // namespace spb::hal::canopen
