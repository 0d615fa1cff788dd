#include "spb/canopen_values.hpp"

#include <cstdio>

#include "spb/hal/canopen/cia402.hpp"
#include "spb/hal/canopen/emcy.hpp"
#include "spb/hal/canopen/protocol.hpp"
#include "spb/printable.hpp"
#include "spb/strict_number.hpp"

namespace spb::app {

namespace {

namespace co = hal::canopen;

struct TypeName {
  ValueType type;
  const char* name;
  std::size_t size;
};

constexpr TypeName kTypes[] = {
    {ValueType::U8, "u8", 1},   {ValueType::U16, "u16", 2}, {ValueType::U32, "u32", 4},
    {ValueType::I8, "i8", 1},   {ValueType::I16, "i16", 2}, {ValueType::I32, "i32", 4},
    {ValueType::Str, "str", 0}, {ValueType::Hex, "hex", 0},
};

bool is_signed(ValueType t) { return t == ValueType::I8 || t == ValueType::I16 || t == ValueType::I32; }

// Strips one leading "0x" or "0X"; true when it was there.
bool strip_hex_prefix(std::string_view& text) {
  if (text.size() >= 2 && text[0] == '0' && (text[1] == 'x' || text[1] == 'X')) {
    text.remove_prefix(2);
    return true;
  }
  return false;
}

std::string hex_digits(std::uint64_t value, std::size_t bytes) {
  char buffer[24];
  std::snprintf(buffer, sizeof buffer, "0x%0*llx", static_cast<int>(bytes * 2), static_cast<unsigned long long>(value));
  return buffer;
}

}  // namespace

const char* to_string(ValueType t) noexcept {
  for (const TypeName& n : kTypes) {
    if (n.type == t) return n.name;
  }
  return "?";
}

bool parse_value_type(std::string_view text, ValueType& out) {
  for (const TypeName& n : kTypes) {
    if (text == n.name) {
      out = n.type;
      return true;
    }
  }
  return false;
}

ValueType value_type_of(co::DataType t) noexcept {
  switch (t) {
    case co::DataType::Unsigned8: return ValueType::U8;
    case co::DataType::Unsigned16: return ValueType::U16;
    case co::DataType::Unsigned32: return ValueType::U32;
    case co::DataType::Integer8: return ValueType::I8;
    case co::DataType::Integer16: return ValueType::I16;
    case co::DataType::Integer32: return ValueType::I32;
    case co::DataType::VisibleString: return ValueType::Str;
  }
  return ValueType::Hex;
}

std::size_t value_size(ValueType t) noexcept {
  for (const TypeName& n : kTypes) {
    if (n.type == t) return n.size;
  }
  return 0;
}

bool parse_node(std::string_view text, std::uint8_t& node) {
  std::int64_t n = 0;
  if (!parse_integer(text, co::kMinNodeId, co::kMaxNodeId, n) || text.front() == '+') return false;
  node = static_cast<std::uint8_t>(n);
  return true;
}

bool parse_object_address(std::string_view text, std::uint16_t& index, std::uint8_t& sub) {
  const std::size_t colon = text.find(':');
  std::string_view index_text = text.substr(0, colon);
  std::string_view sub_text = colon == std::string_view::npos ? std::string_view{"0"} : text.substr(colon + 1);
  strip_hex_prefix(index_text);
  strip_hex_prefix(sub_text);
  std::uint64_t i = 0;
  std::uint64_t s = 0;
  if (index_text.size() > 4 || sub_text.size() > 2) return false;
  if (!parse_hex(index_text, 0xFFFF, i) || i == 0 || !parse_hex(sub_text, 0xFF, s)) return false;
  index = static_cast<std::uint16_t>(i);
  sub = static_cast<std::uint8_t>(s);
  return true;
}

std::string format_address(std::uint16_t index, std::uint8_t sub) {
  char buffer[16];
  std::snprintf(buffer, sizeof buffer, "0x%04X:%02X", static_cast<unsigned>(index), static_cast<unsigned>(sub));
  return buffer;
}

bool encode_value(ValueType t, std::string_view text, std::size_t max_bytes, std::vector<std::uint8_t>& bytes,
                  std::string& why) {
  bytes.clear();
  if (t == ValueType::Str) {
    if (text.empty() || text.size() > max_bytes) {
      why = "expected a string of 1 to " + std::to_string(max_bytes) + " bytes";
      return false;
    }
    bytes.assign(text.begin(), text.end());
    return true;
  }
  if (t == ValueType::Hex) {
    std::string_view digits = text;
    strip_hex_prefix(digits);
    if (digits.empty() || digits.size() % 2 != 0 || digits.size() / 2 > max_bytes) {
      why = "expected an even number of hex digits for 1 to " + std::to_string(max_bytes) + " bytes";
      return false;
    }
    for (std::size_t i = 0; i < digits.size(); i += 2) {
      std::uint64_t b = 0;
      if (!parse_hex(digits.substr(i, 2), 0xFF, b)) {
        why = "expected hex digits only";
        return false;
      }
      bytes.push_back(static_cast<std::uint8_t>(b));
    }
    return true;
  }
  const std::size_t size = value_size(t);
  const int bits = static_cast<int>(size * 8);
  const std::uint64_t mask = (std::uint64_t{1} << bits) - 1U;
  std::uint64_t raw = 0;
  std::string_view hex = text;
  if (strip_hex_prefix(hex)) {
    if (hex.size() > size * 2 || !parse_hex(hex, mask, raw)) {
      why = "expected 0x and 1 to " + std::to_string(size * 2) + " hex digits";
      return false;
    }
  } else if (is_signed(t)) {
    const std::int64_t min = -(std::int64_t{1} << (bits - 1));
    const std::int64_t max = (std::int64_t{1} << (bits - 1)) - 1;
    std::int64_t v = 0;
    if (!parse_integer(text, min, max, v)) {
      why = "expected an integer from " + std::to_string(min) + " to " + std::to_string(max);
      return false;
    }
    raw = static_cast<std::uint64_t>(v) & mask;
  } else {
    std::uint64_t v = 0;
    if (!parse_unsigned(text, v) || v > mask) {
      why = "expected an integer from 0 to " + std::to_string(mask);
      return false;
    }
    raw = v;
  }
  for (std::size_t i = 0; i < size; ++i) bytes.push_back(static_cast<std::uint8_t>((raw >> (8 * i)) & 0xFFU));
  return true;
}

bool format_value(ValueType t, const std::uint8_t* data, std::size_t len, std::string& out, std::string& why) {
  if (t == ValueType::Str) {
    out = in_quotes(std::string_view(reinterpret_cast<const char*>(data), len), 256);
    return true;
  }
  if (t == ValueType::Hex) {
    out.clear();
    char b[4];
    for (std::size_t i = 0; i < len; ++i) {
      std::snprintf(b, sizeof b, "%s%02x", i == 0 ? "" : " ", static_cast<unsigned>(data[i]));
      out += b;
    }
    if (len == 0) out = "(no bytes)";
    return true;
  }
  const std::size_t size = value_size(t);
  if (len != size) {
    why = std::string(to_string(t)) + " needs " + std::to_string(size) + " bytes, the node sent " + std::to_string(len);
    return false;
  }
  std::uint64_t raw = 0;
  for (std::size_t i = 0; i < size; ++i) raw |= static_cast<std::uint64_t>(data[i]) << (8 * i);
  if (is_signed(t)) {
    const int bits = static_cast<int>(size * 8);
    const std::uint64_t sign = std::uint64_t{1} << (bits - 1);
    const std::int64_t v = static_cast<std::int64_t>(raw ^ sign) - static_cast<std::int64_t>(sign);
    out = std::to_string(v) + " (" + hex_digits(raw, size) + ")";
  } else {
    out = std::to_string(raw) + " (" + hex_digits(raw, size) + ")";
  }
  return true;
}

std::string describe_device_type(std::uint32_t device_type) {
  const std::uint32_t profile = device_type & 0xFFFFU;
  const std::uint32_t info = device_type >> 16;
  if (profile == co::kCia402DeviceProfile) {
    const char* kind = "drive";
    switch (info & 0xFFU) {
      case 0x01: kind = "frequency converter"; break;
      case 0x02: kind = "servo drive"; break;
      case 0x03: kind = "stepper motor"; break;
      default: break;
    }
    return std::string("CiA 402 drive (") + kind + ")";
  }
  if (profile == 0) return "no standard device profile";
  return "CiA " + std::to_string(profile) + " device";
}

std::string describe_error_register(std::uint8_t reg) {
  std::string out;
  for (int bit = 0; bit < 8; ++bit) {
    if ((reg & (1U << bit)) == 0) continue;
    if (!out.empty()) out += ", ";
    out += co::error_register_bit_name(bit);
  }
  return out.empty() ? "none" : out;
}

std::string describe_statusword(std::uint16_t sw) {
  namespace s = co::statusword;
  std::string out = co::to_string(co::decode_statusword(sw));
  const struct {
    std::uint16_t bit;
    const char* name;
  } kFlags[] = {{s::kVoltageEnabled, "voltage enabled"}, {s::kWarning, "warning"},
                {s::kRemote, "remote"},                 {s::kTargetReached, "target reached"},
                {s::kInternalLimit, "internal limit active"}, {s::kIpModeActive, "bit 12 (ip mode active)"}};
  std::string flags;
  for (const auto& f : kFlags) {
    if ((sw & f.bit) == 0) continue;
    flags += (flags.empty() ? "" : ", ");
    flags += f.name;
  }
  return flags.empty() ? out : out + "; " + flags;
}

}  // namespace spb::app
