#include "spb/hal/canopen/emcy.hpp"

#include "spb/hal/canopen/protocol.hpp"

namespace spb::hal::canopen {

std::optional<EmcyMessage> parse_emcy(const CanFrame& f) noexcept {
  if (!is_classic_data(f) || f.len != 8 || f.id <= kEmcyBase || f.id > kEmcyBase + kMaxNodeId) return std::nullopt;
  EmcyMessage m;
  m.node = static_cast<std::uint8_t>(f.id - kEmcyBase);
  m.error_code = get_u16(&f.data[0]);
  m.error_register = f.data[2];
  for (int i = 0; i < 5; ++i) m.vendor[i] = f.data[static_cast<std::size_t>(3 + i)];
  return m;
}

CanFrame emcy_frame(std::uint8_t node, std::uint16_t error_code, std::uint8_t error_register) noexcept {
  CanFrame f = make_frame(kEmcyBase + node, 8);
  put_u16(&f.data[0], error_code);
  f.data[2] = error_register;
  return f;
}

const char* emcy_category(std::uint16_t error_code) noexcept {
  if (error_code == 0) return "error reset or no error";
  if ((error_code & 0xFF00U) == 0xFF00U) return "device specific";
  if ((error_code & 0xFF00U) == 0xF000U) return "additional functions";
  switch (error_code >> 12) {
    case 0x1: return "generic error";
    case 0x2: return "current";
    case 0x3: return "voltage";
    case 0x4: return "temperature";
    case 0x5: return "device hardware";
    case 0x6: return "device software";
    case 0x7: return "additional modules";
    case 0x8: return (error_code & 0xFF00U) == 0x8100U || (error_code & 0xFF00U) == 0x8200U ? "communication"
                                                                                           : "monitoring";
    case 0x9: return "external error";
    default: return "unknown";
  }
}

const char* error_register_bit_name(int bit) noexcept {
  static constexpr const char* kNames[8] = {"generic error", "current", "voltage", "temperature",
                                            "communication error", "device profile specific", "reserved",
                                            "manufacturer specific"};
  return bit >= 0 && bit < 8 ? kNames[bit] : "";
}

const char* describe_emcy(std::uint16_t error_code) noexcept {
  switch (error_code) {
    case emcy_code::kGeneric: return "generic error";
    case 0x2110: return "short circuit or earth leakage (input)";
    case 0x2310: return "continuous over-current";
    case 0x2320: return "short circuit or earth leakage (motor side)";
    case 0x3110: return "mains over-voltage";
    case 0x3120: return "mains under-voltage";
    case 0x3130: return "phase failure";
    case 0x3210: return "DC link over-voltage";
    case 0x3220: return "DC link under-voltage";
    case 0x4110: return "excess ambient temperature";
    case 0x4210: return "excess device temperature";
    case 0x4310: return "drive temperature too high";
    case 0x5441: return "contact 1 (manufacturer specific)";
    case 0x5530: return "data storage (EEPROM) error";
    case 0x6010: return "software reset (watchdog)";
    case 0x6100: return "internal software error";
    case 0x6320: return "parameter error";
    case 0x7110: return "brake chopper";
    case 0x7120: return "motor error";
    case 0x7121: return "motor blocked";
    case 0x7300: return "sensor error";
    case 0x7303: return "resolver 1 fault";
    case 0x7305: return "incremental sensor 1 fault";
    case 0x7310: return "speed error";
    case 0x7320: return "position error";
    case 0x8110: return "CAN overrun (objects lost)";
    case 0x8120: return "CAN in error passive mode";
    case emcy_code::kHeartbeat: return "life guard or heartbeat error";
    case emcy_code::kBusOffRecovered: return "recovered from bus off";
    case 0x8150: return "CAN-ID collision";
    case emcy_code::kPdoLength: return "PDO not processed due to length error";
    case 0x8220: return "PDO length exceeded";
    case 0x8240: return "unexpected SYNC data length";
    case emcy_code::kRpdoTimeout: return "RPDO timeout";
    case 0x8311: return "excess torque";
    case emcy_code::kVelocityController: return "velocity speed controller";
    case 0x8500: return "position controller";
    case 0x8600: return "positioning controller";
    case emcy_code::kFollowingError: return "following error";
    case emcy_code::kPositionLimit: return "position reference limit";
    case emcy_code::kSyncController: return "sync controller";
    case 0x9000: return "external error";
    case 0xF001: return "deceleration";
    case 0xF002: return "sub-synchronous run";
    case 0xF003: return "stroke operation";
    case 0xF004: return "control";
    default: return emcy_category(error_code);
  }
}

}  // namespace spb::hal::canopen
