#pragma once
// An in-process CAN network: several endpoints, each a hal::CanBus, where a frame sent by one
// endpoint is delivered to every other endpoint, in order, with no loss unless a receive queue
// is full. Records every frame on the wire for exact-frame tests, and can be forced bus-off.
// No heap (large: allocate it statically or in a test fixture), no clock, no threads.

#include <array>
#include <cstddef>
#include <cstdint>

#include "spb/hal/can_bus.hpp"

namespace spb::port::sim {

/// The network. Endpoints are fixed members, so references to them stay valid.
class InProcessCanBus {
 public:
  static constexpr std::size_t kMaxEndpoints = 4;
  static constexpr std::size_t kQueueDepth = 512;  ///< per-endpoint receive queue, frames
  static constexpr std::size_t kLogDepth = 4096;   ///< frames kept in the wire log

  /// One node's connection to the network.
  class Endpoint final : public hal::CanBus {
   public:
    Endpoint() = default;

   private:
    friend class InProcessCanBus;
    Status do_send(const hal::CanFrame& frame) noexcept override;
    Result<bool> do_receive(hal::CanFrame& frame) noexcept override;
    hal::BusStatus do_status() const noexcept override;

    InProcessCanBus* network_ = nullptr;
    std::array<hal::CanFrame, kQueueDepth> queue_{};
    std::size_t head_ = 0;
    std::size_t count_ = 0;
    hal::BusStatus status_{};
  };

  InProcessCanBus() noexcept;
  InProcessCanBus(const InProcessCanBus&) = delete;
  InProcessCanBus& operator=(const InProcessCanBus&) = delete;

  /// Endpoint `i` (0..kMaxEndpoints-1; out-of-range indices give the last endpoint).
  [[nodiscard]] hal::CanBus& endpoint(std::size_t i) noexcept;
  /// Time stamped on delivered frames.
  void set_now(hal::Nanoseconds now) noexcept { now_ = now; }
  /// Forces every endpoint bus-off (sends and receives fail with BusOff) or back to active.
  void set_bus_off(bool off) noexcept;
  /// True while forced bus-off.
  [[nodiscard]] bool bus_off() const noexcept { return bus_off_; }

  /// Frames that went on the wire since the last clear_log() (the oldest are dropped beyond
  /// kLogDepth; see log_dropped()).
  [[nodiscard]] std::size_t log_size() const noexcept { return log_count_; }
  /// Logged frame `i` (0 = oldest kept); `i` must be < log_size().
  [[nodiscard]] const hal::CanFrame& logged(std::size_t i) const noexcept;
  /// Index of the endpoint that sent logged frame `i`.
  [[nodiscard]] std::size_t logged_sender(std::size_t i) const noexcept;
  /// Frames dropped from the log because it was full.
  [[nodiscard]] std::size_t log_dropped() const noexcept { return log_dropped_; }
  /// Empties the log.
  void clear_log() noexcept;

 private:
  Status transmit(const Endpoint& from, const hal::CanFrame& frame) noexcept;
  [[nodiscard]] std::size_t index_of(const Endpoint& e) const noexcept;

  std::array<Endpoint, kMaxEndpoints> endpoints_{};
  std::array<hal::CanFrame, kLogDepth> log_{};
  std::array<std::uint8_t, kLogDepth> log_sender_{};
  std::size_t log_head_ = 0;
  std::size_t log_count_ = 0;
  std::size_t log_dropped_ = 0;
  hal::Nanoseconds now_{0};
  bool bus_off_ = false;
};

/// True when `frame` is a valid classic or FD data frame for a CAN controller (identifier
/// width, length and flag combinations). Real-time safe.
bool valid_can_frame(const hal::CanFrame& frame) noexcept;

}  // namespace spb::port::sim
