#include "spb/hal/canopen/canopen_joint.hpp"

#include <cmath>
#include <initializer_list>
#include <limits>

#include "spb/hal/canopen/nmt.hpp"
#include "spb/hal/canopen/protocol.hpp"

namespace spb::hal::canopen {

namespace {

constexpr std::uint8_t kTpdo1Bit = 1U << 0;
constexpr std::uint8_t kTpdo3Bit = 1U << 1;
constexpr std::uint8_t kNmtMismatchLimit = 2;  // heartbeats in a row, so one in flight at NMT start is no fault

struct Mapping {
  std::uint16_t communication;
  std::uint16_t mapping_index;
  std::uint32_t cob_id;
  PdoMap map;
};

PdoMap map_of(std::initializer_list<std::uint32_t> entries) noexcept {
  PdoMap m;
  for (std::uint32_t e : entries) m.entries[m.count++] = e;
  return m;
}

constexpr std::uint32_t entry_object(std::uint32_t e) noexcept { return e >> 8; }  // index << 8 | sub
constexpr std::uint32_t object_key(std::uint16_t index, std::uint8_t sub) noexcept {
  return (static_cast<std::uint32_t>(index) << 8) | sub;
}

std::uint32_t map_bits(const PdoMap& m) noexcept {
  std::uint32_t bits = 0;
  for (std::uint8_t i = 0; i < m.count && i < PdoMap::kMaxEntries; ++i) bits += m.entries[i] & 0xFFU;
  return bits;
}

class StepWriter {
 public:
  explicit StepWriter(std::array<SdoStep, kMaxConfigSteps>& steps) noexcept : steps_(steps) {}
  void write(std::uint16_t index, std::uint8_t sub, std::uint8_t size, std::uint32_t value) noexcept {
    add({SdoStep::Kind::Write, index, sub, size, value, 0xFFFF'FFFFU});
  }
  void expect(std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint32_t mask = 0xFFFF'FFFFU) noexcept {
    add({SdoStep::Kind::Expect, index, sub, 0, value, mask});
  }
  void check(SdoStep::Kind kind, std::uint16_t index, std::uint8_t sub, std::int32_t bound) noexcept {
    add({kind, index, sub, 0, static_cast<std::uint32_t>(bound), 0xFFFF'FFFFU});
  }
  void record(std::uint16_t index, std::uint8_t sub, bool optional = false) noexcept {
    add({SdoStep::Kind::Record, index, sub, 0, 0, 0, optional});
  }
  void write_checked(std::uint16_t index, std::uint8_t sub, std::uint8_t size, std::uint32_t value) noexcept {
    write(index, sub, size, value);
    const std::uint32_t mask = size >= 4 ? 0xFFFF'FFFFU : (1U << (8U * size)) - 1U;
    expect(index, sub, value & mask, mask);
  }
  void pdo(const Mapping& m) noexcept {
    write(m.communication, 1, 4, kPdoInvalid | m.cob_id);
    write(m.mapping_index, 0, 1, 0);
    for (std::uint8_t i = 0; i < m.map.count; ++i) {
      write(m.mapping_index, static_cast<std::uint8_t>(i + 1), 4, m.map.entries[i]);
    }
    write(m.mapping_index, 0, 1, m.map.count);
    write(m.communication, 2, 1, 1);  // transmission type 1: every SYNC
    write(m.communication, 1, 4, m.cob_id);
    expect(m.mapping_index, 0, m.map.count, 0xFF);
    for (std::uint8_t i = 0; i < m.map.count; ++i) {
      expect(m.mapping_index, static_cast<std::uint8_t>(i + 1), m.map.entries[i]);
    }
    expect(m.communication, 1, m.cob_id, ~kPdoNoRtr);
  }
  [[nodiscard]] std::size_t count() const noexcept { return n_; }

 private:
  void add(const SdoStep& s) noexcept {
    if (n_ < steps_.size()) steps_[n_] = s;
    ++n_;  // counted beyond the capacity, so that the caller sees the overflow
  }
  std::array<SdoStep, kMaxConfigSteps>& steps_;
  std::size_t n_ = 0;
};

}  // namespace

const char* to_string(JointFault f) noexcept {
  switch (f) {
    case JointFault::None: return "none";
    case JointFault::Emcy: return "EMCY received";
    case JointFault::FaultBit: return "statusword fault bit";
    case JointFault::StateLost: return "drive left operation enabled";
    case JointFault::HeartbeatTimeout: return "heartbeat timeout";
    case JointFault::PdoTimeout: return "TPDOs missing";
    case JointFault::PdoLength: return "TPDO with wrong length";
    case JointFault::UnexpectedBoot: return "unexpected boot-up (node reset)";
    case JointFault::BootTimeout: return "no boot-up message";
    case JointFault::SdoTimeout: return "SDO timeout during configuration";
    case JointFault::SdoAbort: return "SDO abort during configuration";
    case JointFault::ConfigMismatch: return "configuration read-back mismatch";
    case JointFault::EnableTimeout: return "operation enabled not reached";
    case JointFault::BusOff: return "CAN bus-off";
    case JointFault::SendFailed: return "frame could not be sent";
    case JointFault::NotRemote: return "drive not in remote (statusword bit 9 clear)";
    case JointFault::InternalLimit: return "internal limit active (statusword bit 11)";
    case JointFault::NmtState: return "node no longer operational (heartbeat)";
    case JointFault::FollowingError: return "following error (statusword bit 13)";
  }
  return "unknown";
}

const char* to_string(JointPhase p) noexcept {
  switch (p) {
    case JointPhase::Idle: return "idle";
    case JointPhase::Booting: return "booting";
    case JointPhase::Configuring: return "configuring";
    case JointPhase::Starting: return "starting";
    case JointPhase::Enabled: return "enabled";
    case JointPhase::Disabled: return "disabled";
    case JointPhase::QuickStop: return "quick stop";
    case JointPhase::Fault: return "fault";
  }
  return "unknown";
}

PdoMap effective_rpdo1(const JointConfig& c) noexcept {
  if (c.rpdo1.count != 0) return c.rpdo1;
  // csp: the controlword and the target position 0x607A, one set-point per SYNC (CiA 402).
  if (c.mode == OperationMode::CyclicSyncPosition) {
    return map_of({pdo_mapping_entry(object::kControlword, 0, 16), pdo_mapping_entry(object::kTargetPosition, 0, 32)});
  }
  return map_of({pdo_mapping_entry(object::kControlword, 0, 16), pdo_mapping_entry(object::kVlTargetVelocity, 0, 16),
                 pdo_mapping_entry(object::kIpDataRecord, 1, 32)});
}

PdoMap effective_tpdo1(const JointConfig& c) noexcept {
  if (c.tpdo1.count != 0) return c.tpdo1;
  return map_of({pdo_mapping_entry(object::kStatusword, 0, 16), pdo_mapping_entry(object::kModesOfOperationDisplay, 0, 8)});
}

PdoMap effective_tpdo3(const JointConfig& c) noexcept {
  if (c.tpdo3.count != 0) return c.tpdo3;
  return map_of({pdo_mapping_entry(object::kPositionActual, 0, 32), pdo_mapping_entry(object::kVelocityActual, 0, 32)});
}

Result<PdoLayout> pdo_layout(const JointConfig& c) noexcept {
  PdoLayout l;
  const PdoMap rpdo = effective_rpdo1(c);
  const PdoMap tpdo1 = effective_tpdo1(c);
  const PdoMap tpdo3 = effective_tpdo3(c);
  if (rpdo.count > PdoMap::kMaxEntries || tpdo1.count > PdoMap::kMaxEntries || tpdo3.count > PdoMap::kMaxEntries ||
      map_bits(rpdo) > 64 || map_bits(tpdo1) > 64 || map_bits(tpdo3) > 64) {
    return Error::InvalidArgument;
  }
  const std::uint32_t target = c.mode == OperationMode::CyclicSyncPosition ? object_key(object::kTargetPosition, 0)
                                                                         : object_key(object::kIpDataRecord, 1);
  std::uint32_t offset = 0;
  for (std::uint8_t i = 0; i < rpdo.count; ++i) {
    const std::uint32_t e = rpdo.entries[i];
    const std::uint32_t bits = e & 0xFFU;
    if (bits % 8 != 0) return Error::InvalidArgument;
    std::int8_t* slot = nullptr;
    std::uint32_t want = 0;
    if (entry_object(e) == object_key(object::kControlword, 0)) {
      slot = &l.controlword;
      want = 16;
    } else if (entry_object(e) == object_key(object::kVlTargetVelocity, 0) && c.mode != OperationMode::CyclicSyncPosition) {
      slot = &l.vl_target;
      want = 16;
    } else if (entry_object(e) == target) {
      slot = &l.position_target;
      want = 32;
    }
    if (slot == nullptr || *slot >= 0 || bits != want) return Error::InvalidArgument;  // no value, twice, or wrong size
    *slot = static_cast<std::int8_t>(offset / 8);
    offset += bits;
  }
  l.rpdo_length = static_cast<std::uint8_t>(offset / 8);
  const bool needs_target = c.mode == OperationMode::InterpolatedPosition || c.mode == OperationMode::CyclicSyncPosition;
  if (l.controlword < 0 || (c.mode == OperationMode::Velocity && l.vl_target < 0) || (needs_target && l.position_target < 0)) {
    return Error::InvalidArgument;
  }
  for (int which = 0; which < 2; ++which) {
    const PdoMap& m = which == 0 ? tpdo1 : tpdo3;
    if (m.count == 0) return Error::InvalidArgument;
    offset = 0;
    for (std::uint8_t i = 0; i < m.count; ++i) {
      const std::uint32_t e = m.entries[i];
      const std::uint32_t bits = e & 0xFFU;
      if (bits % 8 != 0) return Error::InvalidArgument;
      std::int8_t* slot = nullptr;
      std::uint32_t want = 0;
      switch (entry_object(e)) {
        case object_key(object::kStatusword, 0): slot = &l.statusword; want = 16; break;
        case object_key(object::kModesOfOperationDisplay, 0): slot = &l.mode_display; want = 8; break;
        case object_key(object::kPositionActual, 0): slot = &l.position; want = 32; break;
        case object_key(object::kVelocityActual, 0): slot = &l.velocity; want = 32; break;
        default: break;  // another object: its bytes are skipped
      }
      if (slot != nullptr) {
        if (*slot >= 0 || bits != want) return Error::InvalidArgument;
        *slot = static_cast<std::int8_t>(offset / 8 + (which == 0 ? 0U : 8U));
      }
      offset += bits;
    }
    (which == 0 ? l.tpdo1_length : l.tpdo3_length) = static_cast<std::uint8_t>(offset / 8);
  }
  if (l.statusword < 0 || l.mode_display < 0 || l.position < 0 || l.velocity < 0) return Error::InvalidArgument;
  return l;
}

std::size_t build_config_sequence(const JointConfig& c, std::array<SdoStep, kMaxConfigSteps>& steps) noexcept {
  StepWriter w(steps);
  const std::uint8_t id = c.node_id;
  w.expect(object::kDeviceType, 0, kCia402DeviceProfile, 0xFFFF);
  w.expect(object::kSupportedDriveModes, 0, supported_mode_bit(c.mode), supported_mode_bit(c.mode));
  if (c.vendor_id != 0) {
    w.expect(object::kIdentity, 1, c.vendor_id);
  } else {
    w.record(object::kIdentity, 1);
  }
  w.record(object::kIdentity, 2);
  w.record(object::kIdentity, 3);
  if (c.required_min_mdeg < c.required_max_mdeg) {
    w.check(SdoStep::Kind::AtMost, object::kSoftwarePositionLimit, 1, c.required_min_mdeg);
    w.check(SdoStep::Kind::AtLeast, object::kSoftwarePositionLimit, 2, c.required_max_mdeg);
  } else {
    w.record(object::kSoftwarePositionLimit, 1);
    w.record(object::kSoftwarePositionLimit, 2);
  }
  w.record(object::kExtendedStatus, 0, true);
  w.write(object::kProducerHeartbeat, 0, 2, static_cast<std::uint32_t>(c.node_heartbeat.count()));
  const std::uint32_t consumer =
      c.master_heartbeat_timeout.count() > 0
          ? (static_cast<std::uint32_t>(c.master_node_id) << 16) | static_cast<std::uint32_t>(c.master_heartbeat_timeout.count())
          : 0U;
  w.write(object::kConsumerHeartbeat, 1, 4, consumer);
  w.write_checked(object::kSyncTimeoutFactor, 0, 1, c.sync_timeout_factor);
  // The interpolation period is the exchange period (ipa set it to the SYNC interval for
  // Schunk modules, cob_robots PR #255): each set-point is reached as the next one arrives,
  // and 0x200E counts in these periods. Written in every mode.
  w.write_checked(object::kIpTimePeriod, 1, 1, c.interpolation_period_ms);
  w.write_checked(object::kIpTimePeriod, 2, 1, static_cast<std::uint8_t>(-3));  // milliseconds
  if (c.mode == OperationMode::InterpolatedPosition) {
    w.write_checked(object::kIpSubModeSelect, 0, 2, 0);  // linear interpolation (DCF default)
  } else if (c.mode == OperationMode::Velocity) {
    w.write_checked(object::kVlDimensionFactor, 1, 4, static_cast<std::uint32_t>(c.vl_factor_numerator));
    w.write_checked(object::kVlDimensionFactor, 2, 4, static_cast<std::uint32_t>(c.vl_factor_denominator));
  } else if (c.mode == OperationMode::CyclicSyncPosition && c.following_error_window_mdeg > 0) {
    w.write_checked(object::kFollowingErrorWindow, 0, 4, c.following_error_window_mdeg);
  }
  for (std::uint8_t i = 0; i < c.extra_write_count && i < JointConfig::kMaxExtraWrites; ++i) {
    const SdoWrite& x = c.extra_writes[i];
    w.write_checked(x.index, x.sub, x.size, x.value);
  }
  w.pdo({object::kRpdo1Communication, object::kRpdo1Mapping, kRpdo1Base + id, effective_rpdo1(c)});
  w.pdo({object::kTpdo1Communication, object::kTpdo1Mapping, kTpdo1Base + id, effective_tpdo1(c)});
  w.pdo({object::kTpdo3Communication, object::kTpdo3Mapping, kTpdo3Base + id, effective_tpdo3(c)});
  const auto mode = static_cast<std::uint8_t>(c.mode);
  w.write(object::kModesOfOperation, 0, 1, mode);
  w.expect(object::kModesOfOperationDisplay, 0, mode, 0xFF);
  w.write(object::kControlword, 0, 2, controlword::kShutdown);
  return w.count();
}

Status CanopenJoint::bind(CanBus& bus, const JointConfig& config) noexcept {
  if (!valid_node_id(config.node_id) || !valid_node_id(config.master_node_id) ||
      config.node_id == config.master_node_id || config.stale_limit == 0 || config.boot_timeout.count() <= 0 ||
      config.sdo_timeout.count() <= 0 || config.node_heartbeat.count() < 0 || config.node_heartbeat.count() > 0xFFFF ||
      config.master_heartbeat_timeout.count() < 0 || config.master_heartbeat_timeout.count() > 0xFFFF ||
      (config.node_heartbeat.count() > 0 && config.node_heartbeat_timeout <= config.node_heartbeat) ||
      config.enable_timeout_cycles == 0 || config.sync_timeout_factor == 0 || config.interpolation_period_ms == 0 ||
      config.vl_factor_numerator <= 0 || config.vl_factor_denominator <= 0 || config.mode_poll_period.count() <= 0 ||
      config.mode_timeout < config.mode_poll_period || supported_mode_bit(config.mode) == 0 ||
      config.extra_write_count > JointConfig::kMaxExtraWrites) {
    return Error::InvalidArgument;
  }
  for (std::uint8_t i = 0; i < config.extra_write_count; ++i) {
    const std::uint8_t size = config.extra_writes[i].size;
    if (size != 1 && size != 2 && size != 4) return Error::InvalidArgument;
  }
  const Result<PdoLayout> layout = pdo_layout(config);
  if (!layout.ok()) return layout.status();
  if (build_config_sequence(config, steps_) > kMaxConfigSteps) return Error::CapacityExceeded;
  const Status s = sdo_.bind(bus, config.node_id, config.sdo_timeout);
  if (!s.ok()) return s;
  bus_ = &bus;
  config_ = config;
  layout_ = layout.value();
  heartbeat_.set_timeout(config.node_heartbeat.count() > 0 ? Nanoseconds{config.node_heartbeat_timeout} : Nanoseconds{0});
  step_count_ = build_config_sequence(config_, steps_);
  phase_ = JointPhase::Idle;
  return {};
}

Status CanopenJoint::send(const CanFrame& f) noexcept {
  const Status s = bus_->send(f);
  // WouldBlock: the transmit queue is full and the port holds the frame back (CanBus::send);
  // a full queue is no fault by itself, a frame finally lost shows as a missed exchange.
  if (!s.ok() && s.error() != Error::WouldBlock) fault(s.error() == Error::BusOff ? JointFault::BusOff : JointFault::SendFailed,
                     s.error() == Error::BusOff ? emcy_code::kBusOffRecovered : emcy_code::kGeneric);
  return s;
}

void CanopenJoint::forget_session() noexcept {
  sdo_.cancel();
  heartbeat_.disarm();
  nmt_started_ = false;
  awaiting_tpdo_ = false;
  fresh_ = false;
}

Status CanopenJoint::initialise(Nanoseconds now) noexcept {
  if (bus_ == nullptr) return Error::InvalidArgument;
  forget_session();
  fault_cause_ = JointFault::None;
  fault_code_ = 0;
  have_statusword_ = false;
  have_position_ = false;
  received_ = 0;
  misses_ = 0;
  step_ = 0;
  sdo_attempts_ = 0;
  retry_pending_ = false;
  nmt_mismatches_ = 0;
  identity_ = JointIdentity{};
  last_emcy_ = EmcyMessage{};
  vl_target_ = 0;
  ip_velocity_ = 0.0;
  phase_ = JointPhase::Booting;
  boot_deadline_ = now + config_.boot_timeout;
  return send(nmt_frame(NmtCommand::ResetCommunication, config_.node_id));
}

Status CanopenJoint::release() noexcept {
  if (bus_ == nullptr) return Error::InvalidArgument;
  forget_session();
  if (phase_ != JointPhase::Fault) phase_ = JointPhase::Idle;
  const Status s = bus_->send(nmt_frame(NmtCommand::ResetCommunication, config_.node_id));
  return s.error() == Error::WouldBlock ? Status{} : s;
}

void CanopenJoint::enable() noexcept {
  if (phase_ == JointPhase::Disabled) {
    vl_target_ = 0;
    ip_velocity_ = 0.0;
    phase_ = JointPhase::Starting;
    starting_cycles_ = 0;
  }
}

void CanopenJoint::disable() noexcept { leave_operation(JointPhase::Disabled); }

void CanopenJoint::quick_stop() noexcept { leave_operation(JointPhase::QuickStop); }

void CanopenJoint::leave_operation(JointPhase target) noexcept {
  switch (phase_) {
    case JointPhase::Booting:
    case JointPhase::Configuring:
      sdo_.cancel();
      phase_ = JointPhase::Idle;
      break;
    case JointPhase::Starting:
    case JointPhase::Enabled:
    case JointPhase::Disabled:
    case JointPhase::QuickStop:
      phase_ = target;
      break;
    case JointPhase::Idle:
    case JointPhase::Fault:
      break;
  }
}

void CanopenJoint::fault(JointFault cause, std::uint32_t code) noexcept {
  if (phase_ == JointPhase::Fault) return;
  if (phase_ == JointPhase::Booting || phase_ == JointPhase::Configuring) sdo_.cancel();
  phase_ = JointPhase::Fault;
  fault_cause_ = cause;
  fault_code_ = code;
}

bool CanopenJoint::handle(const CanFrame& f, Nanoseconds now) noexcept {
  if (bus_ == nullptr) return false;
  const std::uint8_t id = config_.node_id;
  if (f.id == kSdoTxBase + id) {
    if (sdo_.handle(f, now) && phase_ == JointPhase::Configuring) advance_config(now);
    return true;
  }
  if (!is_classic_data(f) && (f.id & 0x7FU) == id) return true;  // not CANopen: ignore
  if (f.id == kHeartbeatBase + id) {
    const auto hb = parse_heartbeat(f);
    if (!hb) return true;
    if (hb->state == NmtState::BootUp) {
      if (phase_ == JointPhase::Booting) {
        phase_ = JointPhase::Configuring;
        step_ = 0;
        start_step(now);
      } else if (phase_ != JointPhase::Idle) {
        fault(JointFault::UnexpectedBoot, emcy_code::kGeneric);
      }
      nmt_started_ = false;
      return true;
    }
    heartbeat_.received(now, hb->state);
    if (nmt_started_ && hb->state != NmtState::Operational) {
      if (++nmt_mismatches_ >= kNmtMismatchLimit) fault(JointFault::NmtState, emcy_code::kGeneric);
    } else {
      nmt_mismatches_ = 0;
    }
    return true;
  }
  if (f.id == kEmcyBase + id) {
    const auto emcy = parse_emcy(f);
    if (!emcy) return true;
    last_emcy_ = *emcy;
    if (emcy->error_code != 0 && phase_ != JointPhase::Idle) fault(JointFault::Emcy, emcy->error_code);
    return true;
  }
  if (f.id == kTpdo1Base + id) {
    on_tpdo1(f);
    return true;
  }
  if (f.id == kTpdo3Base + id) {
    on_tpdo3(f, now);
    return true;
  }
  return false;
}

void CanopenJoint::on_tpdo1(const CanFrame& f) noexcept {
  if (!nmt_started_) return;
  if (f.len != layout_.tpdo1_length || !is_classic_data(f)) {
    fault(JointFault::PdoLength, emcy_code::kPdoLength);
    return;
  }
  take_tpdo_values(f, 0);
  received_ |= kTpdo1Bit;
}

void CanopenJoint::on_tpdo3(const CanFrame& f, Nanoseconds now) noexcept {
  if (!nmt_started_) return;
  if (f.len != layout_.tpdo3_length || !is_classic_data(f)) {
    fault(JointFault::PdoLength, emcy_code::kPdoLength);
    return;
  }
  take_tpdo_values(f, 8);
  stamp_ = now;
  received_ |= kTpdo3Bit;
}

void CanopenJoint::take_tpdo_values(const CanFrame& f, int base) noexcept {
  // An offset in [base, base + 8) belongs to this TPDO (pdo_layout keeps every one in range).
  const auto here = [&](std::int8_t at) { return at >= base && at < base + 8; };
  const auto at = [&](std::int8_t offset) { return &f.data[static_cast<std::size_t>(offset - base)]; };
  if (here(layout_.statusword)) {
    statusword_ = get_u16(at(layout_.statusword));
    have_statusword_ = true;
  }
  if (here(layout_.mode_display)) mode_display_ = static_cast<std::int8_t>(*at(layout_.mode_display));
  if (here(layout_.position)) {
    position_ = static_cast<std::int32_t>(get_u32(at(layout_.position)));
    have_position_ = true;
  }
  if (here(layout_.velocity)) velocity_ = static_cast<std::int32_t>(get_u32(at(layout_.velocity)));
}

void CanopenJoint::start_step(Nanoseconds now) noexcept {
  if (step_ >= step_count_) {
    finish_config(now);
    return;
  }
  const SdoStep& s = steps_[step_];
  if (s.index == object::kModesOfOperationDisplay && !retry_pending_) mode_deadline_ = now + config_.mode_timeout;
  retry_pending_ = false;
  const Status st = s.kind == SdoStep::Kind::Write ? sdo_.download_value(s.index, s.sub, s.value, s.size, now)
                                                   : sdo_.upload(s.index, s.sub, now);
  if (!st.ok() && st.error() != Error::WouldBlock) fault(st.error() == Error::BusOff ? JointFault::BusOff : JointFault::SendFailed, emcy_code::kGeneric);
}

bool CanopenJoint::step_passes(const SdoStep& s, std::uint32_t value) noexcept {
  const auto signed_value = static_cast<std::int32_t>(value);
  const auto bound = static_cast<std::int32_t>(s.value);
  if (s.index == object::kIdentity && s.sub >= 1 && s.sub <= 3) {
    (s.sub == 1 ? identity_.vendor_id : s.sub == 2 ? identity_.product_code : identity_.revision) = value;
  } else if (s.index == object::kSoftwarePositionLimit) {
    (s.sub == 1 ? identity_.position_min_mdeg : identity_.position_max_mdeg) = signed_value;
  } else if (s.index == object::kExtendedStatus) {
    identity_.extended_status = static_cast<std::int16_t>(value & 0xFFU);
  }
  switch (s.kind) {
    case SdoStep::Kind::Write:
    case SdoStep::Kind::Record: return true;
    case SdoStep::Kind::Expect: return (value & s.mask) == s.value;
    case SdoStep::Kind::AtMost: return signed_value <= bound;
    case SdoStep::Kind::AtLeast: return signed_value >= bound;
  }
  return false;
}

void CanopenJoint::advance_config(Nanoseconds now) noexcept {
  if (retry_pending_) {
    if (now >= retry_at_) start_step(now);
    return;
  }
  const SdoStep& s = steps_[step_];
  switch (sdo_.state()) {
    case SdoClient::State::Idle:
    case SdoClient::State::Busy:
      return;
    case SdoClient::State::Failed:
      if (sdo_.result().error() == Error::Aborted && s.optional &&
          (sdo_.abort_code() == sdo_abort::kNoObject || sdo_.abort_code() == sdo_abort::kNoSubindex)) {
        break;
      }
      if (sdo_.result().error() == Error::Timeout && sdo_attempts_ < config_.sdo_retries) {
        ++sdo_attempts_;
        start_step(now);
        return;
      }
      if (sdo_.result().error() == Error::Timeout) {
        fault(JointFault::SdoTimeout, sdo_abort::kTimeout);
      } else if (sdo_.result().error() == Error::Aborted) {
        fault(JointFault::SdoAbort, sdo_.abort_code());
      } else {
        fault(JointFault::SendFailed, sdo_.abort_code());
      }
      return;
    case SdoClient::State::Done:
      if (step_passes(s, sdo_.value())) break;
      if (s.index == object::kModesOfOperationDisplay && now + config_.mode_poll_period <= mode_deadline_) {
        retry_pending_ = true;  // the module switches in its own time: poll again
        retry_at_ = now + config_.mode_poll_period;
        return;
      }
      fault(JointFault::ConfigMismatch, (static_cast<std::uint32_t>(s.index) << 8) | s.sub);
      return;
  }
  sdo_attempts_ = 0;
  ++step_;
  start_step(now);
}

void CanopenJoint::finish_config(Nanoseconds now) noexcept {
  (void)send(nmt_frame(NmtCommand::Start, config_.node_id));
  if (phase_ == JointPhase::Fault) return;
  nmt_started_ = true;
  last_cw_ = controlword::kShutdown;  // written by the last configuration step
  phase_ = JointPhase::Starting;
  starting_cycles_ = 0;
  if (config_.node_heartbeat.count() > 0) heartbeat_.arm(now);
}

void CanopenJoint::update(Nanoseconds now) noexcept {
  switch (phase_) {
    case JointPhase::Booting:
      if (now > boot_deadline_) fault(JointFault::BootTimeout, emcy_code::kHeartbeat);
      return;
    case JointPhase::Configuring:
      sdo_.update(now);
      advance_config(now);
      return;
    case JointPhase::Starting:
    case JointPhase::Enabled:
    case JointPhase::Disabled:
    case JointPhase::QuickStop:
      if (heartbeat_.expired(now)) fault(JointFault::HeartbeatTimeout, emcy_code::kHeartbeat);
      return;
    case JointPhase::Idle:
    case JointPhase::Fault:
      return;
  }
}

Status CanopenJoint::exchange(double period_s) noexcept {
  if (!nmt_started_ || bus_ == nullptr) return {};
  if (awaiting_tpdo_) {
    if ((received_ & (kTpdo1Bit | kTpdo3Bit)) == (kTpdo1Bit | kTpdo3Bit)) {
      misses_ = 0;
      fresh_ = true;
    } else {
      ++misses_;
      fresh_ = false;
      if (misses_ >= config_.stale_limit) fault(JointFault::PdoTimeout, emcy_code::kRpdoTimeout);
    }
  }
  received_ = 0;
  awaiting_tpdo_ = false;

  const Cia402State state = have_statusword_ ? decode_statusword(statusword_) : Cia402State::NotReadyToSwitchOn;
  const bool mode_ok = mode_display_ == static_cast<std::int8_t>(config_.mode);
  const bool ip = config_.mode == OperationMode::InterpolatedPosition;
  const bool csp = config_.mode == OperationMode::CyclicSyncPosition;
  // Bit 12 is "ip mode active" in ip and "drive follows the command value" in csp: without it
  // the drive does not use the position target.
  const bool following = (statusword_ & (ip ? statusword::kIpModeActive : statusword::kCspFollowsTarget)) != 0;
  const bool remote = (statusword_ & statusword::kRemote) != 0;
  // Operation Enabled with the mode's bits (0x1F in ip, 0x7F in vl): without them the drive
  // is enabled but ignores its set-points.
  const auto run_cw = static_cast<std::uint16_t>(controlword::kEnableOperation | mode_controlword_bits(config_.mode) |
                                                 (halt_ ? controlword::kHalt : 0U));
  std::uint16_t cw = controlword::kQuickStop;
  switch (phase_) {
    case JointPhase::Starting:
      if (state == Cia402State::OperationEnabled && mode_ok && fresh_) {
        if (!remote) {
          fault(JointFault::NotRemote, emcy_code::kGeneric);
          break;
        }
        cw = run_cw;
        // In ip and csp, set-points start once the drive reports bit 12 (ip mode active, or
        // following the target position).
        if ((!ip && !csp) || following) {
          phase_ = JointPhase::Enabled;
          vl_target_ = 0;  // setpoints start only after Operation Enabled is confirmed
          ip_velocity_ = 0.0;
          ip_position_ = position_;
          break;
        }
        if (++starting_cycles_ > config_.enable_timeout_cycles) fault(JointFault::EnableTimeout, emcy_code::kGeneric);
        break;
      }
      if (++starting_cycles_ > config_.enable_timeout_cycles) {
        fault(JointFault::EnableTimeout, emcy_code::kGeneric);
        break;
      }
      // Without a fresh statusword this exchange the last command stands: stepping "toward
      // enabled" from a stale state would drop an enabled drive's ip bit (0x1F -> 0x0F; seen
      // in the VM when one TPDO came late during the start-up).
      cw = have_statusword_ && fresh_ ? controlword_toward_enabled(state, last_cw_) : last_cw_;
      if (cw == controlword::kEnableOperation && !mode_ok) cw = controlword::kSwitchOn;
      break;
    case JointPhase::Enabled:
      if (state != Cia402State::OperationEnabled) {
        const bool faulted = state == Cia402State::Fault || state == Cia402State::FaultReactionActive;
        fault(faulted ? JointFault::FaultBit : JointFault::StateLost,
              last_emcy_.error_code != 0 ? last_emcy_.error_code : emcy_code::kGeneric);
        break;
      }
      if (!remote) {
        fault(JointFault::NotRemote, emcy_code::kGeneric);
        break;
      }
      if ((statusword_ & statusword::kInternalLimit) != 0) {
        fault(JointFault::InternalLimit, emcy_code::kPositionLimit);
        break;
      }
      if ((ip || csp) && !halt_ && !following) {
        fault(JointFault::StateLost, emcy_code::kGeneric);  // the drive stopped following its targets
        break;
      }
      if (csp && (statusword_ & statusword::kCspFollowingError) != 0) {
        fault(JointFault::FollowingError, last_emcy_.error_code != 0 ? last_emcy_.error_code : emcy_code::kFollowingError);
        break;
      }
      cw = run_cw;
      break;
    case JointPhase::Disabled:
      cw = controlword::kShutdown;
      break;
    case JointPhase::Idle:
    case JointPhase::Booting:
    case JointPhase::Configuring:
    case JointPhase::QuickStop:
    case JointPhase::Fault:
      break;
  }

  const bool moving = phase_ == JointPhase::Enabled && !halt_;
  std::int16_t vl = 0;
  if (moving) {
    vl = vl_target_;
    const double next = ip_position_ + ip_velocity_ * period_s;
    constexpr double kMax = std::numeric_limits<std::int32_t>::max();
    constexpr double kMin = std::numeric_limits<std::int32_t>::min();
    if (std::isfinite(next) && next < kMax && next > kMin) ip_position_ = next;
  } else {
    ip_position_ = position_;
  }
  ip_target_ = static_cast<std::int32_t>(std::lround(ip_position_));
  // No set-point the master does not know: until the drive's first position (TPDO3) of this
  // session has arrived, no RPDO goes out (the drive waits in its state, and the ip target
  // sent before 'ip mode active' is always the drive's own position; the same in csp).
  if (!have_position_) return {};
  CanFrame f = make_frame(kRpdo1Base + config_.node_id, layout_.rpdo_length);
  const auto at = [&](std::int8_t offset) { return &f.data[static_cast<std::size_t>(offset)]; };
  put_u16(at(layout_.controlword), cw);
  if (layout_.vl_target >= 0) put_u16(at(layout_.vl_target), static_cast<std::uint16_t>(vl));
  if (layout_.position_target >= 0) put_u32(at(layout_.position_target), static_cast<std::uint32_t>(ip_target_));
  last_cw_ = cw;
  return send(f);
}

}  // namespace spb::hal::canopen
