#pragma once
// CiA 301 network management: NMT commands from the master, NMT states of a node, and the
// boot-up message a node sends when it enters pre-operational after (re)initialisation.

#include <cstdint>
#include <optional>

#include "spb/hal/canopen/protocol.hpp"

namespace spb::hal::canopen {

/// NMT command specifiers (first byte of a frame on COB-ID 0x000).
enum class NmtCommand : std::uint8_t {
  Start = 0x01,
  Stop = 0x02,
  EnterPreOperational = 0x80,
  ResetNode = 0x81,
  ResetCommunication = 0x82,
};

/// NMT states as reported in heartbeat and boot-up messages (byte 0 on 0x700 + id).
enum class NmtState : std::uint8_t {
  BootUp = 0x00,  ///< the boot-up message: node has just (re)initialised
  Stopped = 0x04,
  Operational = 0x05,
  PreOperational = 0x7F,
};

/// Lower-case name of an NMT state ("boot-up", "stopped", "operational", "pre-operational").
constexpr const char* to_string(NmtState s) noexcept {
  switch (s) {
    case NmtState::BootUp: return "boot-up";
    case NmtState::Stopped: return "stopped";
    case NmtState::Operational: return "operational";
    case NmtState::PreOperational: return "pre-operational";
  }
  return "unknown";
}

/// NMT frame addressed to `node` (0 = all nodes). Real-time safe.
constexpr CanFrame nmt_frame(NmtCommand command, std::uint8_t node) noexcept {
  CanFrame f = make_frame(kNmtCobId, 2);
  f.data[0] = static_cast<std::uint8_t>(command);
  f.data[1] = node;
  return f;
}

/// Decodes an NMT command frame: the command and target node, or nothing when `f` is not a
/// well-formed NMT frame. Real-time safe.
struct NmtRequest {
  NmtCommand command;
  std::uint8_t node;  ///< 0 = all nodes
};
constexpr std::optional<NmtRequest> parse_nmt(const CanFrame& f) noexcept {
  if (!is_classic_data(f) || f.id != kNmtCobId || f.len != 2) return std::nullopt;
  switch (f.data[0]) {
    case 0x01: case 0x02: case 0x80: case 0x81: case 0x82:
      return NmtRequest{static_cast<NmtCommand>(f.data[0]), f.data[1]};
    default:
      return std::nullopt;
  }
}

/// Heartbeat (or, with NmtState::BootUp, boot-up) frame of `node`. Real-time safe.
constexpr CanFrame heartbeat_frame(std::uint8_t node, NmtState state) noexcept {
  CanFrame f = make_frame(kHeartbeatBase + node, 1);
  f.data[0] = static_cast<std::uint8_t>(state);
  return f;
}

/// Decodes a heartbeat or boot-up frame: the sender's node id and state, or nothing when `f`
/// is not one (wrong id range, length or state byte; the toggle bit 7 is ignored). Real-time
/// safe.
struct HeartbeatMessage {
  std::uint8_t node;
  NmtState state;
};
constexpr std::optional<HeartbeatMessage> parse_heartbeat(const CanFrame& f) noexcept {
  if (!is_classic_data(f) || f.len != 1 || f.id <= kHeartbeatBase || f.id > kHeartbeatBase + kMaxNodeId) {
    return std::nullopt;
  }
  const auto node = static_cast<std::uint8_t>(f.id - kHeartbeatBase);
  switch (f.data[0] & 0x7FU) {
    case 0x00: return HeartbeatMessage{node, NmtState::BootUp};
    case 0x04: return HeartbeatMessage{node, NmtState::Stopped};
    case 0x05: return HeartbeatMessage{node, NmtState::Operational};
    case 0x7F: return HeartbeatMessage{node, NmtState::PreOperational};
    default: return std::nullopt;
  }
}

}  // namespace spb::hal::canopen
