#pragma once
// CiA 301 emergency (EMCY) messages: decoding of the frame a node sends on 0x80 + id, and the
// meaning of its error code (CiA 301 table 21 plus the CiA 402 drive-specific codes, as the
// FZI schunk_canopen_driver's EMCY_DS402.ini lists them: 0x5441 "contact 1 = manufacturer
// specific", 0x8700 "sync controller").

#include <cstdint>
#include <optional>

#include "spb/hal/can_bus.hpp"

namespace spb::hal::canopen {

/// A decoded EMCY message. error_code 0x0000 means "error reset or no error".
struct EmcyMessage {
  std::uint8_t node = 0;
  std::uint16_t error_code = 0;
  std::uint8_t error_register = 0;  ///< object 0x1001 bits (bit 0 generic error)
  std::uint8_t vendor[5] = {};      ///< manufacturer-specific field
};

/// Decodes an EMCY frame (COB-ID 0x81..0xFF, 8 bytes); nothing when `f` is not one. Real-time
/// safe.
std::optional<EmcyMessage> parse_emcy(const CanFrame& f) noexcept;
/// EMCY frame from `node` with `error_code` and `error_register`. Real-time safe.
CanFrame emcy_frame(std::uint8_t node, std::uint16_t error_code, std::uint8_t error_register) noexcept;
/// Class of an EMCY error code ("current", "voltage", "temperature", "communication"...), never
/// null. Real-time safe.
const char* emcy_category(std::uint16_t error_code) noexcept;
/// Meaning of a specific EMCY error code where spb knows it (for example 0x8130 "life guard
/// or heartbeat error", 0x8611 "following error"), else its category. Never null. The same
/// codes are a CiA 402 drive's error code object 0x603F (the code of its last EMCY), so this
/// is also the name of a 0x603F value: the common CiA 402 codes (IEC 61800-7-201 annex) are
/// named. Real-time safe.
const char* describe_emcy(std::uint16_t error_code) noexcept;

/// Name of bit `bit` (0..7) of the error register 0x1001 (CiA 301 7.5.2.2: 0 "generic error",
/// 1 "current", 2 "voltage", 3 "temperature", 4 "communication error", 5 "device profile
/// specific", 6 "reserved", 7 "manufacturer specific"); "" for another bit. Real-time safe.
const char* error_register_bit_name(int bit) noexcept;

/// Master-side codes for faults the master itself detects (CiA 301 communication codes).
namespace emcy_code {
inline constexpr std::uint16_t kGeneric = 0x1000;
inline constexpr std::uint16_t kHeartbeat = 0x8130;
inline constexpr std::uint16_t kBusOffRecovered = 0x8140;
inline constexpr std::uint16_t kProtocol = 0x8200;
inline constexpr std::uint16_t kPdoLength = 0x8210;
inline constexpr std::uint16_t kRpdoTimeout = 0x8250;
inline constexpr std::uint16_t kSyncController = 0x8700;  ///< CiA 402 "sync controller", no timeout
inline constexpr std::uint16_t kPositionLimit = 0x8612;
inline constexpr std::uint16_t kFollowingError = 0x8611;     ///< CiA 402 "following error"
inline constexpr std::uint16_t kVelocityController = 0x8400; ///< CiA 402 "velocity speed controller"
}  // namespace emcy_code

}  // namespace spb::hal::canopen
