#pragma once
// Master-side driver of one CiA 402 joint on CANopen: NMT boot-up detection, the SDO
// configuration sequence (heartbeats, sync timeout, PDO mappings with read-back, mode
// selection confirmed by 0x6061), the controlword walk to Operation Enabled with the PRL+
// fault-reset quirk, cyclic RPDO/TPDO exchange, and every fault the master can detect.
// Time is passed in; no clock, no heap, no exceptions.

#include <array>
#include <chrono>
#include <cstdint>

#include "spb/hal/can_bus.hpp"
#include "spb/hal/canopen/cia402.hpp"
#include "spb/hal/canopen/emcy.hpp"
#include "spb/hal/canopen/heartbeat.hpp"
#include "spb/hal/canopen/sdo_client.hpp"

namespace spb::hal::canopen {

/// Why the master put a joint into Fault.
enum class JointFault : std::uint8_t {
  None,
  Emcy,              ///< the node sent an EMCY with a non-zero code
  FaultBit,          ///< the statusword reports Fault while enabled
  StateLost,         ///< the drive left Operation Enabled without a fault
  HeartbeatTimeout,  ///< the node's heartbeat stopped
  PdoTimeout,        ///< too many consecutive exchange cycles without both TPDOs
  PdoLength,         ///< a TPDO with the wrong length
  UnexpectedBoot,    ///< a boot-up message outside initialisation (node reset)
  BootTimeout,       ///< no boot-up message after NMT reset communication
  SdoTimeout,        ///< a configuration SDO was not answered
  SdoAbort,          ///< a configuration SDO was aborted (fault code = abort code)
  ConfigMismatch,    ///< read-back or 0x1000/0x6061 check returned an unexpected value
  EnableTimeout,     ///< Operation Enabled not reached in time
  BusOff,            ///< the bus went bus-off
  SendFailed,        ///< a frame to this node could not be queued
  NotRemote,         ///< statusword bit 9 (remote) clear: the drive ignores the CAN controlword
  InternalLimit,     ///< statusword bit 11 (internal limit active) while enabled
  NmtState,          ///< the node's heartbeats report it is no longer operational
  FollowingError,    ///< csp: statusword bit 13 (following error) while enabled
};

/// Short name of a fault cause (never null).
const char* to_string(JointFault f) noexcept;

/// Where a joint is in its life cycle.
enum class JointPhase : std::uint8_t {
  Idle,         ///< not initialised; sends nothing
  Booting,      ///< NMT reset communication sent, waiting for the boot-up message
  Configuring,  ///< SDO configuration sequence running (node pre-operational)
  Starting,     ///< NMT started, walking the controlword toward Operation Enabled
  Enabled,      ///< Operation Enabled; setpoints are sent
  Disabled,     ///< operational, controlword Shutdown (no torque)
  QuickStop,    ///< operational, controlword Quick Stop (the group's safe state)
  Fault,        ///< fault latched; controlword Quick Stop; needs re-initialisation
};

/// Short name of a phase (never null).
const char* to_string(JointPhase p) noexcept;

/// A PDO mapping (CiA 301 0x1600 / 0x1A00 ..): entries pdo_mapping_entry(index, sub, bits).
/// count 0 = the master's built-in mapping for the mode.
struct PdoMap {
  static constexpr std::size_t kMaxEntries = 8;
  std::uint8_t count = 0;
  std::array<std::uint32_t, kMaxEntries> entries{};
};

/// One extra object written at start-up (and read back): `size` bytes of `value`.
struct SdoWrite {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint8_t size = 0;  ///< 1, 2 or 4
  std::uint32_t value = 0;
};

/// Settings of one joint. Times are CANopen object values, so whole milliseconds.
/// Everything the run depends on is written or checked at start-up, the manufacturer and
/// profile area included: NMT reset communication restores only 0x1000-0x1FFF (CiA 301), so a
/// value another tool left in 0x200E, 0x604C, 0x60C0 or 0x60C2 would otherwise stay.
struct JointConfig {
  std::uint8_t node_id = 3;
  std::uint8_t master_node_id = 1;  ///< heartbeat id the node consumes (0x1016:1)
  OperationMode mode = OperationMode::Velocity;
  std::chrono::milliseconds boot_timeout{500};
  std::chrono::milliseconds sdo_timeout{50};
  /// A configuration SDO that times out is sent again this many times before SdoTimeout (a
  /// frame lost to a receive overrun; every configuration step can be repeated).
  std::uint8_t sdo_retries = 2;
  std::chrono::milliseconds node_heartbeat{20};            ///< node producer (0x1017); 0 = off
  std::chrono::milliseconds node_heartbeat_timeout{60};    ///< master consumer of the node
  std::chrono::milliseconds master_heartbeat_timeout{60};  ///< node consumer of the master (0x1016:1); 0 = off
  /// 0x200E: interpolator cycles (0x60C2 periods) the node may go without a new set-point
  /// before it quick-stops (>= 1; see README for how well this meaning is sourced).
  std::uint8_t sync_timeout_factor = 5;
  /// 0x60C2: interpolation period in ms (value, index -3), the exchange period: the drive
  /// interpolates each set-point over it (1..255; CanopenDrives sets it).
  std::uint8_t interpolation_period_ms = 4;
  /// 0x604C: vl dimension factor, numerator and denominator, as the PRL+ ships it (DCF
  /// default 1/6000), the scaling under which a vl target is milli-degrees/s. Written in vl.
  std::int32_t vl_factor_numerator = 1;
  std::int32_t vl_factor_denominator = 6000;
  /// 0x6065: following error window (milli-degrees), written and read back in csp when > 0;
  /// 0 leaves the drive's own value.
  std::uint32_t following_error_window_mdeg = 0;
  /// 0x6061 after writing 0x6060 is re-read every mode_poll_period until mode_timeout (a
  /// module may take its time; ros_canopen polls every 20 ms for up to 5 s).
  std::chrono::milliseconds mode_poll_period{20};
  std::chrono::milliseconds mode_timeout{5000};
  std::uint32_t vendor_id = 0;  ///< 0x1018:1 the node must report; 0 = any (read and kept)
  /// Position range (milli-degrees) the run uses; when min < max, the drive's software limits
  /// 0x607D must contain it, so that the drive never stops the joint inside the model's range.
  std::int32_t required_min_mdeg = 0;
  std::int32_t required_max_mdeg = 0;
  /// PDO mappings (count 0: built-in). RPDO1 may hold only what the master supplies (0x6040,
  /// 0x6042, 0x60C1:1 in ip, 0x607A in csp) and must hold the controlword and the mode's
  /// target; TPDO1 and TPDO3 (both non-empty) must hold 0x6041, 0x6061, 0x6064 and 0x606C once
  /// each, with their sizes (16, 8, 32, 32 bits); other TPDO entries are skipped. <= 64 bits.
  PdoMap rpdo1{};
  PdoMap tpdo1{};
  PdoMap tpdo3{};
  /// Extra objects written and read back before the PDO mapping (a configuration file's).
  static constexpr std::size_t kMaxExtraWrites = 8;
  std::array<SdoWrite, kMaxExtraWrites> extra_writes{};
  std::uint8_t extra_write_count = 0;
  std::uint8_t stale_limit = 3;           ///< consecutive cycles without TPDOs before Fault (>= 1)
  std::uint16_t enable_timeout_cycles = 100;  ///< exchange cycles allowed from NMT start to enabled
};

/// What a node reported about itself at start-up.
struct JointIdentity {
  std::uint32_t vendor_id = 0;       ///< 0x1018:1
  std::uint32_t product_code = 0;    ///< 0x1018:2
  std::uint32_t revision = 0;        ///< 0x1018:3 (the PRL+ firmware revision)
  std::int32_t position_min_mdeg = 0;  ///< 0x607D:1
  std::int32_t position_max_mdeg = 0;  ///< 0x607D:2
  std::int16_t extended_status = -1;   ///< Schunk 0x2050, -1 when the module has no such object
};

/// One SDO step of the configuration sequence: write a value, or read and compare.
struct SdoStep {
  enum class Kind : std::uint8_t {
    Write,    ///< download `value`
    Expect,   ///< upload; (read & mask) must equal value
    AtMost,   ///< upload; the INTEGER32 read must be <= value (signed)
    AtLeast,  ///< upload; the INTEGER32 read must be >= value (signed)
    Record,   ///< upload and keep (identity); with `optional`, a missing object is no error
  };
  Kind kind = Kind::Write;
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint8_t size = 0;    ///< bytes written (Write)
  std::uint32_t value = 0;  ///< written, or expected after masking
  std::uint32_t mask = 0xFFFF'FFFFU;
  bool optional = false;    ///< Record: an abort "object does not exist" skips the step
};

/// The configuration sequence for a node: device type, supported modes and identity
/// (0x1018, vendor checked when configured), software limits 0x607D against the required
/// range, Schunk's extended status 0x2050 where it exists, heartbeats, 0x200E, the
/// interpolation period 0x60C2 and sub-mode 0x60C0 (ip), the dimension factor 0x604C (vl) or
/// the following error window 0x6065 (csp, when configured) with read-back, the CiA 301 PDO
/// mapping sequence (disable, count 0, entries, count, transmission type, enable) with
/// read-back for RPDO1 (controlword, then 0x6042 and 0x60C1:1 in vl and ip, 0x607A in csp),
/// TPDO1 and TPDO3, mode selection
/// confirmed by 0x6061, and a final Shutdown controlword. Returns the number of steps the
/// sequence needs (only the first kMaxConfigSteps are written: more is a configuration error).
inline constexpr std::size_t kMaxConfigSteps = 128;
std::size_t build_config_sequence(const JointConfig& config, std::array<SdoStep, kMaxConfigSteps>& steps) noexcept;

/// The mappings a configuration uses: its own, or the built-in ones for its mode.
PdoMap effective_rpdo1(const JointConfig& config) noexcept;
PdoMap effective_tpdo1(const JointConfig& config) noexcept;
PdoMap effective_tpdo3(const JointConfig& config) noexcept;

/// Where the master's values sit in its PDOs (byte offsets, -1 = not mapped) and their lengths.
struct PdoLayout {
  std::uint8_t rpdo_length = 0;
  std::int8_t controlword = -1;
  std::int8_t vl_target = -1;
  std::int8_t position_target = -1;  ///< 0x60C1:1 in ip, 0x607A in csp
  std::uint8_t tpdo1_length = 0;
  std::uint8_t tpdo3_length = 0;
  /// Offsets of 0x6041, 0x6061, 0x6064 and 0x606C: in TPDO1 when < 8, in TPDO3 at value - 8.
  std::int8_t statusword = -1;
  std::int8_t mode_display = -1;
  std::int8_t position = -1;
  std::int8_t velocity = -1;
};

/// The layout of a configuration's mappings. Errors: InvalidArgument (an RPDO entry the master
/// cannot fill, a required object missing or mapped twice, a wrong size, over 64 bits).
Result<PdoLayout> pdo_layout(const JointConfig& config) noexcept;

/// Master side of one joint. Real-time safe: every call is bounded and allocation-free.
class CanopenJoint {
 public:
  CanopenJoint() = default;
  CanopenJoint(const CanopenJoint&) = delete;
  CanopenJoint& operator=(const CanopenJoint&) = delete;

