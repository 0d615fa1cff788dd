#pragma once
// The pure parts of `spb canopen`: node ids, object addresses (INDEX:SUB), value types and
// their text form both ways, and the one-line decoders of device type, error register and
// statusword. No I/O; unit-tested in tests/apps.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "spb/hal/canopen/data_type.hpp"

namespace spb::app {

/// The value types of `spb canopen read/write`: the CiA 301 integer types, a visible string,
/// and raw bytes (hex).
enum class ValueType : std::uint8_t { U8, U16, U32, I8, I16, I32, Str, Hex };

/// Short name ("u8", "i32", "str", "hex"), never null.
const char* to_string(ValueType t) noexcept;
/// Parses a short name; false when `text` is none of them.
bool parse_value_type(std::string_view text, ValueType& out);
/// The value type that shows a data type of the object table.
ValueType value_type_of(hal::canopen::DataType t) noexcept;
/// Bytes of a value of type `t`, 0 for str and hex (any length).
std::size_t value_size(ValueType t) noexcept;

/// A node id in decimal, 1..127.
bool parse_node(std::string_view text, std::uint8_t& node);
/// "INDEX[:SUB]" in hexadecimal, each with an optional 0x: "6041", "0x6041:0", "1018:04".
/// INDEX 0x0001..0xFFFF, SUB 0x00..0xFF (0 when absent).
bool parse_object_address(std::string_view text, std::uint16_t& index, std::uint8_t& sub);
/// "0x6041:00".
std::string format_address(std::uint16_t index, std::uint8_t sub);

/// The bytes to download for `text` as a value of type `t`: integers in decimal ([+-]digits)
/// or hexadecimal (0x...; for signed types the two's-complement bit pattern) within the
/// type's range, little-endian; str the text's bytes (1 to `max_bytes`); hex an even number
/// of hex digits (1 to `max_bytes` bytes). False with `why` naming what is wrong.
bool encode_value(ValueType t, std::string_view text, std::size_t max_bytes, std::vector<std::uint8_t>& bytes,
                  std::string& why);
/// The text form of `len` uploaded bytes as type `t`: "1600 (0x0640)" for unsigned, "-5
/// (0xfffffffb)" for signed, the string between quotes (escaped) for str, "40 06" for hex.
/// False with `why` when the length does not fit the type.
bool format_value(ValueType t, const std::uint8_t* data, std::size_t len, std::string& out, std::string& why);

/// "CiA 402 drive (servo drive)" and the like for a device type 0x1000 value.
std::string describe_device_type(std::uint32_t device_type);
/// The set bits of an error register 0x1001 by name ("generic error, temperature"), "none".
std::string describe_error_register(std::uint8_t reg);
/// The CiA 402 state and the set flag bits of a statusword 0x6041 ("fault; voltage enabled,
/// remote"); the state from hal::canopen::decode_statusword.
std::string describe_statusword(std::uint16_t sw);

}  // namespace spb::app
