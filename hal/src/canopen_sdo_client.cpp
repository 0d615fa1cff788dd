#include "spb/hal/canopen/sdo_client.hpp"

#include <algorithm>

#include "spb/hal/canopen/protocol.hpp"

namespace spb::hal::canopen {

namespace {

constexpr std::uint8_t kCcsDownloadSegment = 0x00;
constexpr std::uint8_t kCcsDownloadInitiate = 0x20;
constexpr std::uint8_t kCcsUploadInitiate = 0x40;
constexpr std::uint8_t kCcsUploadSegment = 0x60;
constexpr std::uint8_t kCsAbort = 0x80;

constexpr std::uint8_t kScsUploadSegment = 0x00;
constexpr std::uint8_t kScsDownloadSegment = 0x20;
constexpr std::uint8_t kScsUploadInitiate = 0x40;
constexpr std::uint8_t kScsDownloadInitiate = 0x60;

constexpr std::uint8_t kToggle = 0x10;

CanFrame request(std::uint8_t node, std::uint8_t command, std::uint16_t index, std::uint8_t sub) noexcept {
  CanFrame f = make_frame(kSdoRxBase + node, 8);
  f.data[0] = command;
  put_u16(&f.data[1], index);
  f.data[3] = sub;
  return f;
}

}  // namespace

CanFrame sdo_abort_frame(std::uint32_t cob_id, std::uint16_t index, std::uint8_t sub, std::uint32_t code) noexcept {
  CanFrame f = make_frame(cob_id, 8);
  f.data[0] = kCsAbort;
  put_u16(&f.data[1], index);
  f.data[3] = sub;
  put_u32(&f.data[4], code);
  return f;
}

Status SdoClient::bind(CanBus& bus, std::uint8_t node, Nanoseconds timeout) noexcept {
  if (!valid_node_id(node) || timeout.count() <= 0) return Error::InvalidArgument;
  bus_ = &bus;
  node_ = node;
  timeout_ = timeout;
  state_ = State::Idle;
  op_ = Op::None;
  late_expected_ = false;
  return {};
}

Status SdoClient::result() const noexcept {
  switch (state_) {
    case State::Done: return {};
    case State::Failed: return error_;
    case State::Busy: return Error::WouldBlock;
    case State::Idle: break;
  }
  return Error::InvalidArgument;
}

std::uint32_t SdoClient::value() const noexcept {
  std::uint32_t v = 0;
  const std::size_t n = std::min<std::size_t>(size_, 4);
  for (std::size_t i = 0; i < n; ++i) v |= static_cast<std::uint32_t>(buffer_[i]) << (8U * i);
  return v;
}

bool SdoClient::send_request(const CanFrame& f, Nanoseconds now) noexcept {
  const Status s = bus_->send(f);
  if (!s.ok() && s.error() != Error::WouldBlock) {  // WouldBlock: held back by the port, still sent
    fail(s.error(), 0, false);
    return false;
  }
  deadline_ = now + timeout_;
  return true;
}

void SdoClient::fail(Error e, std::uint32_t abort_code, bool send_abort) noexcept {
  if (send_abort && bus_ != nullptr) {
    (void)bus_->send(sdo_abort_frame(kSdoRxBase + node_, index_, sub_, abort_code));
  }
  state_ = State::Failed;
  op_ = Op::None;
  error_ = e;
  abort_code_ = abort_code;
}

void SdoClient::finish() noexcept {
  state_ = State::Done;
  op_ = Op::None;
}

void SdoClient::cancel() noexcept {
  if (state_ == State::Busy && bus_ != nullptr) {
    (void)bus_->send(sdo_abort_frame(kSdoRxBase + node_, index_, sub_, sdo_abort::kGeneral));
  }
  state_ = State::Idle;
  op_ = Op::None;
}

Status SdoClient::download(std::uint16_t index, std::uint8_t sub, const std::uint8_t* data, std::size_t len,
                           Nanoseconds now) noexcept {
  if (bus_ == nullptr || data == nullptr || len == 0) return Error::InvalidArgument;
  if (state_ == State::Busy) return Error::WouldBlock;
  if (len > kCapacity) return Error::CapacityExceeded;
  index_ = index;
  sub_ = sub;
  abort_code_ = 0;
  size_ = len;
  offset_ = 0;
  toggle_ = false;
  std::copy(data, data + len, buffer_.begin());
  state_ = State::Busy;
  CanFrame f;
  if (len <= 4) {
    const auto unused = static_cast<std::uint8_t>(4 - len);
    f = request(node_, static_cast<std::uint8_t>(kCcsDownloadInitiate | (unused << 2) | 0x03), index, sub);
    std::copy(data, data + len, f.data.begin() + 4);
  } else {
    f = request(node_, kCcsDownloadInitiate | 0x01, index, sub);
    put_u32(&f.data[4], static_cast<std::uint32_t>(len));
  }
  op_ = Op::DownloadInitiate;
  if (!send_request(f, now)) return result();
  return {};
}

Status SdoClient::download_value(std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size,
                                 Nanoseconds now) noexcept {
  if (size == 0 || size > 4) return Error::InvalidArgument;
  std::array<std::uint8_t, 4> bytes{};
  put_u32(bytes.data(), value);
  return download(index, sub, bytes.data(), size, now);
}

Status SdoClient::upload(std::uint16_t index, std::uint8_t sub, Nanoseconds now) noexcept {
  if (bus_ == nullptr) return Error::InvalidArgument;
  if (state_ == State::Busy) return Error::WouldBlock;
  index_ = index;
  sub_ = sub;
  abort_code_ = 0;
  size_ = 0;
  state_ = State::Busy;
  op_ = Op::UploadInitiate;
  if (!send_request(request(node_, kCcsUploadInitiate, index, sub), now)) return result();
  return {};
}

void SdoClient::update(Nanoseconds now) noexcept {
  if (state_ != State::Busy || now <= deadline_) return;
  if (op_ == Op::UploadInitiate || op_ == Op::DownloadInitiate) {
    late_expected_ = true;  // the server may still answer this one: see handle()
    late_index_ = index_;
    late_sub_ = sub_;
  }
  fail(Error::Timeout, sdo_abort::kTimeout, true);
}

bool SdoClient::handle(const CanFrame& f, Nanoseconds now) noexcept {
  if (bus_ == nullptr || f.id != kSdoTxBase + node_ || !is_classic_data(f)) return false;
  if (state_ != State::Busy) return true;  // a late or stray response: consumed, ignored
  if (f.len != 8) {
    fail(Error::ProtocolError, sdo_abort::kInvalidCommand, true);
    return true;
  }
  const std::uint8_t cs = f.data[0];
  const bool addressed = get_u16(&f.data[1]) == index_ && f.data[3] == sub_;
  const bool initiate_reply = (cs & 0xE0U) == kScsUploadInitiate || cs == kScsDownloadInitiate;
  if (late_expected_ && !addressed && (initiate_reply || cs == kCsAbort) && get_u16(&f.data[1]) == late_index_ &&
      f.data[3] == late_sub_) {
    late_expected_ = false;  // the late answer to the request that timed out: not this transfer's
    return true;
  }
  if (cs == kCsAbort) {
    fail(Error::Aborted, get_u32(&f.data[4]), false);
    return true;
  }
  switch (op_) {
    case Op::UploadInitiate:
      if ((cs & 0xE0U) == kScsUploadInitiate && addressed) {
        on_upload_initiate(f, now);
        return true;
      }
      break;
    case Op::UploadSegment:
      if ((cs & 0xE0U) == kScsUploadSegment) {
        on_upload_segment(f, now);
        return true;
      }
      break;
    case Op::DownloadInitiate:
      if (cs == kScsDownloadInitiate && addressed) {
        on_download_initiate(f, now);
        return true;
      }
      break;
    case Op::DownloadSegment:
      if ((cs & 0xE0U) == kScsDownloadSegment) {
        on_download_segment(f, now);
        return true;
      }
      break;
    case Op::None:
      break;
  }
  // The right command specifier for another object is a parameter mismatch, anything else an
  // unknown command specifier.
  fail(Error::ProtocolError, initiate_reply && !addressed ? sdo_abort::kParameterIncompatible : sdo_abort::kInvalidCommand,
       true);
  return true;
}

void SdoClient::on_upload_initiate(const CanFrame& f, Nanoseconds now) noexcept {
  const std::uint8_t cs = f.data[0];
  const bool expedited = (cs & 0x02U) != 0;
  const bool size_indicated = (cs & 0x01U) != 0;
  if (expedited) {
    size_ = size_indicated ? 4U - ((cs >> 2) & 0x03U) : 4U;
    std::copy(f.data.begin() + 4, f.data.begin() + 4 + static_cast<std::ptrdiff_t>(size_), buffer_.begin());
    finish();
    return;
  }
  size_known_ = size_indicated;
  expected_ = size_indicated ? get_u32(&f.data[4]) : 0;
  if (size_known_ && expected_ > kCapacity) {
    fail(Error::CapacityExceeded, sdo_abort::kOutOfMemory, true);
    return;
  }
  size_ = 0;
  toggle_ = false;
  op_ = Op::UploadSegment;
  (void)send_request(request(node_, kCcsUploadSegment, 0, 0), now);
}

void SdoClient::on_upload_segment(const CanFrame& f, Nanoseconds now) noexcept {
  const std::uint8_t cs = f.data[0];
  if (((cs & kToggle) != 0) != toggle_) {
    fail(Error::ProtocolError, sdo_abort::kToggleBit, true);
    return;
  }
  const std::size_t n = 7U - ((cs >> 1) & 0x07U);
  const bool last = (cs & 0x01U) != 0;
  if (size_ + n > kCapacity || (size_known_ && size_ + n > expected_)) {
    fail(size_known_ ? Error::ProtocolError : Error::CapacityExceeded,
         size_known_ ? sdo_abort::kLengthMismatch : sdo_abort::kOutOfMemory, true);
    return;
  }
  std::copy(f.data.begin() + 1, f.data.begin() + 1 + static_cast<std::ptrdiff_t>(n),
            buffer_.begin() + static_cast<std::ptrdiff_t>(size_));
  size_ += n;
  if (last) {
    if (size_known_ && size_ != expected_) {
      fail(Error::ProtocolError, sdo_abort::kLengthMismatch, true);
      return;
    }
    finish();
    return;
  }
  toggle_ = !toggle_;
  (void)send_request(request(node_, static_cast<std::uint8_t>(kCcsUploadSegment | (toggle_ ? kToggle : 0U)), 0, 0),
                     now);
}

void SdoClient::on_download_initiate(const CanFrame&, Nanoseconds now) noexcept {
  if (size_ <= 4) {
    finish();
    return;
  }
  op_ = Op::DownloadSegment;
  toggle_ = false;
  offset_ = 0;
  send_next_segment(now);
}

void SdoClient::send_next_segment(Nanoseconds now) noexcept {
  const std::size_t n = std::min<std::size_t>(7, size_ - offset_);
  const bool last = offset_ + n == size_;
  CanFrame f = make_frame(kSdoRxBase + node_, 8);
  f.data[0] = static_cast<std::uint8_t>(kCcsDownloadSegment | (toggle_ ? kToggle : 0U) | ((7U - n) << 1) |
                                        (last ? 1U : 0U));
  std::copy(buffer_.begin() + static_cast<std::ptrdiff_t>(offset_),
            buffer_.begin() + static_cast<std::ptrdiff_t>(offset_ + n), f.data.begin() + 1);
  offset_ += n;
  (void)send_request(f, now);
}

void SdoClient::on_download_segment(const CanFrame& f, Nanoseconds now) noexcept {
  if (((f.data[0] & kToggle) != 0) != toggle_) {
    fail(Error::ProtocolError, sdo_abort::kToggleBit, true);
    return;
  }
  if (offset_ == size_) {
    finish();
    return;
  }
  toggle_ = !toggle_;
  send_next_segment(now);
}

}  // namespace spb::hal::canopen
