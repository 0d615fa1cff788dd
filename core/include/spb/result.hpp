#pragma once
// Error reporting for the whole library: one enum of specific errors, one status type and one
// value-or-error type. No exceptions, no heap. A state (finished, waiting) is never an Error.

#include <cstdint>
#include <utility>

namespace spb {

/// Every way a fallible spb call can fail. Append new values at the end of their group.
enum class Error : std::uint8_t {
  // Input validation (trajectory, timing, configuration).
  TooFewWaypoints,     ///< fewer than 2 waypoints
  CapacityExceeded,    ///< more items than the fixed capacity
  NonFinite,           ///< a NaN or infinity in an input or a result
  NonIncreasingTime,   ///< waypoint time not strictly greater than the previous one
  NonPositiveBlend,    ///< blend time <= 0
  BlendOverlap,        ///< blend windows of neighbouring waypoints overlap
  NotUnitQuaternion,   ///< quaternion norm too far from 1 to normalise silently
  InvalidArgument,     ///< a parameter outside its documented domain
  InfeasibleLimits,    ///< limits that no trajectory can satisfy (zero or negative)
  ZeroLengthSegment,   ///< consecutive waypoints identical where motion is required
  // Control.
  JointLimit,          ///< a joint is at or past its position limit
  // Hardware and protocols.
  BusOff,              ///< CAN controller is bus-off
  Timeout,             ///< no answer within the allowed time
  NotSupported,        ///< the platform or kernel lacks a needed feature
  NoSuchDevice,        ///< interface or device does not exist
  DeviceDown,          ///< interface exists but is down
  WouldBlock,          ///< a non-blocking call could not complete now (queue full)
  IoError,             ///< an operating-system call failed
  ProtocolError,       ///< a peer sent something the protocol does not allow
  DriveFault,          ///< a drive reports a fault
  Overrun,             ///< a cycle ended after the next release
  Aborted,             ///< the operation was aborted by the peer or by request
  ParseError,          ///< malformed text input
  PermissionDenied,    ///< the OS refused for lack of privilege (root, CAP_SYS_NICE, RLIMIT_MEMLOCK)
};

/// Short, stable, human-readable name of an error (never null).
constexpr const char* to_string(Error e) noexcept {
  switch (e) {
    case Error::TooFewWaypoints: return "too few waypoints (need at least 2)";
    case Error::CapacityExceeded: return "capacity exceeded";
    case Error::NonFinite: return "non-finite number";
    case Error::NonIncreasingTime: return "time not strictly increasing";
    case Error::NonPositiveBlend: return "blend time must be > 0";
    case Error::BlendOverlap: return "blend windows overlap";
    case Error::NotUnitQuaternion: return "quaternion is not unit norm";
    case Error::InvalidArgument: return "invalid argument";
    case Error::InfeasibleLimits: return "infeasible limits";
    case Error::ZeroLengthSegment: return "zero-length segment";
    case Error::JointLimit: return "joint position limit";
    case Error::BusOff: return "CAN bus-off";
    case Error::Timeout: return "timeout";
    case Error::NotSupported: return "not supported";
    case Error::NoSuchDevice: return "no such device";
    case Error::DeviceDown: return "device is down";
    case Error::WouldBlock: return "would block";
    case Error::IoError: return "I/O error";
    case Error::ProtocolError: return "protocol error";
    case Error::DriveFault: return "drive fault";
    case Error::Overrun: return "cycle overrun";
    case Error::Aborted: return "aborted";
    case Error::ParseError: return "parse error";
    case Error::PermissionDenied: return "permission denied";
  }
  return "unknown error";
}

/// Outcome of a call that returns no value: ok, or an Error with the index of the offending
/// item (waypoint, joint, node...) or -1 when no single item is to blame.
class [[nodiscard]] Status {
 public:
  constexpr Status() noexcept = default;
  constexpr Status(Error e, std::int32_t index = -1) noexcept  // NOLINT: implicit on purpose
      : failed_(true), error_(e), index_(index) {}

  [[nodiscard]] constexpr bool ok() const noexcept { return !failed_; }
  constexpr explicit operator bool() const noexcept { return ok(); }
  /// The error; meaningful only when !ok().
  [[nodiscard]] constexpr Error error() const noexcept { return error_; }
  /// Index of the offending item, or -1.
  [[nodiscard]] constexpr std::int32_t index() const noexcept { return index_; }

  friend constexpr bool operator==(const Status& a, const Status& b) noexcept {
    return a.failed_ == b.failed_ && (!a.failed_ || (a.error_ == b.error_ && a.index_ == b.index_));
  }

 private:
  bool failed_ = false;
  Error error_ = Error::InvalidArgument;
  std::int32_t index_ = -1;
};

/// A value or a Status that is not ok. T must be default-constructible (small value types).
template <class T>
class [[nodiscard]] Result {
 public:
  constexpr Result(T value) noexcept : value_(std::move(value)) {}  // NOLINT: implicit
  constexpr Result(Status failure) noexcept : status_(failure) {}   // NOLINT: implicit
  constexpr Result(Error e, std::int32_t index = -1) noexcept : status_(e, index) {}  // NOLINT

  [[nodiscard]] constexpr bool ok() const noexcept { return status_.ok(); }
  constexpr explicit operator bool() const noexcept { return ok(); }
  [[nodiscard]] constexpr const Status& status() const noexcept { return status_; }
  [[nodiscard]] constexpr Error error() const noexcept { return status_.error(); }
  [[nodiscard]] constexpr std::int32_t index() const noexcept { return status_.index(); }
  /// The value; meaningful only when ok().
  [[nodiscard]] constexpr const T& value() const& noexcept { return value_; }
  [[nodiscard]] constexpr T& value() & noexcept { return value_; }

 private:
  T value_{};
  Status status_{};
};

}  // namespace spb
