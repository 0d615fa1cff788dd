#pragma once
// The SocketCAN wire format, decoded without a socket: struct can_frame / canfd_frame bytes to
// and from hal::CanFrame, error frames to bus state, kernel receive filters, receive
// timestamps on the monotonic clock and the bounded transmit backlog. Platform-free (no Linux
// header), so it is unit-tested and fuzzed on any host; socket_can_bus.cpp checks every
// constant below against the kernel headers at compile time. All calls are real-time safe.

#include <array>
#include <cstddef>
#include <cstdint>

#include "spb/hal/can_bus.hpp"
#include "spb/result.hpp"

namespace spb::port::linux_ {

/// Constants of linux/can.h and linux/can/error.h (the kernel's user-space ABI).
namespace wire {
inline constexpr std::uint32_t kEffFlag = 0x80000000U;  ///< CAN_EFF_FLAG: 29-bit identifier
inline constexpr std::uint32_t kRtrFlag = 0x40000000U;  ///< CAN_RTR_FLAG: remote request
inline constexpr std::uint32_t kErrFlag = 0x20000000U;  ///< CAN_ERR_FLAG: error frame
inline constexpr std::uint32_t kSffMask = 0x000007FFU;  ///< CAN_SFF_MASK: 11-bit identifier
inline constexpr std::uint32_t kEffMask = 0x1FFFFFFFU;  ///< CAN_EFF_MASK: 29-bit identifier
inline constexpr std::uint32_t kErrMask = 0x1FFFFFFFU;  ///< CAN_ERR_MASK: all error classes
inline constexpr std::size_t kClassicMtu = 16;          ///< CAN_MTU: sizeof(struct can_frame)
inline constexpr std::size_t kFdMtu = 72;               ///< CANFD_MTU: sizeof(struct canfd_frame)
inline constexpr std::size_t kDataOffset = 8;           ///< offsetof(can_frame, data)
inline constexpr std::uint8_t kFdBrs = 0x01;            ///< CANFD_BRS: bit-rate switch
inline constexpr std::uint8_t kFdEsi = 0x02;            ///< CANFD_ESI: error state indicator
inline constexpr std::uint8_t kFdFdf = 0x04;            ///< CANFD_FDF: FD frame (kernel >= 5.14)

inline constexpr std::uint32_t kErrTxTimeout = 0x001U;  ///< CAN_ERR_TX_TIMEOUT
inline constexpr std::uint32_t kErrLostArb = 0x002U;    ///< CAN_ERR_LOSTARB
inline constexpr std::uint32_t kErrCrtl = 0x004U;       ///< CAN_ERR_CRTL: data[1] has details
inline constexpr std::uint32_t kErrProt = 0x008U;       ///< CAN_ERR_PROT
inline constexpr std::uint32_t kErrTrx = 0x010U;        ///< CAN_ERR_TRX
inline constexpr std::uint32_t kErrAck = 0x020U;        ///< CAN_ERR_ACK
inline constexpr std::uint32_t kErrBusOff = 0x040U;     ///< CAN_ERR_BUSOFF
inline constexpr std::uint32_t kErrBusError = 0x080U;   ///< CAN_ERR_BUSERROR
inline constexpr std::uint32_t kErrRestarted = 0x100U;  ///< CAN_ERR_RESTARTED
inline constexpr std::uint32_t kErrCnt = 0x200U;        ///< CAN_ERR_CNT: data[6], data[7] valid

inline constexpr std::uint8_t kCrtlRxOverflow = 0x01;  ///< CAN_ERR_CRTL_RX_OVERFLOW
inline constexpr std::uint8_t kCrtlTxOverflow = 0x02;  ///< CAN_ERR_CRTL_TX_OVERFLOW
inline constexpr std::uint8_t kCrtlRxWarning = 0x04;   ///< CAN_ERR_CRTL_RX_WARNING
inline constexpr std::uint8_t kCrtlTxWarning = 0x08;   ///< CAN_ERR_CRTL_TX_WARNING
inline constexpr std::uint8_t kCrtlRxPassive = 0x10;   ///< CAN_ERR_CRTL_RX_PASSIVE
inline constexpr std::uint8_t kCrtlTxPassive = 0x20;   ///< CAN_ERR_CRTL_TX_PASSIVE
inline constexpr std::uint8_t kCrtlActive = 0x40;      ///< CAN_ERR_CRTL_ACTIVE
}  // namespace wire

/// Raw bytes of one struct can_frame (16) or struct canfd_frame (72), native byte order.
using WireBuffer = std::array<std::uint8_t, wire::kFdMtu>;

/// What a received wire buffer holds.
enum class WireKind : std::uint8_t {
  Data,   ///< a data or remote frame, decoded into a hal::CanFrame
  Error,  ///< an error frame (CAN_ERR_FLAG): decode it with decode_error_frame
};

/// True when `len` is a payload length a CAN FD frame can carry (0..8, 12, 16, 20, 24, 32,
/// 48, 64).
[[nodiscard]] bool valid_fd_length(std::uint8_t len) noexcept;

/// The kernel can_id (identifier plus EFF/RTR flags) of `frame`; assumes it passed
/// encode_frame's checks.
[[nodiscard]] std::uint32_t wire_can_id(const hal::CanFrame& frame) noexcept;

/// Writes `frame` in the kernel's layout into `out` and returns the number of bytes to write
/// (16, or 72 for FD). Errors: InvalidArgument (identifier out of range, length too long or
/// not an FD length, unknown flag bits, RTR with FD, BRS without FD), NotSupported (an FD
/// frame when `fd_enabled` is false).
Result<std::size_t> encode_frame(const hal::CanFrame& frame, bool fd_enabled,
                                 WireBuffer& out) noexcept;

/// Decodes `size` bytes read from a CAN_RAW socket. A data frame fills `frame` (timestamp
/// left 0); an error frame fills `frame.id` with the error classes and `frame.data` with the
/// error details. Errors: ProtocolError (size is neither 16 nor 72, length out of range,
/// identifier with bits above its format, RTR in an FD frame).
Result<WireKind> decode_frame(const std::uint8_t* bytes, std::size_t size,
                              hal::CanFrame& frame) noexcept;

/// One error frame, interpreted.
struct CanErrorReport {
  std::uint32_t classes = 0;       ///< error classes (wire::kErr* bits)
  std::uint8_t controller = 0;     ///< controller status bits (wire::kCrtl*), when kErrCrtl
  bool has_state = false;          ///< `state` is what the controller reported
  hal::BusState state = hal::BusState::ErrorActive;  ///< reported state, when has_state
  bool has_counters = false;       ///< tx/rx error counters are in the frame
  std::uint8_t tx_error_counter = 0;
  std::uint8_t rx_error_counter = 0;
  [[nodiscard]] bool bus_off() const noexcept { return (classes & wire::kErrBusOff) != 0; }
  [[nodiscard]] bool restarted() const noexcept { return (classes & wire::kErrRestarted) != 0; }
};

/// Interprets an error frame from decode_frame (`frame.id` classes, `frame.data` details).
/// Total: any input gives a report.
[[nodiscard]] CanErrorReport decode_error_frame(const hal::CanFrame& frame) noexcept;

/// What an error report did to the bus, for the owner to act on.
enum class BusEvent : std::uint8_t {
  None,        ///< no change that needs action
  EnteredBusOff,  ///< the controller went bus-off: queued frames are stale
  Restarted,   ///< the controller came back from bus-off: re-initialise the peers
};

/// Folds `report` into `status` (state, counters, bus-off and restart counts, controller
/// problems, controller overflows) and says whether the bus went off or came back. Bus-off
/// holds until a restart report; a restart always returns to ErrorActive.
BusEvent apply_error_report(const CanErrorReport& report, hal::BusStatus& status) noexcept;

/// Which frames of a filter's identifiers pass, by the remote-request bit.
enum class RtrMatch : std::uint8_t { Both, DataOnly, RemoteOnly };

/// One receive filter: a frame passes when its format is `extended`, (frame.id & mask) ==
/// (id & mask), and its RTR bit agrees with `rtr`.
struct CanFilter {
  std::uint32_t id = 0;    ///< identifier bits to match
  std::uint32_t mask = 0;  ///< which identifier bits must match (0: all of this format)
  bool extended = false;   ///< 29-bit (true) or 11-bit (false) identifiers
  RtrMatch rtr = RtrMatch::Both;
};

/// A filter in the kernel's form (struct can_filter): can_id and can_mask with EFF/RTR bits.
struct KernelFilter {
  std::uint32_t can_id = 0;
  std::uint32_t can_mask = 0;
};

/// The kernel filter that passes exactly what `filter` describes: CAN_EFF_FLAG is always in
/// the mask (so 11-bit and 29-bit identifiers never alias), CAN_RTR_FLAG unless rtr is Both.
/// Errors: InvalidArgument (id or mask wider than the format).
Result<KernelFilter> to_kernel_filter(const CanFilter& filter) noexcept;

/// The kernel's CAN_RAW match rule: (can_id & can_mask) == (filter.can_id & can_mask).
[[nodiscard]] bool kernel_filter_matches(const KernelFilter& filter, std::uint32_t can_id) noexcept;

/// True when `frame` passes `filter` as its documentation says.
[[nodiscard]] bool filter_accepts(const CanFilter& filter, const hal::CanFrame& frame) noexcept;

/// Receive time on the monotonic clock from a kernel software timestamp on the realtime
/// clock: the frame's age (realtime now - stamp, negative taken as 0) is subtracted from the
/// monotonic now, and the result is never before `previous` nor after `mono_now`, so a step
/// of the realtime clock cannot move receive times backwards or into the future.
[[nodiscard]] hal::Nanoseconds monotonic_receive_time(hal::Nanoseconds mono_now,
                                                      hal::Nanoseconds real_now,
                                                      hal::Nanoseconds real_stamp,
                                                      hal::Nanoseconds previous) noexcept;

/// Frames that could not be written yet (transmit queue full), oldest first, bounded. Two
/// kinds: a set-point (the default) is replaced (dropped) by a newer frame for the same
/// identifier, which goes to the back, and expires after the age limit; a command (`command`
/// true: an NMT or SDO request, say) is never replaced nor expired, since several commands
/// share an identifier (every CiA 301 NMT frame uses 0x000) and each must arrive. When full,
/// the oldest set-point is dropped, or the oldest command if there is none. Each operation
/// returns how many frames it dropped, so nothing is lost silently and no superseded (stale)
/// setpoint is ever handed out.
class TxBacklog {
 public:
  static constexpr std::size_t kCapacity = 16;  ///< frames held at most

