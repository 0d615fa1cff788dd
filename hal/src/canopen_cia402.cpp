#include "spb/hal/canopen/cia402.hpp"

namespace spb::hal::canopen {

const char* to_string(Cia402State s) noexcept {
  switch (s) {
    case Cia402State::NotReadyToSwitchOn: return "not ready to switch on";
    case Cia402State::SwitchOnDisabled: return "switch on disabled";
    case Cia402State::ReadyToSwitchOn: return "ready to switch on";
    case Cia402State::SwitchedOn: return "switched on";
    case Cia402State::OperationEnabled: return "operation enabled";
    case Cia402State::QuickStopActive: return "quick stop active";
    case Cia402State::FaultReactionActive: return "fault reaction active";
    case Cia402State::Fault: return "fault";
  }
  return "unknown";
}

const char* describe_operation_mode(std::int8_t mode) noexcept {
  if (mode < 0) return "manufacturer specific";
  switch (mode) {
    case 0: return "no mode";
    case 1: return "profile position";
    case 2: return "velocity (vl)";
    case 3: return "profile velocity";
    case 4: return "profile torque";
    case 6: return "homing";
    case 7: return "interpolated position";
    case 8: return "cyclic synchronous position";
    case 9: return "cyclic synchronous velocity";
    case 10: return "cyclic synchronous torque";
    default: return "reserved";
  }
}

Cia402State decode_statusword(std::uint16_t sw) noexcept {
  if ((sw & 0x4FU) == 0x00U) return Cia402State::NotReadyToSwitchOn;
  if ((sw & 0x4FU) == 0x40U) return Cia402State::SwitchOnDisabled;
  if ((sw & 0x4FU) == 0x0FU) return Cia402State::FaultReactionActive;
  if ((sw & 0x4FU) == 0x08U) return Cia402State::Fault;
  switch (sw & 0x6FU) {
    case 0x21U: return Cia402State::ReadyToSwitchOn;
    case 0x23U: return Cia402State::SwitchedOn;
    case 0x27U: return Cia402State::OperationEnabled;
    case 0x07U: return Cia402State::QuickStopActive;
    default: break;
  }
  // Patterns the profile does not define: report the most cautious reading.
  return (sw & statusword::kFault) != 0 ? Cia402State::Fault : Cia402State::NotReadyToSwitchOn;
}

std::uint16_t encode_statusword(Cia402State s) noexcept {
  switch (s) {
    case Cia402State::NotReadyToSwitchOn: return 0x0000;
    case Cia402State::SwitchOnDisabled: return 0x0040;
    case Cia402State::ReadyToSwitchOn: return 0x0021;
    case Cia402State::SwitchedOn: return 0x0033;
    case Cia402State::OperationEnabled: return 0x0037;
    case Cia402State::QuickStopActive: return 0x0017;
    case Cia402State::FaultReactionActive: return 0x001F;
    case Cia402State::Fault: return 0x0008;
  }
  return 0x0008;
}

namespace {

constexpr bool is_shutdown(std::uint16_t cw) noexcept { return (cw & 0x87U) == 0x06U; }
constexpr bool is_switch_on(std::uint16_t cw) noexcept { return (cw & 0x8FU) == 0x07U; }
constexpr bool is_enable_operation(std::uint16_t cw) noexcept { return (cw & 0x8FU) == 0x0FU; }
constexpr bool is_disable_voltage(std::uint16_t cw) noexcept { return (cw & 0x82U) == 0x00U; }
constexpr bool is_quick_stop(std::uint16_t cw) noexcept { return (cw & 0x86U) == 0x02U; }

}  // namespace

Cia402State apply_controlword(Cia402State s, std::uint16_t cw, std::uint16_t previous) noexcept {
  switch (s) {
    case Cia402State::NotReadyToSwitchOn:
    case Cia402State::FaultReactionActive:
      return s;
    case Cia402State::Fault: {
      const bool rising = (cw & controlword::kFaultReset) != 0 && (previous & controlword::kFaultReset) == 0;
      return rising ? Cia402State::SwitchOnDisabled : Cia402State::Fault;
    }
    case Cia402State::SwitchOnDisabled:
      return is_shutdown(cw) ? Cia402State::ReadyToSwitchOn : s;
    case Cia402State::ReadyToSwitchOn:
      if (is_disable_voltage(cw) || is_quick_stop(cw)) return Cia402State::SwitchOnDisabled;
      if (is_switch_on(cw)) return Cia402State::SwitchedOn;
      if (is_enable_operation(cw)) return Cia402State::OperationEnabled;
      return s;
    case Cia402State::SwitchedOn:
      if (is_disable_voltage(cw) || is_quick_stop(cw)) return Cia402State::SwitchOnDisabled;
      if (is_shutdown(cw)) return Cia402State::ReadyToSwitchOn;
      if (is_enable_operation(cw)) return Cia402State::OperationEnabled;
      return s;
    case Cia402State::OperationEnabled:
      if (is_disable_voltage(cw)) return Cia402State::SwitchOnDisabled;
      if (is_quick_stop(cw)) return Cia402State::QuickStopActive;
      if (is_shutdown(cw)) return Cia402State::ReadyToSwitchOn;
      if (is_switch_on(cw)) return Cia402State::SwitchedOn;
      return s;
    case Cia402State::QuickStopActive:
      if (is_disable_voltage(cw)) return Cia402State::SwitchOnDisabled;
      if (is_enable_operation(cw)) return Cia402State::OperationEnabled;
      return s;
  }
  return s;
}

std::uint16_t controlword_toward_enabled(Cia402State s, std::uint16_t previous) noexcept {
  switch (s) {
    case Cia402State::Fault:
    case Cia402State::FaultReactionActive:
      return (previous & controlword::kFaultReset) != 0 ? controlword::kDisableVoltage : controlword::kFaultReset;
    case Cia402State::NotReadyToSwitchOn:
    case Cia402State::QuickStopActive:
      return controlword::kDisableVoltage;
    case Cia402State::SwitchOnDisabled:
      return controlword::kShutdown;
    case Cia402State::ReadyToSwitchOn:
      return controlword::kSwitchOn;
    case Cia402State::SwitchedOn:
    case Cia402State::OperationEnabled:
      return controlword::kEnableOperation;
  }
  return controlword::kDisableVoltage;
}

}  // namespace spb::hal::canopen
