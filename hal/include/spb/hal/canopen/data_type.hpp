#pragma once
// CiA 301 basic data types of the objects spb reads and writes (CiA 301 7.1: UNSIGNEDn,
// INTEGERn little-endian, VISIBLE_STRING of any length).

#include <cstddef>
#include <cstdint>

namespace spb::hal::canopen {

/// Data type of an object dictionary entry.
enum class DataType : std::uint8_t {
  Unsigned8,
  Unsigned16,
  Unsigned32,
  Integer8,
  Integer16,
  Integer32,
  VisibleString,
};

/// Bytes of a value of type `t`; 0 for VisibleString (any length). Real-time safe.
constexpr std::size_t data_type_size(DataType t) noexcept {
  switch (t) {
    case DataType::Unsigned8: case DataType::Integer8: return 1;
    case DataType::Unsigned16: case DataType::Integer16: return 2;
    case DataType::Unsigned32: case DataType::Integer32: return 4;
    case DataType::VisibleString: return 0;
  }
  return 0;
}

/// True for the signed types INTEGER8/16/32. Real-time safe.
constexpr bool data_type_signed(DataType t) noexcept {
  return t == DataType::Integer8 || t == DataType::Integer16 || t == DataType::Integer32;
}

/// CiA 301 name of a data type ("UNSIGNED16", "VISIBLE_STRING"...), never null.
constexpr const char* to_string(DataType t) noexcept {
  switch (t) {
    case DataType::Unsigned8: return "UNSIGNED8";
    case DataType::Unsigned16: return "UNSIGNED16";
    case DataType::Unsigned32: return "UNSIGNED32";
    case DataType::Integer8: return "INTEGER8";
    case DataType::Integer16: return "INTEGER16";
    case DataType::Integer32: return "INTEGER32";
    case DataType::VisibleString: return "VISIBLE_STRING";
  }
  return "unknown";
}

}  // namespace spb::hal::canopen