  /// Binds to `bus` with `config`. Errors: InvalidArgument (node ids, timeouts, stale limit,
  /// PDO mappings: see pdo_layout), CapacityExceeded (over kMaxConfigSteps SDO steps).
  Status bind(CanBus& bus, const JointConfig& config) noexcept;

  /// Starts (re)initialisation at `now`: NMT reset communication, then boot-up, configuration,
  /// NMT start and the walk to Operation Enabled. Errors: the bus's send errors (the joint is
  /// then in Fault with SendFailed or BusOff).
  Status initialise(Nanoseconds now) noexcept;
  /// From Disabled: walk to Operation Enabled again without re-initialising.
  void enable() noexcept;
  /// Shutdown (no torque) when operational; abandons an initialisation. Fault stays latched.
  void disable() noexcept;
  /// Quick Stop (the group's safe state) when operational; abandons an initialisation.
  void quick_stop() noexcept;
  /// Hands the drive back at the end of a session: NMT Reset Communication returns its
  /// communication objects to their defaults (no heartbeat consumer, default PDOs), so the
  /// master's silence afterwards is no heartbeat loss, while its CiA 402 state (disabled,
  /// quick stop or fault) stays. The joint sends nothing more and goes Idle, or stays in
  /// Fault with its cause; initialise() starts again from scratch. Errors: the bus's send
  /// errors (not latched as a fault: the drive then stops on the master's silence).
  Status release() noexcept;
  /// Latches a fault with `cause` and `code` (kept if one is already latched).
  void fault(JointFault cause, std::uint32_t code) noexcept;

