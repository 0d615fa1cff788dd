#pragma once
// The Schunk PRL+ profile's object table: every object dictionary entry spb's master reads or
// writes on a PRL+ drive (CiA 301 communication objects, the Schunk vendor objects, the CiA 402
// drive objects), with its name, data type and access, in index:sub order. For tools that show
// a node's objects by name (`spb canopen dump`), and for typing values read from a drive.

#include <cstdint>
#include <span>

#include "spb/hal/canopen/data_type.hpp"

namespace spb::hal::canopen {

/// One object dictionary entry of the PRL+ profile.
struct ObjectInfo {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  DataType type = DataType::Unsigned8;
  bool writable = false;  ///< rw (true) or ro (false) on the drive
  const char* name = "";  ///< lower-case name as CiA 301/402 or Schunk's DCF words it
};

/// Every entry of the table, sorted by index then sub-index. Real-time safe.
std::span<const ObjectInfo> prl_objects() noexcept;

/// The entry for `index`:`sub`, or null when the table has none. Real-time safe.
const ObjectInfo* find_prl_object(std::uint16_t index, std::uint8_t sub) noexcept;

}  // namespace spb::hal::canopen
