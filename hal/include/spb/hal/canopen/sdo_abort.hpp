#pragma once
// CiA 301 SDO abort codes (CiA 301 v4.2 table 22, "SDO abort codes"): the constants spb sends
// or interprets, and the meaning of every code the standard lists, for error messages.

#include <cstdint>

namespace spb::hal::canopen {

/// SDO abort codes (CiA 301 table 22) that spb sends or interprets.
namespace sdo_abort {
inline constexpr std::uint32_t kToggleBit = 0x0503'0000U;
inline constexpr std::uint32_t kTimeout = 0x0504'0000U;
inline constexpr std::uint32_t kInvalidCommand = 0x0504'0001U;
inline constexpr std::uint32_t kOutOfMemory = 0x0504'0005U;
inline constexpr std::uint32_t kUnsupportedAccess = 0x0601'0000U;
inline constexpr std::uint32_t kWriteOnly = 0x0601'0001U;
inline constexpr std::uint32_t kReadOnly = 0x0601'0002U;
inline constexpr std::uint32_t kNoObject = 0x0602'0000U;
inline constexpr std::uint32_t kNotMappable = 0x0604'0041U;
inline constexpr std::uint32_t kPdoTooLong = 0x0604'0042U;
/// General parameter incompatibility: also what a client sends when a response names another
/// object than the request (CANopenNode CO_SDOclient.c does the same).
inline constexpr std::uint32_t kParameterIncompatible = 0x0604'0043U;
inline constexpr std::uint32_t kLengthMismatch = 0x0607'0010U;
inline constexpr std::uint32_t kNoSubindex = 0x0609'0011U;
inline constexpr std::uint32_t kValueRange = 0x0609'0030U;
inline constexpr std::uint32_t kGeneral = 0x0800'0000U;
inline constexpr std::uint32_t kDeviceState = 0x0800'0022U;
}  // namespace sdo_abort

/// Meaning of an SDO abort code as CiA 301 table 22 words it, in lower case (never null;
/// "unknown abort code" for a code the standard does not list). Real-time safe.
const char* describe_sdo_abort(std::uint32_t code) noexcept;

}  // namespace spb::hal::canopen
