#pragma once
// A hal::CanBus for exact-frame tests of protocol code: records every frame sent, delivers
// frames the test queues, and can answer each sent frame through a responder callback (a
// scripted peer). Test-only: uses the heap.

#include <deque>
#include <functional>
#include <vector>

#include "spb/hal/can_bus.hpp"

namespace spb::test {

class ScriptedCanBus final : public hal::CanBus {
 public:
  using Responder = std::function<void(const hal::CanFrame& sent, ScriptedCanBus& bus)>;

  /// Queues `f` for the code under test to receive.
  void push(const hal::CanFrame& f) { inbox.push_back(f); }
  /// Frames sent since construction or the last clear().
  std::vector<hal::CanFrame> sent;
  /// Frames waiting to be received.
  std::deque<hal::CanFrame> inbox;
  /// Called after each successful send (may push replies).
  Responder responder;
  /// When true, send and receive fail with BusOff and status() reports BusOff.
  bool bus_off = false;

 private:
  Status do_send(const hal::CanFrame& f) noexcept override {
    if (bus_off) return Error::BusOff;
    sent.push_back(f);
    if (responder) responder(f, *this);
    return {};
  }
  Result<bool> do_receive(hal::CanFrame& f) noexcept override {
    if (bus_off) return Error::BusOff;
    if (inbox.empty()) return false;
    f = inbox.front();
    inbox.pop_front();
    return true;
  }
  hal::BusStatus do_status() const noexcept override {
    hal::BusStatus s;
    if (bus_off) s.state = hal::BusState::BusOff;
    return s;
  }
};

/// A frame with id `id` and the given payload bytes.
inline hal::CanFrame frame_of(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  hal::CanFrame f;
  f.id = id;
  f.len = static_cast<std::uint8_t>(bytes.size());
  std::size_t i = 0;
  for (std::uint8_t b : bytes) f.data[i++] = b;
  return f;
}

/// The payload of `f` as a vector, for readable comparisons.
inline std::vector<std::uint8_t> payload(const hal::CanFrame& f) {
  return {f.data.begin(), f.data.begin() + f.len};
}

}  // namespace spb::test
