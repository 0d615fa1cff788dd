#pragma once
// A virtual arm of Schunk PRL+-like CiA 402 drives on a hal::CanBus, for testing the CANopen
// master without hardware: boot-up, heartbeat producer and consumer, an SDO server for the
// objects the master uses, PDO mapping with CiA 301 rules, the power state machine, vl and
// interpolated-position modes (and cyclic synchronous position when configured), position limits, the 0x200E set-point timeout, and motion
// integrated at each SYNC. As strict as CiA 402 and Schunk's DCF: no motion in ip without
// controlword bit 4 (statusword bit 12 reports it), none in vl without bits 4-6; each ip
// set-point is interpolated over the drive's own 0x60C2 period, so a period other than the
// SYNC's shows as lag; vl targets are scaled by 0x604C; a new mode shows in 0x6061 only after
// a delay; objects start from the DCF defaults (0x200E = 6, 0x60C2 = 8 ms, 0x604C = 1/6000)
// or from a state another tool left. Fault injection per node. Time is passed in.

#include <array>
#include <cstdint>

#include "spb/hal/can_bus.hpp"
#include "spb/hal/canopen/cia402.hpp"
#include "spb/hal/canopen/nmt.hpp"

namespace spb::port::sim {

/// Settings of a virtual arm.
struct VirtualPrlConfig {
  std::uint8_t first_node = 3;                 ///< node ids first_node .. first_node + nodes - 1
  int nodes = 7;                               ///< 1..VirtualPrlArm::kMaxNodes
  std::int32_t position_limit_mdeg = 180000;   ///< default software limits +-, milli-degrees
  std::int32_t max_velocity_mdeg_s = 100000;   ///< IP mode velocity cap, milli-degrees/s
  hal::Nanoseconds mode_delay{30'000'000};     ///< from writing 0x6060 to 0x6061 showing it
  /// Power on with what another tool left (ipa's LWA4D setup: 0x604C = 1/24000, 4x the
  /// shipped scaling; 0x60C2 = 10 ms, cob_robots PR #255; 0x200E = 100) instead of the DCF's.
  bool left_over = false;
  /// Support cyclic synchronous position (0x6502 bit 7, 0x6060 = 8 accepted, 0x607A mappable
  /// into RPDO1); without it the node refuses csp as the PRL+ does (0x6502 = 0x43).
  bool csp = false;
  /// 0x6065 following error window at power-on, milli-degrees (0xFFFFFFFF: monitoring off).
  std::uint32_t following_error_window_mdeg = 2000;
};

/// Why a node in csp faulted on its targets.
enum class CspFault : std::uint8_t {
  None,
  FollowingError,  ///< |target - actual| beyond 0x6065 after a SYNC (EMCY 0x8611, statusword bit 13)
  TargetJump,      ///< a target further from the last one than max velocity x 0x60C2 (EMCY 0x8400)
};

/// One PRL+-like drive. Driven by VirtualPrlArm.
class VirtualPrlNode {
 public:
  static constexpr int kMaxMapped = 8;
  static constexpr std::uint32_t kDeviceType = 0x0002'0192U;  ///< CiA 402 servo drive
  static constexpr std::uint32_t kSupportedModes = 0x43U;      ///< pp, vl, ip
  static constexpr std::uint32_t kCspModeBit = 0x80U;          ///< 0x6502 bit 7 when configured

  VirtualPrlNode() = default;
  VirtualPrlNode(const VirtualPrlNode&) = delete;
  VirtualPrlNode& operator=(const VirtualPrlNode&) = delete;

  /// Attaches to `bus` as node `id` with the limits, delays and power-on state of `config`.
  void attach(hal::CanBus& bus, std::uint8_t id, const VirtualPrlConfig& config) noexcept;
  /// Powers on at `now`: application and communication reset, boot-up message.
  void power_on(hal::Nanoseconds now) noexcept;
  /// Handles one frame received at `now` (NMT, SYNC, RPDO, SDO, heartbeats of the master).
  void handle(const hal::CanFrame& frame, hal::Nanoseconds now) noexcept;
  /// Timers: heartbeat producer, master-heartbeat consumer, sync timeout, quick-stop completion.
  void tick(hal::Nanoseconds now) noexcept;

