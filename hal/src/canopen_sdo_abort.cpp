#include "spb/hal/canopen/sdo_abort.hpp"

namespace spb::hal::canopen {

const char* describe_sdo_abort(std::uint32_t code) noexcept {
  switch (code) {
    case sdo_abort::kToggleBit: return "toggle bit not alternated";
    case sdo_abort::kTimeout: return "SDO protocol timed out";
    case sdo_abort::kInvalidCommand: return "client/server command specifier not valid or unknown";
    case 0x0504'0002U: return "invalid block size";
    case 0x0504'0003U: return "invalid sequence number";
    case 0x0504'0004U: return "CRC error";
    case sdo_abort::kOutOfMemory: return "out of memory";
    case sdo_abort::kUnsupportedAccess: return "unsupported access to an object";
    case sdo_abort::kWriteOnly: return "attempt to read a write only object";
    case sdo_abort::kReadOnly: return "attempt to write a read only object";
    case sdo_abort::kNoObject: return "object does not exist in the object dictionary";
    case sdo_abort::kNotMappable: return "object cannot be mapped to the PDO";
    case sdo_abort::kPdoTooLong: return "number and length of mapped objects exceed PDO length";
    case sdo_abort::kParameterIncompatible: return "general parameter incompatibility";
    case 0x0604'0047U: return "general internal incompatibility in the device";
    case 0x0606'0000U: return "access failed due to a hardware error";
    case sdo_abort::kLengthMismatch: return "data type does not match, length of service parameter does not match";
    case 0x0607'0012U: return "data type does not match, length of service parameter too high";
    case 0x0607'0013U: return "data type does not match, length of service parameter too low";
    case sdo_abort::kNoSubindex: return "sub-index does not exist";
    case sdo_abort::kValueRange: return "invalid value for parameter";
    case 0x0609'0031U: return "value of parameter written too high";
    case 0x0609'0032U: return "value of parameter written too low";
    case 0x0609'0036U: return "maximum value is less than minimum value";
    case 0x060A'0023U: return "resource not available: SDO connection";
    case sdo_abort::kGeneral: return "general error";
    case 0x0800'0020U: return "data cannot be transferred or stored to the application";
    case 0x0800'0021U: return "data cannot be transferred or stored to the application because of local control";
    case sdo_abort::kDeviceState: return "data cannot be transferred because of the present device state";
    case 0x0800'0023U: return "object dictionary dynamic generation fails or no object dictionary is present";
    case 0x0800'0024U: return "no data available";
    default: return "unknown abort code";
  }
}

}  // namespace spb::hal::canopen
