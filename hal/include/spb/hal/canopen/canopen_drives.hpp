#pragma once
// CanopenDrives: the HAL joint-drives interface implemented over CANopen CiA 301/402 for arms
// such as the Schunk LWA4 (PRL+ modules, node ids 3-9). The executive and the controller see
// only hal::JointDrives; this class runs the NMT/SDO start-up, the SYNC-driven PDO exchange
// at a divided rate, the heartbeats, and maps every bus or drive problem to the Fault state.

#include <algorithm>
#include <array>
#include <cmath>
#include <chrono>
#include <cstdint>

#include "spb/hal/can_bus.hpp"
#include "spb/hal/canopen/bus_load.hpp"
#include "spb/hal/canopen/canopen_joint.hpp"
#include "spb/hal/canopen/heartbeat.hpp"
#include "spb/hal/canopen/sync.hpp"
#include "spb/hal/canopen/units.hpp"
#include "spb/hal/joint_drives.hpp"

namespace spb::hal::canopen {

/// Configuration of a CanopenDrives group on one bus.
template <int Dofs>
struct CanopenConfig {
  std::array<std::uint8_t, static_cast<std::size_t>(Dofs)> node_ids{};     ///< joint i is node node_ids[i]
  JointConfig joint{};                           ///< shared joint settings (node_id ignored)
  Nanoseconds exchange_period{std::chrono::milliseconds{4}};  ///< SYNC period (> 0)
  std::chrono::milliseconds master_heartbeat{20};             ///< master producer period (0 = off)
  std::uint32_t bitrate = 1'000'000;             ///< bit/s, for the bus-load check
  double max_bus_load = 0.8;                     ///< refuse configurations above this worst case
  /// Joint i's position range in milli-degrees {min, max} that the drive's software limits
  /// must contain (JointConfig::required_min_mdeg); {0, 0} = not checked.
  std::array<std::array<std::int32_t, 2>, static_cast<std::size_t>(Dofs)> required_limits_mdeg{};
};

/// A default configuration for `Dofs` consecutive node ids from `first_node`.
template <int Dofs>
constexpr CanopenConfig<Dofs> consecutive_nodes(std::uint8_t first_node) noexcept {
  CanopenConfig<Dofs> c;
  for (int i = 0; i < Dofs; ++i) c.node_ids[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(first_node + i);
  return c;
}

/// The bus traffic of a configuration: its exchange period, nodes and the faster heartbeat.
template <int Dofs>
constexpr BusTraffic bus_traffic(const CanopenConfig<Dofs>& c) noexcept {
  BusTraffic t;
  t.bitrate = c.bitrate;
  t.cycle = c.exchange_period;
  t.nodes = static_cast<std::uint32_t>(Dofs);
  const Nanoseconds node_hb{c.joint.node_heartbeat};
  const Nanoseconds master_hb{c.master_heartbeat};
  t.heartbeat = node_hb.count() == 0 ? master_hb : master_hb.count() == 0 ? node_hb : std::min(node_hb, master_hb);
  return t;
}

/// The exchange period as a 0x60C2 value in milliseconds (index -3), 0 when it is not a whole
/// number of milliseconds from 1 to 255.
constexpr std::uint8_t interpolation_period_ms(Nanoseconds exchange_period) noexcept {
  constexpr std::int64_t kMs = 1'000'000;
  const std::int64_t ns = exchange_period.count();
  return ns > 0 && ns % kMs == 0 && ns / kMs <= 255 ? static_cast<std::uint8_t>(ns / kMs) : std::uint8_t{0};
}

/// Checks a configuration: node ids valid and distinct from each other and from the master,
/// the exchange period whole milliseconds (it is the drives' 0x60C2 interpolation period),
/// timing consistent, and the worst-case bus load under the limit. Errors: InvalidArgument
/// (index = offending joint or -1), CapacityExceeded (bus load).
template <int Dofs>
Status validate(const CanopenConfig<Dofs>& c) noexcept {
  if (interpolation_period_ms(c.exchange_period) == 0 || c.master_heartbeat.count() < 0) return Error::InvalidArgument;
  if (c.joint.master_heartbeat_timeout.count() > 0 &&
      (c.master_heartbeat.count() == 0 || c.joint.master_heartbeat_timeout <= c.master_heartbeat)) {
    return Error::InvalidArgument;
  }
  for (int i = 0; i < Dofs; ++i) {
    const std::uint8_t id = c.node_ids[static_cast<std::size_t>(i)];
    if (!valid_node_id(id) || id == c.joint.master_node_id) return Status(Error::InvalidArgument, i);
    for (int j = 0; j < i; ++j) {
      if (c.node_ids[static_cast<std::size_t>(j)] == id) return Status(Error::InvalidArgument, i);
    }
  }
  const Result<BusLoad> load = check_bus_load(bus_traffic(c), c.max_bus_load);
  if (!load.ok()) return load.status();
  return {};
}

/// Counters the group keeps for diagnostics.
struct CanopenDiagnostics {
  std::uint32_t clamped_commands = 0;  ///< velocity commands with at least one vl clamp
  std::uint32_t clamped_mask = 0;      ///< joints clamped in the last command (bit i = joint i)
  std::uint32_t syncs_sent = 0;
  std::uint32_t frames_received = 0;
  std::uint32_t frames_ignored = 0;    ///< frames no joint claimed
  std::uint32_t frames_deferred = 0;   ///< SYNC or heartbeat held back by a full transmit queue
};

/// Dofs CiA 402 joints on one CAN bus, commanded in velocity (vl, or integrated into position
/// targets in interpolated position or cyclic synchronous position).
/// update(now) runs the exchange: call it at the control rate (for example 1 kHz); the SYNC
/// and PDOs go out every exchange_period. Real-time safe; statically allocated.
template <int Dofs, class Scalar = double>
class CanopenDrives final : public JointDrives<Dofs, Scalar> {
 public:
  using Vector = typename JointDrives<Dofs, Scalar>::Vector;
  using Measurement = typename JointDrives<Dofs, Scalar>::Measurement;
  static constexpr int kMaxFramesPerUpdate = 256;  ///< receive budget of one update()

  /// Binds to `bus`. A configuration that validate() refuses makes every later call return
  /// that error (see configuration_status()).
  CanopenDrives(CanBus& bus, const CanopenConfig<Dofs>& config) noexcept
      : bus_(bus), config_(config), sync_(config.exchange_period),
        heartbeat_(config.joint.master_node_id, Nanoseconds{config.master_heartbeat}) {
    config_status_ = validate(config);
    for (int i = 0; i < Dofs && config_status_.ok(); ++i) {
      JointConfig jc = config.joint;
      jc.node_id = config.node_ids[static_cast<std::size_t>(i)];
      jc.interpolation_period_ms = interpolation_period_ms(config.exchange_period);
      jc.required_min_mdeg = config.required_limits_mdeg[static_cast<std::size_t>(i)][0];
      jc.required_max_mdeg = config.required_limits_mdeg[static_cast<std::size_t>(i)][1];
      const Status s = joints_[static_cast<std::size_t>(i)].bind(bus, jc);
      if (!s.ok()) config_status_ = Status(s.error(), i);
    }
  }

  /// Ok, or why the configuration was refused.
  [[nodiscard]] Status configuration_status() const noexcept { return config_status_; }
  /// Joint `i` (diagnostics: phase, fault cause, statusword...).
  [[nodiscard]] const CanopenJoint& joint(int i) const noexcept { return joints_[static_cast<std::size_t>(i)]; }
  /// Counters.
  [[nodiscard]] const CanopenDiagnostics& diagnostics() const noexcept { return diagnostics_; }
  /// Sets or clears the CiA 402 halt bit on every joint (drives hold zero velocity, stay enabled).
  void set_halt(bool halt) noexcept {
    for (CanopenJoint& j : joints_) j.set_halt(halt);
  }
  /// Sends every joint to the Quick Stop safe state (the group then reports Disabled).
  void quick_stop() noexcept {
    for (CanopenJoint& j : joints_) j.quick_stop();
    pending_init_ = false;
  }
  /// Ends the session, for example when the program exits: every joint is sent NMT Reset
  /// Communication (CanopenJoint::release()) and the SYNC and heartbeat stop, so the drives
  /// do not register the master's silence as a heartbeat loss. Their CiA 402 state stays:
  /// call it once disable() or quick_stop() has reached them (an exchange later). A latched
  /// fault stays reported; enable() re-initialises every drive. Returns the first send error
  /// (those drives keep consuming the heartbeat and stop on the master's silence).
  Status release() noexcept {
    if (!config_status_.ok()) return config_status_;
    pending_init_ = false;
    released_ = true;
    Status first;
    for (int i = 0; i < Dofs; ++i) {
      const Status s = joints_[static_cast<std::size_t>(i)].release();
      if (first.ok() && !s.ok()) first = Status(s.error(), i);
    }
    return first;
  }

 private:
  Status do_update(Nanoseconds now) noexcept override {
    if (!config_status_.ok()) return config_status_;
    last_now_ = now;
    (void)bus_.flush();  // frames a full txqueue held back leave now, not at the next send
    // Receive even while bus-off: the controller's restart arrives as a frame too.
    bool went_bus_off = false;
    for (int n = 0; n < kMaxFramesPerUpdate; ++n) {
      CanFrame f;
      const Result<bool> r = bus_.receive(f);
      if (!r.ok()) {
        if (r.error() != Error::BusOff) return r.status();
        went_bus_off = true;
        continue;
      }
      if (!r.value()) break;
      ++diagnostics_.frames_received;
      bool claimed = false;
      for (CanopenJoint& j : joints_) claimed = j.handle(f, now) || claimed;
      if (!claimed) ++diagnostics_.frames_ignored;
    }
    if (released_) return {};
    if (went_bus_off || bus_.status().state == BusState::BusOff) return bus_off();
    if (pending_init_) {
      pending_init_ = false;
      sync_.restart();
      for (CanopenJoint& j : joints_) {
        const Status s = j.initialise(now);
        if (s.error() == Error::BusOff && !s.ok()) return bus_off();
      }
    }
    for (CanopenJoint& j : joints_) j.update(now);
    propagate_faults();
    if (heartbeat_.due(now)) {
      const Status s = bus_.send(heartbeat_.frame(NmtState::Operational));
      if (!s.ok() && s.error() == Error::BusOff) return bus_off();
      if (!s.ok() && s.error() == Error::WouldBlock) ++diagnostics_.frames_deferred;
    }
    if (sync_.due(now)) {
      const double period_s = static_cast<double>(config_.exchange_period.count()) * 1e-9;
      for (CanopenJoint& j : joints_) {
        const Status s = j.exchange(period_s);
        if (!s.ok() && s.error() == Error::BusOff) return bus_off();
      }
      propagate_faults();
      const Status s = bus_.send(SyncProducer::frame());
      if (!s.ok() && s.error() == Error::WouldBlock) {
        ++diagnostics_.frames_deferred;  // held back by a full transmit queue, not lost
      } else if (!s.ok()) {
        if (s.error() == Error::BusOff) return bus_off();
        return s;
      }
      ++diagnostics_.syncs_sent;
      for (CanopenJoint& j : joints_) j.sync_sent();
    }
    return {};
  }

  Status do_enable() noexcept override {
    if (!config_status_.ok()) return config_status_;
    released_ = false;
    bool all_disabled = true;
    for (const CanopenJoint& j : joints_) {
      all_disabled = all_disabled && (j.phase() == JointPhase::Disabled || j.phase() == JointPhase::Enabled);
    }
    if (all_disabled) {
      for (CanopenJoint& j : joints_) j.enable();
    } else {
      pending_init_ = true;  // first start, or recovery: re-initialise every drive
      fault_joint_ = -1;
      fault_code_ = 0;
      bus_fault_ = false;
    }
    return {};
  }

  void do_disable() noexcept override {
    pending_init_ = false;
    for (CanopenJoint& j : joints_) j.disable();
  }

  Measurement do_read() const noexcept override {
    Measurement m;
    m.valid = config_status_.ok();
    m.stamp = last_now_;
    for (int i = 0; i < Dofs; ++i) {
      const CanopenJoint& j = joints_[static_cast<std::size_t>(i)];
      m.position(i) = millidegrees_to_rad<Scalar>(j.position_mdeg());
      m.velocity(i) = millidegrees_to_rad<Scalar>(j.velocity_mdeg_s());
      const JointPhase p = j.phase();
      m.valid = m.valid && j.fresh() &&
                (p == JointPhase::Starting || p == JointPhase::Enabled || p == JointPhase::Disabled ||
                 p == JointPhase::QuickStop);
      if (j.stamp() < m.stamp) m.stamp = j.stamp();
    }
    return m;
  }

  Status do_command_velocity(const Vector& velocity) noexcept override {
    if (!config_status_.ok()) return config_status_;
    for (int i = 0; i < Dofs; ++i) {
      if (!std::isfinite(velocity(i))) return Status(Error::NonFinite, i);
    }
    const DriveState state = do_status().state;
    if (state == DriveState::Fault) return Status(Error::DriveFault, fault_joint_);
    if (state != DriveState::Enabled) return Error::InvalidArgument;
    std::uint32_t clamped = 0;
    for (int i = 0; i < Dofs; ++i) {
      const Result<Scaled<std::int16_t>> vl = velocity_to_vl(velocity(i));
      if (!vl.ok()) return Status(vl.error(), i);
      if (vl.value().clamped) clamped |= 1U << i;
      const double mdeg_s = static_cast<double>(velocity(i)) * kMilliDegreesPerRadian<double>;
      joints_[static_cast<std::size_t>(i)].set_velocity(vl.value().value, mdeg_s);
    }
    diagnostics_.clamped_mask = clamped;
    if (clamped != 0) ++diagnostics_.clamped_commands;
    return {};
  }

  DriveStatus do_status() const noexcept override {
    DriveStatus s;
    if (!config_status_.ok()) {
      s.state = DriveState::Fault;
      return s;
    }
    bool all_enabled = true;
    bool any_enabling = pending_init_;
    for (const CanopenJoint& j : joints_) {
      const JointPhase p = j.phase();
      if (p == JointPhase::Fault) {
        s.state = DriveState::Fault;
        s.fault_joint = fault_joint_;
        s.fault_code = fault_code_;
        return s;
      }
      all_enabled = all_enabled && p == JointPhase::Enabled;
      any_enabling = any_enabling || p == JointPhase::Booting || p == JointPhase::Configuring || p == JointPhase::Starting;
    }
    s.state = all_enabled ? DriveState::Enabled : any_enabling ? DriveState::Enabling : DriveState::Disabled;
    return s;
  }

  void propagate_faults() noexcept {
    if (fault_joint_ >= 0 || bus_fault_) return;
    for (int i = 0; i < Dofs; ++i) {
      const CanopenJoint& j = joints_[static_cast<std::size_t>(i)];
      if (j.phase() != JointPhase::Fault) continue;
      fault_joint_ = i;
      fault_code_ = j.fault_code();
      for (CanopenJoint& other : joints_) other.quick_stop();
      return;
    }
  }

  Status bus_off() noexcept {
    if (!bus_fault_ && fault_joint_ < 0) fault_code_ = emcy_code::kBusOffRecovered;
    bus_fault_ = true;
    pending_init_ = false;
    for (CanopenJoint& j : joints_) j.fault(JointFault::BusOff, emcy_code::kBusOffRecovered);
    return Error::BusOff;
  }

  CanBus& bus_;
  CanopenConfig<Dofs> config_;
  Status config_status_{};
  SyncProducer sync_;
  HeartbeatProducer heartbeat_;
  std::array<CanopenJoint, static_cast<std::size_t>(Dofs)> joints_{};
  CanopenDiagnostics diagnostics_{};
  Nanoseconds last_now_{0};
  std::int32_t fault_joint_ = -1;
  std::uint32_t fault_code_ = 0;
  bool pending_init_ = false;
  bool bus_fault_ = false;
  bool released_ = false;  ///< release() ended the session: nothing is sent until enable()
};

}  // namespace spb::hal::canopen
