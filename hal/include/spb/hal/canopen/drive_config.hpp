#pragma once
// Drive configuration from a device configuration file: the objects a CiA 402 joint is given
// at start-up and its PDO mappings, read from a subset of the CiA 306 DCF format (the INI file
// lely's dcfgen and CANopen tools write) instead of C++ constants. Parsed once, at start-up,
// from a caller's text buffer into a fixed-capacity struct: no heap, no exceptions, no I/O.
//
// The subset (docs: config/prl_plus.dcf is the shipped example):
//   ; or # start a comment line; blank lines are ignored; keys and section names are matched
//   without regard to case, as CiA 306 asks.
//   [FileInfo], [DeviceInfo], [Comments], [DummyUsage], [MandatoryObjects],
//   [OptionalObjects], [ManufacturerObjects], [DeviceComissioning]: skipped.
//   [IIII] or [IIIIsubS] (hex index, hex sub-index): one object, with the keys
//     ParameterValue=V  (required: decimal, -decimal or 0x hex)
//     DataType=0xTTTT   (optional for known objects, where it must match; required for
//                        manufacturer objects 0x2000-0x5FFF: 0x0002 INTEGER8 ... 0x0007 UNSIGNED32)
//     ObjectType=0x7 (VAR) or, with SubNumber=, 0x8/0x9: the header of an ARRAY or RECORD
//     such as [1600], which takes no ParameterValue (its sub-indices are the sections).
//     ParameterName, AccessType, DefaultValue, PDOMapping, LowLimit, HighLimit, ObjFlags:
//     accepted and ignored.
// The objects:
//   6060       modes of operation: 2 (vl), 7 (ip) or 8 (csp); required.
//   60C2sub1   interpolation period value (ms, 1..255); 60C2sub2 its index, which must be -3.
//   200E       Schunk sync timeout factor (UNSIGNED8, >= 1).
//   604Csub1/2 vl dimension factor numerator / denominator (> 0).
//   6065       following error window (UNSIGNED32, csp).
//   607Dsub1/2 software position limits (INTEGER32): written as extra objects.
//   1600, 1A00, 1A02 sub0..8: RPDO1, TPDO1 and TPDO3 mappings (sub0 the count, subN the
//              entries 0xIIIISSLL); a map must list every entry up to its count, hold at most
//              64 bits, and be one the master can fill or read (JointConfig, pdo_layout()).
//   2000-5FFF  manufacturer objects with a DataType: extra objects written and read back.
// Objects the master writes itself (0x1016, 0x1017, PDO communication parameters, 0x6040,
// 0x60C0) and any other index are refused. Each error names its line.

#include <array>
#include <cstdint>
#include <string_view>

#include "spb/hal/canopen/canopen_joint.hpp"

namespace spb::hal::canopen {

/// What a configuration file sets. Fields not given keep JointConfig's values.
struct DriveConfigFile {
  OperationMode mode = OperationMode::InterpolatedPosition;
  std::uint8_t interpolation_period_ms = 0;  ///< 0x60C2:1 in ms; 0 = not given
  std::uint8_t sync_timeout_factor = 0;      ///< 0x200E; 0 = not given
  std::int32_t vl_factor_numerator = 0;      ///< 0x604C:1; 0 = not given
  std::int32_t vl_factor_denominator = 0;    ///< 0x604C:2; 0 = not given
  std::uint32_t following_error_window_mdeg = 0;  ///< 0x6065; 0 = not given
  PdoMap rpdo1{};  ///< count 0 = not given (the built-in mapping for the mode)
  PdoMap tpdo1{};
  PdoMap tpdo3{};
  std::array<SdoWrite, JointConfig::kMaxExtraWrites> extra_writes{};
  std::uint8_t extra_write_count = 0;
};

/// Where and why a configuration file was refused: `line` from 1 (0 = the file as a whole).
struct DriveConfigError {
  std::uint32_t line = 0;
  std::array<char, 128> message{};  ///< NUL-terminated, lower case, no file name
};

/// Parses `text` (the whole file). Errors: InvalidArgument with `error` filled in (unknown
/// object or section, bad type or value, duplicate, missing required entry, a PDO map over 64
/// bits or one the master cannot use, CapacityExceeded for more than kMaxExtraWrites extra
/// objects); `out` is then unspecified.
Status parse_drive_config(std::string_view text, DriveConfigFile& out, DriveConfigError& error) noexcept;

/// Sets in `config` what `file` gives (mode, 0x60C2, 0x200E, 0x604C, 0x6065, maps, extras).
void apply_drive_config(const DriveConfigFile& file, JointConfig& config) noexcept;

}  // namespace spb::hal::canopen