  /// Fault injection: stop transmitting and ignore the bus (true) or come back (false).
  void set_silent(bool silent) noexcept { silent_ = silent; }
  /// Fault injection: reset the node (as NMT reset node), which sends a boot-up message.
  void reset(hal::Nanoseconds now) noexcept { power_on(now); }
  /// Fault injection: an EMCY with `code` and the drive enters Fault (0x603F shows `code`).
  void inject_emcy(std::uint16_t code) noexcept;
  /// Fault injection: the drive enters Fault without an EMCY (statusword bit 3; 0x603F 0x1000).
  void inject_fault_bit() noexcept;
  /// Fault injection: do not answer the next `syncs` SYNCs with TPDOs.
  void drop_tpdos(int syncs) noexcept { drop_tpdos_ = syncs; }
  /// Fault injection: send TPDO3 with `len` bytes (0 = the mapped length).
  void set_tpdo3_length(std::uint8_t len) noexcept { tpdo3_length_override_ = len; }
  /// Fault injection: abort every SDO request for `index` with 0x08000000 (0 = off).
  void abort_sdo_index(std::uint16_t index) noexcept { abort_sdo_index_ = index; }
  /// Fault injection: ignore SDO requests (the master times out).
  void set_sdo_mute(bool mute) noexcept { sdo_mute_ = mute; }
  /// Fault injection: the next answer naming `index` (an initiate response or an abort) goes
  /// out `delay` late, as from a stalled server after the master's timeout; `index` 0 = off.
  void delay_sdo_answer(std::uint16_t index, hal::Nanoseconds delay) noexcept {
    delay_sdo_index_ = index;
    delay_sdo_ = delay;
  }

  [[nodiscard]] std::uint8_t id() const noexcept { return id_; }
  [[nodiscard]] hal::canopen::NmtState nmt_state() const noexcept { return nmt_; }
  [[nodiscard]] hal::canopen::Cia402State drive_state() const noexcept { return state_; }
  [[nodiscard]] std::uint16_t statusword() const noexcept;
  [[nodiscard]] std::int8_t mode() const noexcept { return mode_; }
  /// Actual position and velocity, milli-degrees and milli-degrees/s.
  [[nodiscard]] double position_mdeg() const noexcept { return position_; }
  [[nodiscard]] double velocity_mdeg_s() const noexcept { return velocity_; }
  /// Sets the actual position (the absolute encoder), milli-degrees.
  void set_position_mdeg(double p) noexcept { position_ = p; }
  /// Consumer heartbeat entry 1 (0x1016:1) and producer time (0x1017), as configured.
  [[nodiscard]] std::uint32_t consumer_heartbeat() const noexcept { return consumer_[0]; }
  [[nodiscard]] std::uint16_t producer_heartbeat_ms() const noexcept { return heartbeat_ms_; }
  [[nodiscard]] std::uint8_t sync_timeout_factor() const noexcept { return sync_timeout_factor_; }
  /// Interpolation period 0x60C2 (value x 10^index s) in nanoseconds.
  [[nodiscard]] hal::Nanoseconds interpolation_period() const noexcept;
  /// vl dimension factor 0x604C, numerator and denominator.
  [[nodiscard]] std::int32_t vl_factor_numerator() const noexcept { return vl_numerator_; }
  [[nodiscard]] std::int32_t vl_factor_denominator() const noexcept { return vl_denominator_; }
  /// Last controlword received (RPDO or SDO).
  [[nodiscard]] std::uint16_t controlword() const noexcept { return controlword_; }
  /// True once the master's heartbeat was lost (the drive faulted with EMCY 0x8130).
  [[nodiscard]] bool master_heartbeat_lost() const noexcept { return master_lost_; }
  /// Number of sync-timeout quick stops.
  [[nodiscard]] int sync_timeouts() const noexcept { return sync_timeouts_; }
  /// csp: the last target position 0x607A received, the following error window 0x6065, and
  /// why the node faulted on its targets (None when it did not).
  [[nodiscard]] std::int32_t target_position() const noexcept { return csp_target_; }
  [[nodiscard]] std::uint32_t following_error_window() const noexcept { return following_window_; }
  [[nodiscard]] CspFault csp_fault() const noexcept { return csp_fault_; }
  /// Number of fault resets refused because no NMT start came after the fault (PRL+ quirk).
  [[nodiscard]] int refused_fault_resets() const noexcept { return refused_fault_resets_; }

 private:
  struct Pdo {
    std::uint32_t cob_id = 0;
    std::uint8_t type = 1;
    std::uint8_t count = 0;
    std::array<std::uint32_t, kMaxMapped> entries{};
  };

  void reset_communication() noexcept;
  void send(const hal::CanFrame& f) noexcept;
  void enter_fault(std::uint16_t emcy_code) noexcept;
  void on_nmt(hal::canopen::NmtCommand c, hal::Nanoseconds now) noexcept;
  void on_sync(hal::Nanoseconds now) noexcept;
  void on_rpdo(const hal::CanFrame& f) noexcept;
  void on_sdo(const hal::CanFrame& f) noexcept;
  void send_tpdo(const Pdo& pdo, std::uint8_t length_override) noexcept;
  void step_motion(double dt) noexcept;
  [[nodiscard]] bool csp_following() const noexcept;
  void check_csp_target() noexcept;
  void check_following_error() noexcept;
  [[nodiscard]] bool rpdo_mappable(std::uint32_t entry) const noexcept;
  std::uint32_t read_object(std::uint16_t index, std::uint8_t sub, std::uint32_t& value, std::uint8_t& size) const noexcept;
  std::uint32_t write_object(std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size) noexcept;
  std::uint32_t write_pdo(Pdo& pdo, bool receive, std::uint8_t sub, std::uint32_t value, bool mapping) noexcept;
  Pdo* pdo_for(std::uint16_t index, bool& receive, bool& mapping) noexcept;
  const Pdo* pdo_for(std::uint16_t index) const noexcept;
  void sdo_response(const hal::CanFrame& f) noexcept;