  /// Offers a received frame; true when it belonged to this node. Real-time safe.
  bool handle(const CanFrame& frame, Nanoseconds now) noexcept;
  /// Boot and heartbeat timeouts, SDO timeouts and configuration progress. Real-time safe.
  void update(Nanoseconds now) noexcept;
  /// One exchange cycle, called just before the SYNC: checks that both TPDOs of the previous
  /// cycle arrived, steps the controlword and sends the RPDO. `period_s` is the exchange
  /// period (s). Errors: the bus's send errors.
  Status exchange(double period_s) noexcept;
  /// Tells the joint the SYNC went out (its TPDOs are now expected).
  void sync_sent() noexcept { awaiting_tpdo_ = nmt_started_; }

  /// Velocity setpoint: the vl target (milli-degrees/s, already clamped) and, for
  /// interpolated position and csp, the unclamped velocity (milli-degrees/s) integrated each
  /// cycle into the position target.
  void set_velocity(std::int16_t vl_target, double mdeg_per_s) noexcept {
    vl_target_ = vl_target;
    ip_velocity_ = mdeg_per_s;
  }
  /// Sets or clears the controlword halt bit (8) while enabled.
  void set_halt(bool halt) noexcept { halt_ = halt; }

  [[nodiscard]] JointPhase phase() const noexcept { return phase_; }
  [[nodiscard]] JointFault fault_cause() const noexcept { return fault_cause_; }
  /// EMCY code, SDO abort code or a CiA 301 code (emcy_code::*) describing the fault.
  [[nodiscard]] std::uint32_t fault_code() const noexcept { return fault_code_; }
  [[nodiscard]] std::uint8_t node_id() const noexcept { return config_.node_id; }
  /// Actual position 0x6064 (milli-degrees) from the last TPDO3.
  [[nodiscard]] std::int32_t position_mdeg() const noexcept { return position_; }
  /// Actual velocity 0x606C (milli-degrees/s) from the last TPDO3.
  [[nodiscard]] std::int32_t velocity_mdeg_s() const noexcept { return velocity_; }
  /// Last statusword and mode display from TPDO1.
  [[nodiscard]] std::uint16_t statusword() const noexcept { return statusword_; }
  [[nodiscard]] std::int8_t mode_display() const noexcept { return mode_display_; }
  /// Last controlword sent.
  [[nodiscard]] std::uint16_t controlword() const noexcept { return last_cw_; }
  /// Last position target sent, 0x60C1:1 in ip or 0x607A in csp (milli-degrees).
  [[nodiscard]] std::int32_t ip_target() const noexcept { return ip_target_; }
  /// True when both TPDOs arrived in the last exchange cycle.
  [[nodiscard]] bool fresh() const noexcept { return fresh_; }
  /// When the last TPDO3 (position) arrived.
  [[nodiscard]] Nanoseconds stamp() const noexcept { return stamp_; }
  /// Last EMCY received from the node (code 0 when none).
  [[nodiscard]] const EmcyMessage& last_emcy() const noexcept { return last_emcy_; }
  /// Cycles in a row without both TPDOs.
  [[nodiscard]] std::uint32_t missed_cycles() const noexcept { return misses_; }
  /// Index of the configuration step running (or the number done).
  [[nodiscard]] std::size_t config_step() const noexcept { return step_; }
  /// What the node reported at start-up (identity, software limits, extended status).
  [[nodiscard]] const JointIdentity& identity() const noexcept { return identity_; }