  /// Appends `frame` queued at `now`; a set-point drops the older set-point of the same
  /// identifier and format; when full the oldest set-point (else command) is dropped. Returns
  /// the number dropped (0 or 1).
  std::uint32_t push(const hal::CanFrame& frame, hal::Nanoseconds now, bool command = false) noexcept;
  /// Drops set-points queued before `now - max_age` (commands stay). Returns the number dropped.
  std::uint32_t expire(hal::Nanoseconds now, hal::Nanoseconds max_age) noexcept;
  /// Drops everything (bus-off, close). Returns the number dropped.
  std::uint32_t clear() noexcept;
  /// The oldest frame; only when !empty().
  [[nodiscard]] const hal::CanFrame& front() const noexcept { return items_[0].frame; }
  /// Removes the oldest frame (it was written).
  void pop_front() noexcept;
  [[nodiscard]] bool empty() const noexcept { return size_ == 0; }
  [[nodiscard]] std::size_t size() const noexcept { return size_; }

 private:
  struct Item {
    hal::CanFrame frame;
    hal::Nanoseconds queued{0};
    bool command = false;
  };
  void erase(std::size_t index) noexcept;
  std::array<Item, kCapacity> items_{};
  std::size_t size_ = 0;
};

}  // namespace spb::port::linux_
