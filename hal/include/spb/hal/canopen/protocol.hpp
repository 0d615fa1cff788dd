#pragma once
// CiA 301 identifiers, object indices used with the Schunk PRL+ drives, and little-endian byte
// helpers shared by the CANopen master and the virtual arm. All functions are real-time safe.

#include <cstdint>

#include "spb/hal/can_bus.hpp"

namespace spb::hal::canopen {

/// Lowest and highest valid CANopen node id.
inline constexpr std::uint8_t kMinNodeId = 1;
inline constexpr std::uint8_t kMaxNodeId = 127;

/// Function codes of the predefined connection set (COB-ID = base + node id).
inline constexpr std::uint32_t kNmtCobId = 0x000;
inline constexpr std::uint32_t kSyncCobId = 0x080;
inline constexpr std::uint32_t kEmcyBase = 0x080;
inline constexpr std::uint32_t kTpdo1Base = 0x180;
inline constexpr std::uint32_t kRpdo1Base = 0x200;
inline constexpr std::uint32_t kTpdo3Base = 0x380;
inline constexpr std::uint32_t kSdoTxBase = 0x580;  ///< server to client (responses)
inline constexpr std::uint32_t kSdoRxBase = 0x600;  ///< client to server (requests)
inline constexpr std::uint32_t kHeartbeatBase = 0x700;

/// Bit 31 of a PDO COB-ID entry: PDO not valid (disabled).
inline constexpr std::uint32_t kPdoInvalid = 0x8000'0000U;
/// Bit 30 of a PDO COB-ID entry: no RTR allowed on this PDO (CiA 301 7.5.2.35). Drives set it
/// as they like, so a read-back ignores it.
inline constexpr std::uint32_t kPdoNoRtr = 0x4000'0000U;

/// A PDO mapping entry (CiA 301 0x1600.. / 0x1A00.. sub 1..): object index, sub-index and
/// length in bits packed as index << 16 | sub << 8 | bits.
constexpr std::uint32_t pdo_mapping_entry(std::uint16_t index, std::uint8_t sub,
                                          std::uint8_t bits) noexcept {
  return (static_cast<std::uint32_t>(index) << 16) | (static_cast<std::uint32_t>(sub) << 8) | bits;
}

/// Object dictionary indices used by the master and the virtual arm.
namespace object {
inline constexpr std::uint16_t kDeviceType = 0x1000;
inline constexpr std::uint16_t kErrorRegister = 0x1001;  ///< UNSIGNED8, bit 0 generic error
inline constexpr std::uint16_t kDeviceName = 0x1008;
inline constexpr std::uint16_t kIdentity = 0x1018;  ///< sub 1 vendor, 2 product, 3 revision, 4 serial
inline constexpr std::uint16_t kConsumerHeartbeat = 0x1016;
inline constexpr std::uint16_t kProducerHeartbeat = 0x1017;
inline constexpr std::uint16_t kRpdo1Communication = 0x1400;
inline constexpr std::uint16_t kRpdo1Mapping = 0x1600;
inline constexpr std::uint16_t kTpdo1Communication = 0x1800;
inline constexpr std::uint16_t kTpdo3Communication = 0x1802;
inline constexpr std::uint16_t kTpdo1Mapping = 0x1A00;
inline constexpr std::uint16_t kTpdo3Mapping = 0x1A02;
/// Schunk vendor object "sync_timeout_factor" (UNSIGNED8, default 6 in Schunk's PRL+ DCF as
/// ipa320/schunk_robots ships it): the interpolator cycles a drive may go without new set-point
/// data before it quick-stops (FZI schunk_canopen_driver, SchunkPowerBallNode.cpp). See README.
inline constexpr std::uint16_t kSyncTimeoutFactor = 0x200E;
/// Schunk vendor object "extended_status" (UNSIGNED8, read-only): bit 0 commutation search
/// completed, bit 1 pseudo-absolute position verified (FZI SchunkPowerBallNode.cpp).
inline constexpr std::uint16_t kExtendedStatus = 0x2050;
/// CiA 402 error code (UNSIGNED16, read-only): the code of the drive's last error, the low 16
/// bits of 0x1003:1 (the EMCY code); 0 when no error is pending.
inline constexpr std::uint16_t kErrorCode = 0x603F;
inline constexpr std::uint16_t kControlword = 0x6040;
inline constexpr std::uint16_t kStatusword = 0x6041;
inline constexpr std::uint16_t kVlTargetVelocity = 0x6042;
inline constexpr std::uint16_t kVlDimensionFactor = 0x604C;
inline constexpr std::uint16_t kModesOfOperation = 0x6060;
inline constexpr std::uint16_t kModesOfOperationDisplay = 0x6061;
inline constexpr std::uint16_t kPositionActual = 0x6064;
inline constexpr std::uint16_t kVelocityActual = 0x606C;
/// Target position (INTEGER32): the csp set-point, mapped into the RPDO.
inline constexpr std::uint16_t kTargetPosition = 0x607A;
/// Following error window (UNSIGNED32, position units): beyond it statusword bit 13.
inline constexpr std::uint16_t kFollowingErrorWindow = 0x6065;
inline constexpr std::uint16_t kSoftwarePositionLimit = 0x607D;
inline constexpr std::uint16_t kIpSubModeSelect = 0x60C0;  ///< INTEGER16, 0 = linear interpolation
inline constexpr std::uint16_t kIpDataRecord = 0x60C1;
/// Interpolation time period: sub 1 value (UNSIGNED8), sub 2 index (INTEGER8, power of ten of
/// seconds); the PRL+ DCF default is 8 x 10^-3 s.
inline constexpr std::uint16_t kIpTimePeriod = 0x60C2;
inline constexpr std::uint16_t kSupportedDriveModes = 0x6502;
}  // namespace object

/// Device type (0x1000) low 16 bits of a CiA 402 drive.
inline constexpr std::uint32_t kCia402DeviceProfile = 402;

/// True when `node` is a valid CANopen node id (1..127).
constexpr bool valid_node_id(std::uint8_t node) noexcept {
  return node >= kMinNodeId && node <= kMaxNodeId;
}

/// Reads a little-endian unsigned 16-bit value at `p`.
constexpr std::uint16_t get_u16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}

/// Reads a little-endian unsigned 32-bit value at `p`.
constexpr std::uint32_t get_u32(const std::uint8_t* p) noexcept {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

/// Writes `v` little-endian at `p`.
constexpr void put_u16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v & 0xFFU);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}

/// Writes `v` little-endian at `p`.
constexpr void put_u32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFU);
}

/// A classic 11-bit data frame with identifier `id` and `len` zeroed payload bytes.
constexpr CanFrame make_frame(std::uint32_t id, std::uint8_t len) noexcept {
  CanFrame f;
  f.id = id;
  f.len = len;
  return f;
}

/// True when `f` is a classic 11-bit data frame (the only kind CANopen CiA 301 uses).
constexpr bool is_classic_data(const CanFrame& f) noexcept {
  return f.flags == 0 && f.id <= 0x7FFU && f.len <= 8;
}

}  // namespace spb::hal::canopen