  hal::CanBus* bus_ = nullptr;
  std::uint8_t id_ = 0;
  bool powered_ = false;
  hal::canopen::NmtState nmt_ = hal::canopen::NmtState::BootUp;
  hal::canopen::Cia402State state_ = hal::canopen::Cia402State::SwitchOnDisabled;
  std::uint16_t controlword_ = 0;
  std::uint16_t applied_controlword_ = 0;
  std::int8_t mode_ = 2;            // active, shown in 0x6061
  std::int8_t mode_requested_ = 2;  // 0x6060
  hal::Nanoseconds mode_change_at_{0};
  hal::Nanoseconds mode_delay_{0};
  hal::Nanoseconds now_{0};
  hal::Nanoseconds last_setpoint_{0};
  bool left_over_ = false;
  std::uint8_t ip_period_value_ = 8;
  std::int8_t ip_period_index_ = -3;
  std::int16_t ip_sub_mode_ = 0;
  std::int32_t vl_numerator_ = 1;
  std::int32_t vl_denominator_ = 6000;
  std::int16_t vl_target_ = 0;
  std::int32_t ip_target_ = 0;
  bool csp_supported_ = false;
  std::int32_t csp_target_ = 0;
  double csp_reference_ = 0.0;  // the last target followed (the position when following began)
  bool csp_was_following_ = false;
  bool following_error_ = false;
  std::uint32_t following_window_ = 2000;
  std::uint32_t default_following_window_ = 2000;
  CspFault csp_fault_ = CspFault::None;
  double position_ = 0.0;
  double velocity_ = 0.0;
  bool at_limit_ = false;
  std::int32_t limit_min_ = -180000;
  std::int32_t limit_max_ = 180000;
  std::int32_t default_limit_ = 180000;
  std::int32_t max_velocity_ = 100000;
  std::uint8_t error_register_ = 0;
  std::uint16_t error_code_ = 0;  ///< 0x603F: the last fault's EMCY code (0x1000 generic without one), 0 after fault reset
  std::uint16_t heartbeat_ms_ = 0;
  std::array<std::uint32_t, 3> consumer_{};
  std::uint8_t sync_timeout_factor_ = 0;
  Pdo rpdo1_{};
  Pdo tpdo1_{};
  Pdo tpdo3_{};
  hal::Nanoseconds next_heartbeat_{0};
  hal::Nanoseconds last_master_heartbeat_{0};
  bool master_seen_ = false;
  bool master_lost_ = false;
  hal::Nanoseconds last_sync_{0};
  bool sync_seen_ = false;
  bool nmt_start_since_fault_ = true;
  int sync_timeouts_ = 0;
  int refused_fault_resets_ = 0;
  // SDO server: segmented upload of the device name.
  bool upload_active_ = false;
  bool upload_toggle_ = false;
  std::size_t upload_offset_ = 0;
  // Fault injection.
  bool silent_ = false;
  int drop_tpdos_ = 0;
  std::uint8_t tpdo3_length_override_ = 0;
  std::uint16_t abort_sdo_index_ = 0;
  bool sdo_mute_ = false;
  std::uint16_t delay_sdo_index_ = 0;
  hal::Nanoseconds delay_sdo_{0};
  bool held_sdo_pending_ = false;
  hal::Nanoseconds held_sdo_at_{0};
  hal::CanFrame held_sdo_{};
};

/// Up to kMaxNodes VirtualPrlNodes sharing one bus endpoint.
class VirtualPrlArm {
 public:
  static constexpr int kMaxNodes = 8;
  static constexpr int kMaxFramesPerUpdate = 512;

  /// Attaches the nodes to `bus`. Nodes beyond kMaxNodes are ignored (see nodes()).
  VirtualPrlArm(hal::CanBus& bus, const VirtualPrlConfig& config) noexcept;

  /// Powers every node on at `now` (each sends its boot-up message).
  void power_on(hal::Nanoseconds now) noexcept;
  /// Receives every pending frame, hands it to the nodes, then runs their timers. Returns
  /// false when the bus reported an error (bus-off) on receive.
  bool update(hal::Nanoseconds now) noexcept;
  /// Node `i` (0-based joint index).
  [[nodiscard]] VirtualPrlNode& node(int i) noexcept { return nodes_[static_cast<std::size_t>(i)]; }
  [[nodiscard]] const VirtualPrlNode& node(int i) const noexcept { return nodes_[static_cast<std::size_t>(i)]; }
  /// Number of nodes.
  [[nodiscard]] int nodes() const noexcept { return count_; }

 private:
  hal::CanBus& bus_;
  std::array<VirtualPrlNode, kMaxNodes> nodes_{};
  int count_ = 0;
};

}  // namespace spb::port::sim
