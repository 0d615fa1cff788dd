#pragma once
// CiA 402 drive profile: the power state machine (statusword decode, controlword commands and
// the drive-side transitions), modes of operation, and what the master sends to walk a drive
// to Operation Enabled. Pure functions, real-time safe.

#include <cstdint>

namespace spb::hal::canopen {

/// States of the CiA 402 power state machine.
enum class Cia402State : std::uint8_t {
  NotReadyToSwitchOn,
  SwitchOnDisabled,
  ReadyToSwitchOn,
  SwitchedOn,
  OperationEnabled,
  QuickStopActive,
  FaultReactionActive,
  Fault,
};

/// Short name of a state (never null).
const char* to_string(Cia402State s) noexcept;

/// Statusword (0x6041) bits.
namespace statusword {
inline constexpr std::uint16_t kReadyToSwitchOn = 1U << 0;
inline constexpr std::uint16_t kSwitchedOn = 1U << 1;
inline constexpr std::uint16_t kOperationEnabled = 1U << 2;
inline constexpr std::uint16_t kFault = 1U << 3;
inline constexpr std::uint16_t kVoltageEnabled = 1U << 4;
inline constexpr std::uint16_t kQuickStop = 1U << 5;  ///< 0 = quick stop active
inline constexpr std::uint16_t kSwitchOnDisabled = 1U << 6;
inline constexpr std::uint16_t kWarning = 1U << 7;
inline constexpr std::uint16_t kRemote = 1U << 9;
inline constexpr std::uint16_t kTargetReached = 1U << 10;
inline constexpr std::uint16_t kInternalLimit = 1U << 11;
/// Bit 12 in interpolated position mode: "ip mode active" (CiA 402 / IEC 61800-7-201).
inline constexpr std::uint16_t kIpModeActive = 1U << 12;
/// Bit 12 in cyclic synchronous position mode: "drive follows the command value" (0 = the
/// target position 0x607A is ignored); bit 13 there: "following error" (CiA 402 /
/// IEC 61800-7-201 csp statusword; as CERN's CiA 402 drivers and Maxon's EPOS4 decode it).
inline constexpr std::uint16_t kCspFollowsTarget = 1U << 12;
inline constexpr std::uint16_t kCspFollowingError = 1U << 13;
}  // namespace statusword

/// Controlword (0x6040) commands and bits.
namespace controlword {
inline constexpr std::uint16_t kDisableVoltage = 0x0000;
inline constexpr std::uint16_t kQuickStop = 0x0002;
inline constexpr std::uint16_t kShutdown = 0x0006;
inline constexpr std::uint16_t kSwitchOn = 0x0007;
inline constexpr std::uint16_t kDisableOperation = 0x0007;
inline constexpr std::uint16_t kEnableOperation = 0x000F;
inline constexpr std::uint16_t kFaultReset = 0x0080;  ///< acts on the rising edge of bit 7
inline constexpr std::uint16_t kHalt = 1U << 8;
/// Bit 4 in interpolated position mode: "enable ip mode"; without it a drive in Operation
/// Enabled accepts 0x60C1 set-points and does not move (CiA 402; ros_canopen motor.h
/// InterpolatedPositionMode, ros_canopen issue #307).
inline constexpr std::uint16_t kEnableIpMode = 1U << 4;
/// Bits 4-6 in velocity mode: ramp-function generator enable, unlock, use reference; a
/// drive with any of them 0 holds the ramp input at zero (CiA 402; ros_canopen motor.h
/// VelocityMode, golems/socanmatic ds402.c send 0x7F to the PRL+).
inline constexpr std::uint16_t kVlRampBits = 0x0070;
}  // namespace controlword

/// Decodes the power state from a statusword (CiA 402 table of state bit patterns).
Cia402State decode_statusword(std::uint16_t sw) noexcept;
/// Statusword bits 0-6 a drive reports in state `s` (voltage-enabled set where power is on).
std::uint16_t encode_statusword(Cia402State s) noexcept;

/// Drive side: the state after receiving controlword `cw` in state `s`, given the previous
/// controlword `previous` (fault reset needs a rising edge of bit 7). Quick stop from
/// Operation Enabled goes to QuickStopActive; the drive leaves it on its own once stopped.
Cia402State apply_controlword(Cia402State s, std::uint16_t cw, std::uint16_t previous) noexcept;

/// Master side: the controlword that moves a drive in state `s` one step toward Operation
/// Enabled. In Fault it alternates 0x0000 and 0x0080 on successive calls (via `previous`) so
/// that every other call produces a rising edge of bit 7.
std::uint16_t controlword_toward_enabled(Cia402State s, std::uint16_t previous) noexcept;

/// Modes of operation (0x6060 / 0x6061): the PRL+'s (0x6502 = 0x43) and csp.
enum class OperationMode : std::int8_t {
  ProfilePosition = 1,
  Velocity = 2,               ///< "vl": target 0x6042 INT16
  InterpolatedPosition = 7,   ///< "ip": target 0x60C1 sub 1 INT32
  /// "csp": target position 0x607A INT32 in the RPDO each SYNC, each reached over the
  /// interpolation period 0x60C2; no mode bits in the controlword (CiA 402 mode 8).
  CyclicSyncPosition = 8,
};

/// Name of a modes-of-operation value (0x6060/0x6061) as CiA 402 lists it ("profile position",
/// "velocity (vl)", "interpolated position"...), "manufacturer specific" below 0, else
/// "reserved" (never null). Real-time safe.
const char* describe_operation_mode(std::int8_t mode) noexcept;

/// The operation-mode-specific controlword bits (4-6) that make a drive in Operation Enabled
/// follow its set-points in mode `m`: 0x10 in ip, 0x70 in vl, none in pp (bit 4 there is
/// "new set-point", a handshake this master does not use) and none in csp (bits 4-6 are
/// reserved there: the drive follows 0x607A in Operation Enabled).
constexpr std::uint16_t mode_controlword_bits(OperationMode m) noexcept {
  switch (m) {
    case OperationMode::ProfilePosition: return 0;
    case OperationMode::Velocity: return controlword::kVlRampBits;
    case OperationMode::InterpolatedPosition: return controlword::kEnableIpMode;
    case OperationMode::CyclicSyncPosition: return 0;
  }
  return 0;
}

/// Supported-drive-modes bit (0x6502) of a mode: bit mode - 1 (CiA 402: bit 0 pp, 1 vl,
/// 6 ip, 7 csp).
constexpr std::uint32_t supported_mode_bit(OperationMode m) noexcept {
  switch (m) {
    case OperationMode::ProfilePosition: return 1U << 0;
    case OperationMode::Velocity: return 1U << 1;
    case OperationMode::InterpolatedPosition: return 1U << 6;
    case OperationMode::CyclicSyncPosition: return 1U << 7;
  }
  return 0;
}

/// True for the modes whose set-point is a position the master integrates from the commanded
/// velocity each exchange (ip and csp).
constexpr bool is_position_mode(OperationMode m) noexcept {
  return m == OperationMode::InterpolatedPosition || m == OperationMode::CyclicSyncPosition;
}

/// Short name of a mode ("pp", "vl", "ip", "csp"; never null).
constexpr const char* mode_name(OperationMode m) noexcept {
  switch (m) {
    case OperationMode::ProfilePosition: return "pp";
    case OperationMode::Velocity: return "vl";
    case OperationMode::InterpolatedPosition: return "ip";
    case OperationMode::CyclicSyncPosition: return "csp";
  }
  return "?";
}

}  // namespace spb::hal::canopen
