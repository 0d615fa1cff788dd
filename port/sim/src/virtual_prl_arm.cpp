#include "spb/port/sim/virtual_prl_arm.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "spb/hal/canopen/emcy.hpp"
#include "spb/hal/canopen/protocol.hpp"
#include "spb/hal/canopen/sdo_client.hpp"

namespace spb::port::sim {

namespace co = hal::canopen;
using co::Cia402State;
using co::NmtState;
using hal::CanFrame;
using hal::Nanoseconds;

namespace {

constexpr char kDeviceName[] = "Schunk PRL+ virtual drive";
constexpr std::size_t kDeviceNameLength = sizeof(kDeviceName) - 1;
// 0x1018: no vendor id is published for Schunk in the sources spb uses, so the virtual drive
// reports none (0); revision 63 after the DCF's file name, Schunk_0_63.
constexpr std::uint32_t kRevision = 63;
constexpr std::uint8_t kExtendedStatus = 0x03;  // commutation found, position verified
// vl targets are milli-degrees/s under the shipped dimension factor 1/6000 (units.hpp).
constexpr double kShippedVlDenominator = 6000.0;

using co::pdo_mapping_entry;

bool base_rpdo_mappable(std::uint32_t e) noexcept {
  return e == pdo_mapping_entry(co::object::kControlword, 0, 16) ||
         e == pdo_mapping_entry(co::object::kVlTargetVelocity, 0, 16) ||
         e == pdo_mapping_entry(co::object::kIpDataRecord, 1, 32) ||
         e == pdo_mapping_entry(co::object::kModesOfOperation, 0, 8);
}

bool tpdo_mappable(std::uint32_t e) noexcept {
  return e == pdo_mapping_entry(co::object::kStatusword, 0, 16) ||
         e == pdo_mapping_entry(co::object::kModesOfOperationDisplay, 0, 8) ||
         e == pdo_mapping_entry(co::object::kPositionActual, 0, 32) ||
         e == pdo_mapping_entry(co::object::kVelocityActual, 0, 32);
}

CanFrame response(std::uint8_t id, std::uint8_t cs, std::uint16_t index, std::uint8_t sub) noexcept {
  CanFrame f = co::make_frame(co::kSdoTxBase + id, 8);
  f.data[0] = cs;
  co::put_u16(&f.data[1], index);
  f.data[3] = sub;
  return f;
}

std::int32_t clamp_to_i32(double v) noexcept {
  if (!(v > -2147483648.0)) return -2147483647 - 1;
  if (!(v < 2147483647.0)) return 2147483647;
  return static_cast<std::int32_t>(std::lround(v));
}

}  // namespace

void VirtualPrlNode::attach(hal::CanBus& bus, std::uint8_t id, const VirtualPrlConfig& config) noexcept {
  bus_ = &bus;
  id_ = id;
  default_limit_ = config.position_limit_mdeg;
  max_velocity_ = config.max_velocity_mdeg_s;
  mode_delay_ = config.mode_delay;
  left_over_ = config.left_over;
  csp_supported_ = config.csp;
  default_following_window_ = config.following_error_window_mdeg;
}

bool VirtualPrlNode::rpdo_mappable(std::uint32_t e) const noexcept {
  // 0x607A exists in any drive with pp; mappable here only with csp (the PRL+'s own mapping
  // rules for it are not published in the sources spb uses).
  return base_rpdo_mappable(e) || (csp_supported_ && e == pdo_mapping_entry(co::object::kTargetPosition, 0, 32));
}

bool VirtualPrlNode::csp_following() const noexcept {
  return mode_ == static_cast<std::int8_t>(co::OperationMode::CyclicSyncPosition) &&
         state_ == Cia402State::OperationEnabled && (applied_controlword_ & co::controlword::kHalt) == 0;
}

Nanoseconds VirtualPrlNode::interpolation_period() const noexcept {
  double s = ip_period_value_;
  for (int i = 0; i > ip_period_index_; --i) s /= 10.0;
  return Nanoseconds{static_cast<std::int64_t>(std::llround(s * 1e9))};
}

void VirtualPrlNode::send(const CanFrame& f) noexcept {
  if (silent_ || bus_ == nullptr || !powered_) return;
  (void)bus_->send(f);
}

void VirtualPrlNode::reset_communication() noexcept {
  heartbeat_ms_ = 0;
  consumer_ = {};
  rpdo1_ = Pdo{co::kRpdo1Base + id_, 1, 3,
               {pdo_mapping_entry(co::object::kControlword, 0, 16),
                pdo_mapping_entry(co::object::kVlTargetVelocity, 0, 16),
                pdo_mapping_entry(co::object::kIpDataRecord, 1, 32)}};
  tpdo1_ = Pdo{co::kTpdo1Base + id_, 1, 2,
               {pdo_mapping_entry(co::object::kStatusword, 0, 16),
                pdo_mapping_entry(co::object::kModesOfOperationDisplay, 0, 8)}};
  tpdo3_ = Pdo{co::kTpdo3Base + id_, 1, 2,
               {pdo_mapping_entry(co::object::kPositionActual, 0, 32),
                pdo_mapping_entry(co::object::kVelocityActual, 0, 32)}};
  master_seen_ = false;
  master_lost_ = false;
  sync_seen_ = false;
  upload_active_ = false;
  nmt_ = NmtState::PreOperational;
  send(co::heartbeat_frame(id_, NmtState::BootUp));
}

void VirtualPrlNode::power_on(Nanoseconds now) noexcept {
  powered_ = true;
  state_ = Cia402State::SwitchOnDisabled;
  controlword_ = 0;
  applied_controlword_ = 0;
  mode_ = 2;
  mode_requested_ = 2;
  vl_target_ = 0;
  ip_target_ = 0;
  csp_target_ = 0;
  csp_was_following_ = false;
  following_error_ = false;
  csp_fault_ = CspFault::None;
  following_window_ = default_following_window_;
  velocity_ = 0.0;
  limit_min_ = -default_limit_;
  limit_max_ = default_limit_;
  error_register_ = 0;
  error_code_ = 0;
  nmt_start_since_fault_ = true;
  held_sdo_pending_ = false;  // a reset server does not answer what it received before
  // Manufacturer and profile area: set at power-on (and reset node), kept by NMT reset
  // communication (CiA 301 restores only 0x1000-0x1FFF). DCF defaults, or what ipa's LWA4D
  // configuration left.
  sync_timeout_factor_ = left_over_ ? 100 : 6;
  ip_period_value_ = left_over_ ? 10 : 8;
  ip_period_index_ = -3;
  ip_sub_mode_ = 0;
  vl_numerator_ = 1;
  vl_denominator_ = left_over_ ? 24000 : 6000;
  now_ = now;
  next_heartbeat_ = now;
  reset_communication();
}

std::uint16_t VirtualPrlNode::statusword() const noexcept {
  std::uint16_t sw = static_cast<std::uint16_t>(co::encode_statusword(state_) | co::statusword::kRemote);
  const bool ip = mode_ == static_cast<std::int8_t>(co::OperationMode::InterpolatedPosition);
  if (ip && state_ == Cia402State::OperationEnabled && (applied_controlword_ & co::controlword::kEnableIpMode) != 0) {
    sw = static_cast<std::uint16_t>(sw | co::statusword::kIpModeActive);
  }
  if (csp_following()) sw = static_cast<std::uint16_t>(sw | co::statusword::kCspFollowsTarget);
  if (following_error_) sw = static_cast<std::uint16_t>(sw | co::statusword::kCspFollowingError);
  if (at_limit_) sw = static_cast<std::uint16_t>(sw | co::statusword::kInternalLimit);
  if (velocity_ == 0.0) sw = static_cast<std::uint16_t>(sw | co::statusword::kTargetReached);
  return sw;
}

void VirtualPrlNode::enter_fault(std::uint16_t emcy_code) noexcept {
  state_ = Cia402State::Fault;
  velocity_ = 0.0;
  error_register_ = 0x01;
  error_code_ = emcy_code != 0 ? emcy_code : co::emcy_code::kGeneric;
  nmt_start_since_fault_ = false;
  if (emcy_code != 0) send(co::emcy_frame(id_, emcy_code, error_register_));
}

void VirtualPrlNode::inject_emcy(std::uint16_t code) noexcept { enter_fault(code); }

void VirtualPrlNode::inject_fault_bit() noexcept { enter_fault(0); }

void VirtualPrlNode::handle(const CanFrame& f, Nanoseconds now) noexcept {
  if (!powered_ || silent_ || !co::is_classic_data(f)) return;
  now_ = now;
  if (f.id == co::kNmtCobId) {
    const auto nmt = co::parse_nmt(f);
    if (nmt && (nmt->node == 0 || nmt->node == id_)) on_nmt(nmt->command, now);
    return;
  }
  if (nmt_ == NmtState::Stopped) return;
  if (f.id == co::kSyncCobId && f.len == 0) {
    if (nmt_ == NmtState::Operational) on_sync(now);
    return;
  }
  if (f.id == co::kSdoRxBase + id_) {
    on_sdo(f);
    return;
  }
  if (nmt_ == NmtState::Operational && (rpdo1_.cob_id & co::kPdoInvalid) == 0 && f.id == rpdo1_.cob_id) {
    on_rpdo(f);
    last_setpoint_ = now;
    return;
  }
  const auto hb = co::parse_heartbeat(f);
  if (hb) {
    for (std::uint32_t c : consumer_) {
      if (c != 0 && ((c >> 16) & 0x7FU) == hb->node) {
        last_master_heartbeat_ = now;
        master_seen_ = true;
      }
    }
  }
}

void VirtualPrlNode::on_nmt(co::NmtCommand c, Nanoseconds now) noexcept {
  switch (c) {
    case co::NmtCommand::Start:
      nmt_ = NmtState::Operational;
      nmt_start_since_fault_ = true;
      break;
    case co::NmtCommand::Stop:
      nmt_ = NmtState::Stopped;
      break;
    case co::NmtCommand::EnterPreOperational:
      nmt_ = NmtState::PreOperational;
      break;
    case co::NmtCommand::ResetNode:
      power_on(now);
      break;
    case co::NmtCommand::ResetCommunication:
      next_heartbeat_ = now;
      reset_communication();
      break;
  }
}

void VirtualPrlNode::on_rpdo(const CanFrame& f) noexcept {
  std::size_t bit = 0;
  for (std::uint8_t i = 0; i < rpdo1_.count; ++i) bit += rpdo1_.entries[i] & 0xFFU;
  if (f.len * 8U < bit) {
    send(co::emcy_frame(id_, co::emcy_code::kPdoLength, 0x10));
    return;
  }
  std::size_t byte = 0;
  for (std::uint8_t i = 0; i < rpdo1_.count; ++i) {
    const std::uint32_t e = rpdo1_.entries[i];
    const auto bytes = static_cast<std::uint8_t>((e & 0xFFU) / 8U);
    std::uint32_t v = 0;
    for (std::uint8_t k = 0; k < bytes; ++k) v |= static_cast<std::uint32_t>(f.data[byte + k]) << (8U * k);
    byte += bytes;
    const auto index = static_cast<std::uint16_t>(e >> 16);
    const auto sub = static_cast<std::uint8_t>((e >> 8) & 0xFFU);
    if (index == co::object::kControlword) {
      controlword_ = static_cast<std::uint16_t>(v);
    } else {
      (void)write_object(index, sub, v, bytes);
    }
  }
}

void VirtualPrlNode::step_motion(double dt) noexcept {
  const bool enabled = state_ == Cia402State::OperationEnabled && (applied_controlword_ & co::controlword::kHalt) == 0;
  const std::uint16_t mode_bits = applied_controlword_ & co::controlword::kVlRampBits;
  double v = 0.0;
  double p = position_;
  if (enabled && dt > 0.0) {
    if (mode_ == static_cast<std::int8_t>(co::OperationMode::Velocity)) {
      // Ramp generator enabled, unlocked and fed the reference only with bits 4-6 (0x70);
      // otherwise its input is zero. 0x604C scales the target (the shipped factor = mdeg/s).
      if (mode_bits == co::controlword::kVlRampBits) {
        v = vl_target_ * (static_cast<double>(vl_denominator_) / (kShippedVlDenominator * vl_numerator_));
      }
    } else if (mode_ == static_cast<std::int8_t>(co::OperationMode::InterpolatedPosition)) {
      // Bit 4 enables ip mode. Linear interpolation toward the set-point over the drive's own
      // period 0x60C2: a period longer than the SYNC's leaves the joint behind.
      if ((mode_bits & co::controlword::kEnableIpMode) != 0) {
        const double period = static_cast<double>(interpolation_period().count()) * 1e-9;
        v = period > 0.0 ? (ip_target_ - position_) / period : 0.0;
      }
    }
    const bool csp = mode_ == static_cast<std::int8_t>(co::OperationMode::CyclicSyncPosition);
    if (csp) {
      // csp: each target (0x607A of the RPDO before this SYNC) is reached over the drive's
      // own period 0x60C2, as in ip; no controlword mode bits (CiA 402).
      const double period = static_cast<double>(interpolation_period().count()) * 1e-9;
      v = period > 0.0 ? (csp_target_ - position_) / period : 0.0;
    }
    v = std::clamp(v, -static_cast<double>(max_velocity_), static_cast<double>(max_velocity_));
    double step = v * dt;
    const bool position_mode = csp || mode_ == static_cast<std::int8_t>(co::OperationMode::InterpolatedPosition);
    const std::int32_t target = csp ? csp_target_ : ip_target_;
    if (position_mode && std::abs(step) > std::abs(target - position_)) {
      step = target - position_;  // reached the set-point within this cycle
      v = step / dt;
    }
    p = position_ + step;
  }
  at_limit_ = false;
  if (p > limit_max_ || p < limit_min_) {
    p = std::clamp(p, static_cast<double>(limit_min_), static_cast<double>(limit_max_));
    v = 0.0;
    at_limit_ = true;
  }
  position_ = p;
  velocity_ = v;
  if (state_ == Cia402State::QuickStopActive) state_ = Cia402State::SwitchOnDisabled;
}

void VirtualPrlNode::on_sync(Nanoseconds now) noexcept {
  const double dt = sync_seen_ ? static_cast<double>((now - last_sync_).count()) * 1e-9 : 0.0;
  sync_seen_ = true;
  last_sync_ = now;
  const Cia402State before = state_;
  state_ = co::apply_controlword(state_, controlword_, applied_controlword_);
  if (before == Cia402State::Fault && state_ != Cia402State::Fault) {
    if (nmt_start_since_fault_) {
      error_register_ = 0;
      error_code_ = 0;
      following_error_ = false;
      send(co::emcy_frame(id_, 0, 0));
    } else {
      state_ = Cia402State::Fault;
      ++refused_fault_resets_;
    }
  }
  if (before != Cia402State::OperationEnabled && state_ == Cia402State::OperationEnabled) last_setpoint_ = now;
  applied_controlword_ = controlword_;
  check_csp_target();
  step_motion(dt);
  check_following_error();
  if (drop_tpdos_ > 0) {
    --drop_tpdos_;
    return;
  }
  send_tpdo(tpdo1_, 0);
  send_tpdo(tpdo3_, tpdo3_length_override_);
}

void VirtualPrlNode::check_csp_target() noexcept {
  const bool following = csp_following();
  if (following && !csp_was_following_) csp_reference_ = position_;  // follows from where it stands
  csp_was_following_ = following;
  if (!following) return;
  // A real drive cannot reach a target further than its maximum velocity allows in one
  // interpolation period: it faults instead of jumping (1 mdeg for the rounding of targets).
  const double period = static_cast<double>(interpolation_period().count()) * 1e-9;
  const double reach = static_cast<double>(max_velocity_) * period + 1.0;
  if (std::abs(csp_target_ - csp_reference_) > reach) {
    csp_fault_ = CspFault::TargetJump;
    csp_was_following_ = false;
    enter_fault(co::emcy_code::kVelocityController);
    return;
  }
  csp_reference_ = csp_target_;
}

void VirtualPrlNode::check_following_error() noexcept {
  if (!csp_following() || following_window_ == 0xFFFF'FFFFU) return;
  if (std::abs(csp_target_ - position_) > static_cast<double>(following_window_)) {
    following_error_ = true;
    csp_fault_ = CspFault::FollowingError;
    csp_was_following_ = false;
    enter_fault(co::emcy_code::kFollowingError);
  }
}

void VirtualPrlNode::send_tpdo(const Pdo& pdo, std::uint8_t length_override) noexcept {
  if ((pdo.cob_id & co::kPdoInvalid) != 0 || pdo.count == 0) return;
  CanFrame f = co::make_frame(pdo.cob_id & 0x7FFU, 0);
  std::size_t byte = 0;
  for (std::uint8_t i = 0; i < pdo.count; ++i) {
    const std::uint32_t e = pdo.entries[i];
    std::uint32_t v = 0;
    std::uint8_t size = 0;
    (void)read_object(static_cast<std::uint16_t>(e >> 16), static_cast<std::uint8_t>((e >> 8) & 0xFFU), v, size);
    const auto bytes = static_cast<std::uint8_t>((e & 0xFFU) / 8U);
    for (std::uint8_t k = 0; k < bytes && byte + k < 8; ++k) f.data[byte + k] = static_cast<std::uint8_t>(v >> (8U * k));
    byte += bytes;
  }
  f.len = static_cast<std::uint8_t>(length_override != 0 ? length_override : byte);
  send(f);
}

void VirtualPrlNode::tick(Nanoseconds now) noexcept {
  if (!powered_) return;  // a silent node's firmware still runs: it only stops talking
  now_ = now;
  if (mode_ != mode_requested_ && now >= mode_change_at_) mode_ = mode_requested_;
  if (held_sdo_pending_ && now >= held_sdo_at_) {
    held_sdo_pending_ = false;
    send(held_sdo_);
  }
  if (heartbeat_ms_ > 0 && now >= next_heartbeat_) {
    send(co::heartbeat_frame(id_, nmt_));
    next_heartbeat_ = now + std::chrono::milliseconds{heartbeat_ms_};
  }
  const std::uint32_t consumer_ms = consumer_[0] & 0xFFFFU;
  if (master_seen_ && !master_lost_ && consumer_ms > 0 && now - last_master_heartbeat_ > std::chrono::milliseconds{consumer_ms}) {
    master_lost_ = true;
    if (state_ != Cia402State::Fault) enter_fault(co::emcy_code::kHeartbeat);
  }
  // 0x200E: more than this many interpolation periods without a new set-point (RPDO) in
  // Operation Enabled, whether the master or its SYNC stopped: quick stop.
  if (nmt_ == NmtState::Operational && sync_timeout_factor_ > 0 && state_ == Cia402State::OperationEnabled &&
      now - last_setpoint_ > interpolation_period() * sync_timeout_factor_) {
    state_ = Cia402State::QuickStopActive;
    velocity_ = 0.0;
    ++sync_timeouts_;
    step_motion(0.0);
  }
}

const VirtualPrlNode::Pdo* VirtualPrlNode::pdo_for(std::uint16_t index) const noexcept {
  switch (index) {
    case co::object::kRpdo1Communication: case co::object::kRpdo1Mapping: return &rpdo1_;
    case co::object::kTpdo1Communication: case co::object::kTpdo1Mapping: return &tpdo1_;
    case co::object::kTpdo3Communication: case co::object::kTpdo3Mapping: return &tpdo3_;
    default: return nullptr;
  }
}

VirtualPrlNode::Pdo* VirtualPrlNode::pdo_for(std::uint16_t index, bool& receive, bool& mapping) noexcept {
  receive = index == co::object::kRpdo1Communication || index == co::object::kRpdo1Mapping;
  mapping = index == co::object::kRpdo1Mapping || index == co::object::kTpdo1Mapping || index == co::object::kTpdo3Mapping;
  return const_cast<Pdo*>(static_cast<const VirtualPrlNode*>(this)->pdo_for(index));
}

std::uint32_t VirtualPrlNode::read_object(std::uint16_t index, std::uint8_t sub, std::uint32_t& value,
                                          std::uint8_t& size) const noexcept {
  namespace o = co::object;
  auto u = [&](std::uint32_t v, std::uint8_t s) {
    value = v;
    size = s;
    return 0U;
  };
  if (const Pdo* p = pdo_for(index)) {
    const bool is_mapping = index == o::kRpdo1Mapping || index == o::kTpdo1Mapping || index == o::kTpdo3Mapping;
    if (is_mapping) {
      if (sub == 0) return u(p->count, 1);
      if (sub <= kMaxMapped) return u(p->entries[sub - 1U], 4);
      return co::sdo_abort::kNoSubindex;
    }
    if (sub == 0) return u(2, 1);
    if (sub == 1) return u(p->cob_id, 4);
    if (sub == 2) return u(p->type, 1);
    return co::sdo_abort::kNoSubindex;
  }
  const bool sub0 = sub == 0;
  switch (index) {
    case o::kDeviceType: return sub0 ? u(kDeviceType, 4) : co::sdo_abort::kNoSubindex;
    case o::kIdentity:
      if (sub0) return u(4, 1);
      if (sub == 3) return u(kRevision, 4);
      if (sub <= 4) return u(0, 4);
      return co::sdo_abort::kNoSubindex;
    case o::kExtendedStatus: return sub0 ? u(kExtendedStatus, 1) : co::sdo_abort::kNoSubindex;
    case o::kIpSubModeSelect: return sub0 ? u(static_cast<std::uint16_t>(ip_sub_mode_), 2) : co::sdo_abort::kNoSubindex;
    case o::kIpTimePeriod:
      if (sub0) return u(2, 1);
      if (sub == 1) return u(ip_period_value_, 1);
      if (sub == 2) return u(static_cast<std::uint8_t>(ip_period_index_), 1);
      return co::sdo_abort::kNoSubindex;
    case o::kVlDimensionFactor:
      if (sub0) return u(2, 1);
      if (sub == 1) return u(static_cast<std::uint32_t>(vl_numerator_), 4);
      if (sub == 2) return u(static_cast<std::uint32_t>(vl_denominator_), 4);
      return co::sdo_abort::kNoSubindex;
    case o::kErrorRegister: return sub0 ? u(error_register_, 1) : co::sdo_abort::kNoSubindex;
    case o::kErrorCode: return sub0 ? u(error_code_, 2) : co::sdo_abort::kNoSubindex;
    case o::kConsumerHeartbeat:
      if (sub0) return u(3, 1);
      if (sub <= 3) return u(consumer_[sub - 1U], 4);
      return co::sdo_abort::kNoSubindex;
    case o::kProducerHeartbeat: return sub0 ? u(heartbeat_ms_, 2) : co::sdo_abort::kNoSubindex;
    case o::kSyncTimeoutFactor: return sub0 ? u(sync_timeout_factor_, 1) : co::sdo_abort::kNoSubindex;
    case o::kControlword: return sub0 ? u(controlword_, 2) : co::sdo_abort::kNoSubindex;
    case o::kStatusword: return sub0 ? u(statusword(), 2) : co::sdo_abort::kNoSubindex;
    case o::kVlTargetVelocity: return sub0 ? u(static_cast<std::uint16_t>(vl_target_), 2) : co::sdo_abort::kNoSubindex;
    case o::kModesOfOperation: return sub0 ? u(static_cast<std::uint8_t>(mode_requested_), 1) : co::sdo_abort::kNoSubindex;
    case o::kModesOfOperationDisplay: return sub0 ? u(static_cast<std::uint8_t>(mode_), 1) : co::sdo_abort::kNoSubindex;
    case o::kPositionActual: return sub0 ? u(static_cast<std::uint32_t>(clamp_to_i32(position_)), 4) : co::sdo_abort::kNoSubindex;
    case o::kVelocityActual: return sub0 ? u(static_cast<std::uint32_t>(clamp_to_i32(velocity_)), 4) : co::sdo_abort::kNoSubindex;
    case o::kSoftwarePositionLimit:
      if (sub0) return u(2, 1);
      if (sub == 1) return u(static_cast<std::uint32_t>(limit_min_), 4);
      if (sub == 2) return u(static_cast<std::uint32_t>(limit_max_), 4);
      return co::sdo_abort::kNoSubindex;
    case o::kIpDataRecord:
      if (sub0) return u(1, 1);
      if (sub == 1) return u(static_cast<std::uint32_t>(ip_target_), 4);
      return co::sdo_abort::kNoSubindex;
    case o::kSupportedDriveModes:
      return sub0 ? u(kSupportedModes | (csp_supported_ ? kCspModeBit : 0U), 4) : co::sdo_abort::kNoSubindex;
    case o::kTargetPosition: return sub0 ? u(static_cast<std::uint32_t>(csp_target_), 4) : co::sdo_abort::kNoSubindex;
    case o::kFollowingErrorWindow: return sub0 ? u(following_window_, 4) : co::sdo_abort::kNoSubindex;
    default: return co::sdo_abort::kNoObject;
  }
}

std::uint32_t VirtualPrlNode::write_pdo(Pdo& pdo, bool receive, std::uint8_t sub, std::uint32_t value, bool mapping) noexcept {
  const bool valid = (pdo.cob_id & co::kPdoInvalid) == 0;
  if (mapping) {
    if (valid) return co::sdo_abort::kDeviceState;  // CiA 301: disable the PDO first
    if (sub == 0) {
      if (value > kMaxMapped) return co::sdo_abort::kValueRange;
      std::uint32_t bits = 0;
      for (std::uint32_t i = 0; i < value; ++i) bits += pdo.entries[i] & 0xFFU;
      if (bits > 64) return co::sdo_abort::kPdoTooLong;
      pdo.count = static_cast<std::uint8_t>(value);
      return 0;
    }
    if (sub > kMaxMapped) return co::sdo_abort::kNoSubindex;
    if (pdo.count != 0) return co::sdo_abort::kDeviceState;  // CiA 301: set the count to 0 first
    if (receive ? !rpdo_mappable(value) : !tpdo_mappable(value)) return co::sdo_abort::kNotMappable;
    pdo.entries[sub - 1U] = value;
    return 0;
  }
  if (sub == 1) {
    if (valid && (value & co::kPdoInvalid) == 0 && value != pdo.cob_id) return co::sdo_abort::kValueRange;
    pdo.cob_id = value;
    return 0;
  }
  if (sub == 2) {
    if (value != 1 && value != 0xFF && value != 0xFE) return co::sdo_abort::kValueRange;
    pdo.type = static_cast<std::uint8_t>(value);
    return 0;
  }
  return sub == 0 ? co::sdo_abort::kReadOnly : co::sdo_abort::kNoSubindex;
}

std::uint32_t VirtualPrlNode::write_object(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                                           std::uint8_t size) noexcept {
  namespace o = co::object;
  std::uint32_t current = 0;
  std::uint8_t expected_size = 0;
  const std::uint32_t exists = read_object(index, sub, current, expected_size);
  if (exists != 0) return exists;
  if (size != expected_size) return co::sdo_abort::kLengthMismatch;
  bool receive = false;
  bool mapping = false;
  if (Pdo* p = pdo_for(index, receive, mapping)) return write_pdo(*p, receive, sub, value, mapping);
  switch (index) {
    case o::kConsumerHeartbeat:
      if (sub == 0) return co::sdo_abort::kReadOnly;
      consumer_[sub - 1U] = value;
      master_seen_ = false;
      master_lost_ = false;
      return 0;
    case o::kProducerHeartbeat:
      heartbeat_ms_ = static_cast<std::uint16_t>(value);
      return 0;
    case o::kSyncTimeoutFactor:
      sync_timeout_factor_ = static_cast<std::uint8_t>(value);
      return 0;
    case o::kControlword: {
      const Cia402State before = state_;
      state_ = co::apply_controlword(state_, static_cast<std::uint16_t>(value), controlword_);
      if (before == Cia402State::Fault && state_ != Cia402State::Fault && !nmt_start_since_fault_) {
        state_ = Cia402State::Fault;
        ++refused_fault_resets_;
      }
      controlword_ = static_cast<std::uint16_t>(value);
      applied_controlword_ = controlword_;
      return 0;
    }
    case o::kVlTargetVelocity:
      vl_target_ = static_cast<std::int16_t>(value);
      return 0;
    case o::kModesOfOperation: {
      const auto m = static_cast<std::int8_t>(value);
      // csp (8) only where 0x6502 says so; a PRL+ refuses it like any mode it lacks.
      const bool known = m == 1 || m == 2 || m == 7 || (csp_supported_ && m == 8);
      if (!known) return co::sdo_abort::kValueRange;
      mode_requested_ = m;
      mode_change_at_ = now_ + mode_delay_;  // the module shows the new mode in its own time
      return 0;
    }
    case o::kIpSubModeSelect: {
      const auto m = static_cast<std::int16_t>(value);
      if (m != 0 && m != -1) return co::sdo_abort::kValueRange;  // DCF: -1..0
      ip_sub_mode_ = m;
      return 0;
    }
    case o::kIpTimePeriod: {
      if (sub == 1) {
        if (value == 0) return co::sdo_abort::kValueRange;
        ip_period_value_ = static_cast<std::uint8_t>(value);
        return 0;
      }
      const auto exponent = static_cast<std::int8_t>(value);
      if (sub != 2) return co::sdo_abort::kReadOnly;
      if (exponent < -6 || exponent > 0) return co::sdo_abort::kValueRange;
      ip_period_index_ = exponent;
      return 0;
    }
    case o::kVlDimensionFactor: {
      const auto v = static_cast<std::int32_t>(value);
      if (sub != 1 && sub != 2) return co::sdo_abort::kReadOnly;
      if (v <= 0) return co::sdo_abort::kValueRange;
      (sub == 1 ? vl_numerator_ : vl_denominator_) = v;
      return 0;
    }
    case o::kSoftwarePositionLimit:
      if (sub == 1) limit_min_ = static_cast<std::int32_t>(value);
      else if (sub == 2) limit_max_ = static_cast<std::int32_t>(value);
      else return co::sdo_abort::kReadOnly;
      return 0;
    case o::kIpDataRecord:
      if (sub != 1) return co::sdo_abort::kReadOnly;
      ip_target_ = static_cast<std::int32_t>(value);
      return 0;
    case o::kTargetPosition:
      csp_target_ = static_cast<std::int32_t>(value);
      return 0;
    case o::kFollowingErrorWindow:
      following_window_ = value;
      return 0;
    default:
      return co::sdo_abort::kReadOnly;
  }
}

void VirtualPrlNode::sdo_response(const CanFrame& f) noexcept {
  const std::uint8_t cs = f.data[0];
  const bool names_object = (cs & 0xE0U) == 0x40U || cs == 0x60U || cs == 0x80U;  // not a segment
  if (delay_sdo_index_ != 0 && names_object && co::get_u16(&f.data[1]) == delay_sdo_index_) {
    delay_sdo_index_ = 0;
    held_sdo_ = f;
    held_sdo_at_ = now_ + delay_sdo_;
    held_sdo_pending_ = true;
    return;
  }
  send(f);
}

void VirtualPrlNode::on_sdo(const CanFrame& f) noexcept {
  if (sdo_mute_ || f.len != 8) return;
  const std::uint8_t cs = f.data[0];
  const std::uint16_t index = co::get_u16(&f.data[1]);
  const std::uint8_t sub = f.data[3];
  const std::uint32_t tx = co::kSdoTxBase + id_;
  if ((cs & 0xE0U) == 0x80U) {
    upload_active_ = false;
    return;
  }
  if ((cs & 0xE0U) == 0x60U) {  // upload segment request
    if (!upload_active_ || ((cs & 0x10U) != 0) != upload_toggle_) {
      const std::uint32_t abort = upload_active_ ? co::sdo_abort::kToggleBit : co::sdo_abort::kInvalidCommand;
      upload_active_ = false;
      sdo_response(co::sdo_abort_frame(tx, co::object::kDeviceName, 0, abort));
      return;
    }
    const std::size_t n = std::min<std::size_t>(7, kDeviceNameLength - upload_offset_);
    const bool last = upload_offset_ + n == kDeviceNameLength;
    CanFrame r = co::make_frame(tx, 8);
    r.data[0] = static_cast<std::uint8_t>((upload_toggle_ ? 0x10U : 0U) | ((7U - n) << 1) | (last ? 1U : 0U));
    std::memcpy(&r.data[1], kDeviceName + upload_offset_, n);
    upload_offset_ += n;
    upload_toggle_ = !upload_toggle_;
    if (last) upload_active_ = false;
    sdo_response(r);
    return;
  }
  if (abort_sdo_index_ != 0 && index == abort_sdo_index_) {
    sdo_response(co::sdo_abort_frame(tx, index, sub, co::sdo_abort::kGeneral));
    return;
  }
  if ((cs & 0xE0U) == 0x40U) {  // upload initiate
    if (index == co::object::kDeviceName && sub == 0) {
      upload_active_ = true;
      upload_toggle_ = false;
      upload_offset_ = 0;
      CanFrame r = response(id_, 0x41, index, sub);
      co::put_u32(&r.data[4], static_cast<std::uint32_t>(kDeviceNameLength));
      sdo_response(r);
      return;
    }
    std::uint32_t value = 0;
    std::uint8_t size = 0;
    const std::uint32_t abort = read_object(index, sub, value, size);
    if (abort != 0) {
      sdo_response(co::sdo_abort_frame(tx, index, sub, abort));
      return;
    }
    CanFrame r = response(id_, static_cast<std::uint8_t>(0x43U | ((4U - size) << 2)), index, sub);
    co::put_u32(&r.data[4], value);
    sdo_response(r);
    return;
  }
  if ((cs & 0xE0U) == 0x20U) {  // download initiate
    const bool expedited = (cs & 0x02U) != 0;
    if (!expedited) {
      std::uint32_t v = 0;
      std::uint8_t s = 0;
      const std::uint32_t exists = read_object(index, sub, v, s);
      sdo_response(co::sdo_abort_frame(tx, index, sub, exists != 0 ? exists : co::sdo_abort::kLengthMismatch));
      return;
    }
    const std::uint8_t size = (cs & 0x01U) != 0 ? static_cast<std::uint8_t>(4U - ((cs >> 2) & 0x03U)) : 4U;
    const std::uint32_t raw = co::get_u32(&f.data[4]);
    const std::uint32_t value = size == 4 ? raw : raw & ((1U << (8U * size)) - 1U);
    const std::uint32_t abort = write_object(index, sub, value, size);
    if (abort != 0) {
      sdo_response(co::sdo_abort_frame(tx, index, sub, abort));
      return;
    }
    sdo_response(response(id_, 0x60, index, sub));
    return;
  }
  sdo_response(co::sdo_abort_frame(tx, index, sub, co::sdo_abort::kInvalidCommand));
}

VirtualPrlArm::VirtualPrlArm(hal::CanBus& bus, const VirtualPrlConfig& config) noexcept : bus_(bus) {
  count_ = std::clamp(config.nodes, 0, kMaxNodes);
  for (int i = 0; i < count_; ++i) {
    nodes_[static_cast<std::size_t>(i)].attach(bus, static_cast<std::uint8_t>(config.first_node + i), config);
  }
}

void VirtualPrlArm::power_on(Nanoseconds now) noexcept {
  for (int i = 0; i < count_; ++i) nodes_[static_cast<std::size_t>(i)].power_on(now);
}

bool VirtualPrlArm::update(Nanoseconds now) noexcept {
  (void)bus_.flush();  // seven nodes share one controller here: 14 TPDOs per SYNC overfill its txqueue
  bool ok = true;
  for (int n = 0; n < kMaxFramesPerUpdate; ++n) {
    CanFrame f;
    const Result<bool> r = bus_.receive(f);
    if (!r.ok()) {
      ok = false;
      break;
    }
    if (!r.value()) break;
    for (int i = 0; i < count_; ++i) nodes_[static_cast<std::size_t>(i)].handle(f, now);
  }
  for (int i = 0; i < count_; ++i) nodes_[static_cast<std::size_t>(i)].tick(now);
  return ok;
}

}  // namespace spb::port::sim
