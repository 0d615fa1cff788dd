#pragma once
// Why the arm stopped: the reasons of the safe stop (safe_stop.hpp), the tracking cycle
// (tracking_cycle.hpp) and the cyclic executive (cyclic_executive.hpp).

#include <cstdint>

namespace spb {

/// Why the arm stopped (or None while running).
enum class StopReason : std::uint8_t {
  None,              ///< not stopping
  Completed,         ///< the planned run ended (duration elapsed)
  Request,           ///< operator or signal (Ctrl-C, SIGTERM) asked to stop
  Overrun,           ///< the executive's overrun policy: N consecutive overruns
  Watchdog,          ///< the control task did not kick the watchdog in time
  DriveFault,        ///< the drives report a fault
  DriveError,        ///< a drive call failed (bus off, timeout, command refused)
  StaleMeasurement,  ///< no fresh joint measurement for K cycles
  NonFiniteCommand,  ///< the controller produced a NaN or infinite joint velocity
  ControllerError,   ///< the controller refused its inputs (e.g. a non-unit reference)
  LateCycle,         ///< a cycle was released later than the tracking cycle's window
  OutOfReach,        ///< the path left the arm's reach (tracking error past its bound)
  PositionLimit,     ///< the path needs a joint past its position limit
};

/// Short, stable name of a stop reason (never null).
constexpr const char* to_string(StopReason r) noexcept {
  switch (r) {
    case StopReason::None: return "none";
    case StopReason::Completed: return "completed";
    case StopReason::Request: return "stop requested";
    case StopReason::Overrun: return "consecutive overruns";
    case StopReason::Watchdog: return "watchdog expired";
    case StopReason::DriveFault: return "drive fault";
    case StopReason::DriveError: return "drive error";
    case StopReason::StaleMeasurement: return "stale measurement";
    case StopReason::NonFiniteCommand: return "non-finite command";
    case StopReason::ControllerError: return "controller error";
    case StopReason::LateCycle: return "late cycle";
    case StopReason::OutOfReach: return "target out of reach";
    case StopReason::PositionLimit: return "joint position limit";
  }
  return "unknown";
}

}  // namespace spb
