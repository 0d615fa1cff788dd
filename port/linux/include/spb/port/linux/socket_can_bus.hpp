#pragma once
// hal::CanBus on a Linux SocketCAN CAN_RAW socket (can0 on a controller, vcan0 for
// hardware-in-the-loop). Non-blocking both ways; error frames drive the bus state; the
// transmit queue never blocks the control loop and never sends a stale setpoint.

#include <array>
#include <cstddef>
#include <cstdint>

#include "spb/hal/can_bus.hpp"
#include "spb/port/linux/can_wire.hpp"
#include "spb/result.hpp"

namespace spb::port::linux_ {

/// How to open a SocketCanBus.
struct SocketCanConfig {
  static constexpr std::size_t kMaxFilters = 16;  ///< receive filters held at most

  const char* interface = "can0";  ///< network interface name (at most 15 characters)
  std::array<CanFilter, kMaxFilters> filters{};  ///< kernel receive filters (CAN_RAW_FILTER)
  std::size_t filter_count = 0;    ///< filters in use; 0 receives every data frame
  bool fd = false;                 ///< accept and send CAN FD frames (CAN_RAW_FD_FRAMES)
  bool confirm_transmit = false;   ///< count own frames coming back as confirmation
  std::uint32_t error_classes = wire::kErrMask;  ///< error frames to receive (CAN_RAW_ERR_FILTER)
  int receive_buffer_bytes = 0;    ///< SO_RCVBUF; 0 keeps the kernel default
  hal::Nanoseconds stale_after{2'000'000};  ///< a set-point not written by then is dropped
  /// Frames that are set-points (TxBacklog): held back, a newer one replaces an older one of
  /// the same identifier and one older than stale_after is dropped. By default the CiA 301
  /// SYNC (0x080) and PDOs (0x180-0x57F). Every other frame is a command that must arrive, in
  /// order: NMT (0x000, one identifier for every node), EMCY, SDO, boot-up and heartbeats.
  std::array<CanFilter, 6> setpoints{{{0x080, 0x7FF, false, RtrMatch::DataOnly},
                                      {0x180, 0x780, false, RtrMatch::DataOnly},
                                      {0x200, 0x600, false, RtrMatch::DataOnly},
                                      {0x400, 0x700, false, RtrMatch::DataOnly},
                                      {0x500, 0x780, false, RtrMatch::DataOnly}}};
  std::size_t setpoint_count = 5;  ///< filters in use in `setpoints`
  hal::Nanoseconds close_flush{100'000'000};  ///< close() keeps writing held-back frames this long
};

/// Counters beyond hal::BusStatus, cumulative since open.
struct SocketCanCounters {
  std::uint32_t tx_written = 0;      ///< frames the kernel accepted
  std::uint32_t tx_would_block = 0;  ///< writes refused with ENOBUFS or EAGAIN
  std::uint32_t tx_confirmed = 0;    ///< own frames seen back on the bus (confirm_transmit)
  std::uint32_t rx_frames = 0;       ///< data frames handed to the caller
  std::uint32_t rx_error_frames = 0; ///< error frames interpreted
  std::uint32_t rx_malformed = 0;    ///< frames that decode_frame rejected
};

/// A CAN_RAW socket bound to one interface. Not copyable; open() once, then send/receive
/// from one thread. Allocate statically; no heap. send(): a frame the kernel refuses (ENOBUFS,
/// EAGAIN: a full txqueue) is held in a TxBacklog and WouldBlock returned; a set-point is
/// replaced by a newer frame for the same identifier and dropped (counted in tx_dropped) when
/// older than stale_after (SocketCanConfig::setpoints); any other frame is a command and waits
/// its turn. Both are
/// dropped on overflow of the backlog or at bus-off; close() first writes what is held back. receive(): returns BusOff once
/// when an error frame says the controller went bus-off; send() then returns BusOff until a
/// restart error frame, after which status().restart_count has grown: re-initialise the peers.
/// Receive-queue drops (SO_RXQ_OVFL) are counted when the next frame is read.
class SocketCanBus final : public hal::CanBus {
 public:
  SocketCanBus() noexcept = default;
  ~SocketCanBus();

  /// Opens and binds the socket. Not real-time safe (system calls, once at start). Errors:
  /// NotSupported (kernel without SocketCAN or CAN_RAW, interface without CAN FD when fd is
  /// asked), NoSuchDevice (no such interface), DeviceDown (interface not up), InvalidArgument
  /// (name empty or too long, not a CAN interface, bad filter, already open), IoError.
  /// error_message() then says what failed in words.
  Status open(const SocketCanConfig& config) noexcept;
  /// Writes what the backlog holds for up to close_flush (so a last command such as an NMT
  /// reset reaches the bus), then closes the socket; frames still held are dropped and
  /// counted. Safe when not open. Not real-time safe (sleeps).
  void close() noexcept;
  /// Writes held-back frames until none is left or `budget` has passed, sleeping 1 ms
  /// while the transmit queue is full. Not real-time safe. Errors: as flush().
  Status drain(hal::Nanoseconds budget) noexcept;
  [[nodiscard]] bool is_open() const noexcept { return fd_ >= 0; }
  /// The socket descriptor, for poll()/epoll outside the real-time loop; -1 when closed.
  [[nodiscard]] int native_handle() const noexcept { return fd_; }

  /// Extra counters (written, refused, confirmed...).
  [[nodiscard]] const SocketCanCounters& counters() const noexcept { return counters_; }
  /// The most recent own frame seen back on the bus (confirm_transmit), timestamp included.
  [[nodiscard]] const hal::CanFrame& last_confirmed() const noexcept { return last_confirmed_; }
  /// Frames held back by a full transmit queue right now.
  [[nodiscard]] std::size_t pending() const noexcept { return backlog_.size(); }
  /// Human-readable reason of the last failure of open(), or "" (never null).
  [[nodiscard]] const char* error_message() const noexcept { return message_.data(); }

 private:
  Status do_send(const hal::CanFrame& frame) noexcept override;
  Result<bool> do_receive(hal::CanFrame& frame) noexcept override;
  hal::BusStatus do_status() const noexcept override { return status_; }
  // flush(): writes frames held back by a full transmit queue, oldest first, dropping
  // set-points older than stale_after. Called by send() too. Real-time safe. Errors:
  // WouldBlock (queue still full), BusOff, DeviceDown, IoError.
  Status do_flush() noexcept override;

  enum class WriteOutcome : std::uint8_t { Written, Full, Failed };
  WriteOutcome write_frame(const hal::CanFrame& frame, Status& failure) noexcept;
  Status fail_open(Error error, const char* format, ...) noexcept
      __attribute__((format(printf, 3, 4)));
  void drop(std::uint32_t count) noexcept { status_.tx_dropped += count; }

  int fd_ = -1;
  bool fd_frames_ = false;
  hal::Nanoseconds stale_after_{0};
  hal::Nanoseconds close_flush_{0};
  std::array<CanFilter, 6> setpoints_{};
  std::size_t setpoint_count_ = 0;
  std::uint32_t kernel_drops_ = 0;
  hal::Nanoseconds last_rx_{0};
  hal::BusStatus status_{};
  SocketCanCounters counters_{};
  hal::CanFrame last_confirmed_{};
  TxBacklog backlog_{};
  std::array<char, 192> message_{};
};

}  // namespace spb::port::linux_