 private:
  void leave_operation(JointPhase target) noexcept;
  // The node's communication is about to be reset (NMT Reset Communication): no SDO in
  // flight, no heartbeat or TPDO expected, no fresh measurement, not started.
  void forget_session() noexcept;
  void start_step(Nanoseconds now) noexcept;
  void advance_config(Nanoseconds now) noexcept;
  void finish_config(Nanoseconds now) noexcept;
  bool step_passes(const SdoStep& s, std::uint32_t value) noexcept;
  void on_tpdo1(const CanFrame& f) noexcept;
  void on_tpdo3(const CanFrame& f, Nanoseconds now) noexcept;
  void take_tpdo_values(const CanFrame& f, int base) noexcept;
  Status send(const CanFrame& f) noexcept;

  CanBus* bus_ = nullptr;
  JointConfig config_{};
  SdoClient sdo_{};
  HeartbeatConsumer heartbeat_{};
  std::array<SdoStep, kMaxConfigSteps> steps_{};
  PdoLayout layout_{};
  std::size_t step_count_ = 0;
  std::size_t step_ = 0;
  Nanoseconds mode_deadline_{0};
  std::uint8_t sdo_attempts_ = 0;
  Nanoseconds retry_at_{0};
  bool retry_pending_ = false;
  std::uint8_t nmt_mismatches_ = 0;
  JointIdentity identity_{};
  JointPhase phase_ = JointPhase::Idle;
  JointFault fault_cause_ = JointFault::None;
  std::uint32_t fault_code_ = 0;
  Nanoseconds boot_deadline_{0};
  bool nmt_started_ = false;
  bool awaiting_tpdo_ = false;
  bool fresh_ = false;
  bool have_statusword_ = false;
  bool have_position_ = false;  // a TPDO3 (position) arrived in this session
  bool halt_ = false;
  std::uint8_t received_ = 0;
  std::uint32_t misses_ = 0;
  std::uint32_t starting_cycles_ = 0;
  std::uint16_t statusword_ = 0;
  std::int8_t mode_display_ = 0;
  std::uint16_t last_cw_ = 0;
  std::int32_t position_ = 0;
  std::int32_t velocity_ = 0;
  Nanoseconds stamp_{0};
  std::int16_t vl_target_ = 0;
  double ip_velocity_ = 0.0;
  double ip_position_ = 0.0;
  std::int32_t ip_target_ = 0;
  EmcyMessage last_emcy_{};
};

}  // namespace spb::hal::canopen
