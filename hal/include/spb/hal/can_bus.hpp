#pragma once
// CAN bus interface: classic CAN and optional CAN FD frames, non-blocking in both directions.

#include <array>
#include <cstdint>

#include "spb/hal/clock.hpp"
#include "spb/result.hpp"

namespace spb::hal {

/// One CAN or CAN FD data frame. `id` is the 11-bit or 29-bit identifier without flag bits.
struct CanFrame {
  static constexpr std::uint8_t kExtended = 1U << 0;  ///< 29-bit identifier
  static constexpr std::uint8_t kRtr = 1U << 1;       ///< remote transmission request
  static constexpr std::uint8_t kFd = 1U << 2;        ///< CAN FD frame (len up to 64)
  static constexpr std::uint8_t kBrs = 1U << 3;       ///< CAN FD bit-rate switch

  std::uint32_t id = 0;
  std::uint8_t flags = 0;
  std::uint8_t len = 0;  ///< payload bytes: 0..8 classic, 0..64 FD (FD lengths 12,16,20,24,32,48,64)
  std::array<std::uint8_t, 64> data{};
  Nanoseconds timestamp{0};  ///< receive time on the bus's clock (monotonic), 0 on transmit

  [[nodiscard]] constexpr bool extended() const noexcept { return (flags & kExtended) != 0; }
  [[nodiscard]] constexpr bool rtr() const noexcept { return (flags & kRtr) != 0; }
  [[nodiscard]] constexpr bool fd() const noexcept { return (flags & kFd) != 0; }
};

/// Fault confinement state of the controller (ISO 11898-1), worst first at the end.
enum class BusState : std::uint8_t { ErrorActive, ErrorWarning, ErrorPassive, BusOff };

/// Health of a bus, cumulative since open.
struct BusStatus {
  BusState state = BusState::ErrorActive;
  std::uint8_t tx_error_counter = 0;
  std::uint8_t rx_error_counter = 0;
  std::uint32_t rx_overflows = 0;         ///< frames lost in receive queues
  std::uint32_t tx_dropped = 0;           ///< frames not sent (queue full, stale after bus-off)
  std::uint32_t bus_off_count = 0;        ///< times the controller went bus-off
  std::uint32_t restart_count = 0;        ///< times it came back after bus-off
  std::uint32_t controller_problems = 0;  ///< controller problem reports (overflow, warnings)
};

/// A CAN bus endpoint. Both calls are non-blocking and real-time safe. Allocated statically
/// by the application; protected non-virtual destructor (see Clock).
class CanBus {
 public:
  CanBus(const CanBus&) = delete;
  CanBus& operator=(const CanBus&) = delete;

  /// Queues `frame` for transmission without blocking. Errors: WouldBlock (transmit queue
  /// full: the frame is not on the bus now; a port may defer it briefly as the newest frame
  /// for its id, never sending an older one after a newer, and counts it in tx_dropped if it
  /// is finally dropped), BusOff, InvalidArgument (bad id or length), IoError.
  Status send(const CanFrame& frame) noexcept { return do_send(frame); }
  /// Takes the next received frame if there is one: true and `frame` filled, or false when
  /// nothing is pending. Errors: BusOff, IoError.
  Result<bool> receive(CanFrame& frame) noexcept { return do_receive(frame); }
  /// Current state and counters.
  [[nodiscard]] BusStatus status() const noexcept { return do_status(); }
  /// Writes frames the port held back after a WouldBlock, oldest first; call it once per
  /// cycle so they leave before they go stale (a port without a backlog does nothing).
  /// Errors: WouldBlock (still full), BusOff, IoError.
  Status flush() noexcept { return do_flush(); }

 protected:
  CanBus() = default;
  ~CanBus() = default;

 private:
  virtual Status do_send(const CanFrame& frame) noexcept = 0;
  virtual Result<bool> do_receive(CanFrame& frame) noexcept = 0;
  virtual BusStatus do_status() const noexcept = 0;
  virtual Status do_flush() noexcept { return {}; }
};

}  // namespace spb::hal
