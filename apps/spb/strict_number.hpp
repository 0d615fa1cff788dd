#pragma once
// The one number parser of the spb program's options and input files: a whole cell or argument
// in plain decimal notation, nothing before or after it (no blanks, no hex, no "0x", no
// trailing unit), in the C locale whatever the environment says.

#include <cstdint>
#include <string_view>

namespace spb::app {

/// Outcome of parse_decimal().
enum class NumberStatus {
  Ok,          ///< a finite value (subnormal numbers and underflow to zero included)
  NotANumber,  ///< not in the form [+-]digits[.digits][(e|E)[+-]digits]
  NotFinite,   ///< inf, infinity or nan (any case, with an optional sign)
  TooLarge,    ///< beyond the largest double (e.g. 1e999)
};

/// Parses `text` as a decimal number into `out` (only meaningful when Ok).
NumberStatus parse_decimal(std::string_view text, double& out);

/// True when `text` is a finite decimal number within [min, max], stored in `out`.
bool parse_decimal_in(std::string_view text, double min, double max, double& out);

/// True when `text` is a decimal integer ([+-]digits) within [min, max], stored in `out`.
bool parse_integer(std::string_view text, std::int64_t min, std::int64_t max, std::int64_t& out);

/// True when `text` is an unsigned decimal integer (digits only) of at most 64 bits.
bool parse_unsigned(std::string_view text, std::uint64_t& out);

/// True when `text` is hexadecimal digits only (no "0x") for a value within [0, max].
bool parse_hex(std::string_view text, std::uint64_t max, std::uint64_t& out);

}  // namespace spb::app
