#pragma once
// CiA 301 SDO client (expedited and segmented upload/download) for configuring one node. Used
// only during configuration, never in the cyclic path. Non-blocking: start a transfer, feed
// the node's responses to handle(), call update(now) for the timeout, then read the outcome.

#include <array>
#include <cstddef>
#include <cstdint>

#include "spb/hal/can_bus.hpp"
#include "spb/hal/canopen/sdo_abort.hpp"
#include "spb/hal/clock.hpp"
#include "spb/result.hpp"

namespace spb::hal::canopen {

/// SDO abort frame from `cob_id` for `index`:`sub` with `code`. Real-time safe.
CanFrame sdo_abort_frame(std::uint32_t cob_id, std::uint16_t index, std::uint8_t sub, std::uint32_t code) noexcept;

/// Client side of the default SDO channel of one node (requests on 0x600 + id, responses on
/// 0x580 + id). One transfer at a time, at most kCapacity bytes. Real-time safe, no heap.
class SdoClient {
 public:
  static constexpr std::size_t kCapacity = 64;  ///< largest transfer, bytes

  /// Progress of the current transfer.
  enum class State : std::uint8_t { Idle, Busy, Done, Failed };

  SdoClient() = default;

  /// Binds the client to `bus` and node `node` (1..127) with a per-response `timeout`.
  /// Errors: InvalidArgument (node id or timeout out of range).
  Status bind(CanBus& bus, std::uint8_t node, Nanoseconds timeout) noexcept;

  /// Starts writing `len` bytes (1..kCapacity) to `index`:`sub`; expedited when len <= 4,
  /// segmented otherwise. Errors: WouldBlock (a transfer is in progress), InvalidArgument (not
  /// bound, len 0), CapacityExceeded, and the bus's send errors.
  Status download(std::uint16_t index, std::uint8_t sub, const std::uint8_t* data, std::size_t len,
                  Nanoseconds now) noexcept;
  /// Starts writing the low `size` bytes (1..4) of `value`, little-endian. Errors as download().
  Status download_value(std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size,
                        Nanoseconds now) noexcept;
  /// Starts reading `index`:`sub`. Errors: WouldBlock, InvalidArgument (not bound), bus errors.
  Status upload(std::uint16_t index, std::uint8_t sub, Nanoseconds now) noexcept;

  /// Offers a received frame; returns true when it was this node's SDO response (consumed).
  /// A malformed or unexpected response fails the transfer with ProtocolError and sends an
  /// abort, except the late answer to a request that timed out: CiA 301 SDO frames carry no
  /// transaction number, and a server that was slow still answers after the client's abort.
  /// So after a timeout, the next initiate response or abort that names the timed-out object
  /// while another object's transfer runs is consumed and ignored (once); a retry of the same
  /// object takes either answer, which say the same. Real-time safe.
  bool handle(const CanFrame& frame, Nanoseconds now) noexcept;
  /// Fails the transfer with Timeout (and sends abort 0x05040000) when the server has not
  /// answered within the timeout. Real-time safe.
  void update(Nanoseconds now) noexcept;
  /// Abandons any transfer (sending an abort if one was in progress) and returns to Idle.
  void cancel() noexcept;

  /// Current state.
  [[nodiscard]] State state() const noexcept { return state_; }
  /// Outcome: ok when Done; Timeout, Aborted (peer abort, see abort_code()), ProtocolError,
  /// CapacityExceeded or a bus error when Failed; WouldBlock while Busy.
  [[nodiscard]] Status result() const noexcept;
  /// Abort code sent or received by the failed transfer, 0 otherwise.
  [[nodiscard]] std::uint32_t abort_code() const noexcept { return abort_code_; }
  /// Bytes read by the last upload.
  [[nodiscard]] const std::uint8_t* data() const noexcept { return buffer_.data(); }
  /// Number of bytes read by the last upload.
  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  /// First up to 4 uploaded bytes as a little-endian unsigned value.
  [[nodiscard]] std::uint32_t value() const noexcept;
  /// Node id the client is bound to (0 when unbound).
  [[nodiscard]] std::uint8_t node() const noexcept { return node_; }

 private:
  enum class Op : std::uint8_t { None, DownloadInitiate, DownloadSegment, UploadInitiate, UploadSegment };

  bool send_request(const CanFrame& f, Nanoseconds now) noexcept;
  void send_next_segment(Nanoseconds now) noexcept;
  void fail(Error e, std::uint32_t abort_code, bool send_abort) noexcept;
  void finish() noexcept;
  void on_upload_initiate(const CanFrame& f, Nanoseconds now) noexcept;
  void on_upload_segment(const CanFrame& f, Nanoseconds now) noexcept;
  void on_download_initiate(const CanFrame& f, Nanoseconds now) noexcept;
  void on_download_segment(const CanFrame& f, Nanoseconds now) noexcept;

  CanBus* bus_ = nullptr;
  std::uint8_t node_ = 0;
  Nanoseconds timeout_{0};
  Nanoseconds deadline_{0};
  State state_ = State::Idle;
  Op op_ = Op::None;
  Error error_ = Error::InvalidArgument;
  std::uint32_t abort_code_ = 0;
  std::uint16_t index_ = 0;
  std::uint8_t sub_ = 0;
  // The object of the last request that timed out, whose answer may still come (see handle()).
  bool late_expected_ = false;
  std::uint16_t late_index_ = 0;
  std::uint8_t late_sub_ = 0;
  bool toggle_ = false;
  bool size_known_ = false;
  std::size_t expected_ = 0;
  std::size_t size_ = 0;
  std::size_t offset_ = 0;
  std::array<std::uint8_t, kCapacity> buffer_{};
};

}  // namespace spb::hal::canopen
