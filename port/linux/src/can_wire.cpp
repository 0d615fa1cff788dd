#include "spb/port/linux/can_wire.hpp"

#include <cstring>
#include <limits>

namespace spb::port::linux_ {
namespace {

constexpr std::uint8_t kKnownFlags =
    hal::CanFrame::kExtended | hal::CanFrame::kRtr | hal::CanFrame::kFd | hal::CanFrame::kBrs;

std::int64_t saturating_sub(std::int64_t a, std::int64_t b) noexcept {
  std::int64_t r = 0;
  if (__builtin_sub_overflow(a, b, &r)) {
    return b > 0 ? std::numeric_limits<std::int64_t>::min() : std::numeric_limits<std::int64_t>::max();
  }
  return r;
}

bool same_message(const hal::CanFrame& a, const hal::CanFrame& b) noexcept {
  constexpr std::uint8_t kKey = hal::CanFrame::kExtended | hal::CanFrame::kRtr;
  return a.id == b.id && (a.flags & kKey) == (b.flags & kKey);
}

}  // namespace

bool valid_fd_length(std::uint8_t len) noexcept {
  return len <= 8 || len == 12 || len == 16 || len == 20 || len == 24 || len == 32 || len == 48 ||
         len == 64;
}

std::uint32_t wire_can_id(const hal::CanFrame& frame) noexcept {
  std::uint32_t can_id = frame.id & (frame.extended() ? wire::kEffMask : wire::kSffMask);
  if (frame.extended()) {
    can_id |= wire::kEffFlag;
  }
  if (frame.rtr()) {
    can_id |= wire::kRtrFlag;
  }
  return can_id;
}

Result<std::size_t> encode_frame(const hal::CanFrame& frame, bool fd_enabled,
                                 WireBuffer& out) noexcept {
  if ((frame.flags & ~kKnownFlags) != 0) {
    return Error::InvalidArgument;
  }
  if (frame.id > (frame.extended() ? wire::kEffMask : wire::kSffMask)) {
    return Error::InvalidArgument;
  }
  const bool brs = (frame.flags & hal::CanFrame::kBrs) != 0;
  std::size_t size = wire::kClassicMtu;
  if (frame.fd()) {
    if (frame.rtr() || !valid_fd_length(frame.len)) {
      return Error::InvalidArgument;
    }
    if (!fd_enabled) {
      return Error::NotSupported;
    }
    size = wire::kFdMtu;
  } else if (brs || frame.len > 8) {
    return Error::InvalidArgument;
  }
  out.fill(0);
  const std::uint32_t can_id = wire_can_id(frame);
  std::memcpy(out.data(), &can_id, sizeof can_id);
  out[4] = frame.len;
  if (frame.fd()) {
    out[5] = brs ? wire::kFdBrs : std::uint8_t{0};
  }
  if (!frame.rtr()) {
    std::memcpy(out.data() + wire::kDataOffset, frame.data.data(), frame.len);
  }
  return size;
}

Result<WireKind> decode_frame(const std::uint8_t* bytes, std::size_t size,
                              hal::CanFrame& frame) noexcept {
  if (bytes == nullptr || (size != wire::kClassicMtu && size != wire::kFdMtu)) {
    return Error::ProtocolError;
  }
  std::uint32_t can_id = 0;
  std::memcpy(&can_id, bytes, sizeof can_id);
  const std::uint8_t len = bytes[4];
  frame = hal::CanFrame{};
  if ((can_id & wire::kErrFlag) != 0) {
    frame.id = can_id & wire::kErrMask;
    frame.len = len < 8 ? len : std::uint8_t{8};
    std::memcpy(frame.data.data(), bytes + wire::kDataOffset, frame.len);
    return WireKind::Error;
  }
  const bool extended = (can_id & wire::kEffFlag) != 0;
  const bool rtr = (can_id & wire::kRtrFlag) != 0;
  const std::uint32_t id = can_id & wire::kEffMask;
  if (!extended && id > wire::kSffMask) {
    return Error::ProtocolError;
  }
  if (size == wire::kFdMtu) {
    if (rtr || !valid_fd_length(len)) {
      return Error::ProtocolError;
    }
    frame.flags = hal::CanFrame::kFd;
    if ((bytes[5] & wire::kFdBrs) != 0) {
      frame.flags |= hal::CanFrame::kBrs;
    }
  } else if (len > 8) {
    return Error::ProtocolError;
  }
  frame.id = id;
  if (extended) {
    frame.flags |= hal::CanFrame::kExtended;
  }
  if (rtr) {
    frame.flags |= hal::CanFrame::kRtr;
  }
  frame.len = len;
  if (!rtr) {
    std::memcpy(frame.data.data(), bytes + wire::kDataOffset, len);
  }
  return WireKind::Data;
}

CanErrorReport decode_error_frame(const hal::CanFrame& frame) noexcept {
  CanErrorReport report;
  report.classes = frame.id & wire::kErrMask;
  if ((report.classes & wire::kErrCrtl) != 0) {
    report.controller = frame.data[1];
    if ((report.controller & (wire::kCrtlRxPassive | wire::kCrtlTxPassive)) != 0) {
      report.has_state = true;
      report.state = hal::BusState::ErrorPassive;
    } else if ((report.controller & (wire::kCrtlRxWarning | wire::kCrtlTxWarning)) != 0) {
      report.has_state = true;
      report.state = hal::BusState::ErrorWarning;
    } else if ((report.controller & wire::kCrtlActive) != 0) {
      report.has_state = true;
      report.state = hal::BusState::ErrorActive;
    }
  }
  if (report.bus_off()) {
    report.has_state = true;
    report.state = hal::BusState::BusOff;
  }
  const bool counters_given = (report.classes & wire::kErrCnt) != 0 ||
                              ((report.classes & wire::kErrCrtl) != 0 &&
                               (frame.data[6] != 0 || frame.data[7] != 0));
  if (counters_given) {
    report.has_counters = true;
    report.tx_error_counter = frame.data[6];
    report.rx_error_counter = frame.data[7];
  }
  return report;
}

BusEvent apply_error_report(const CanErrorReport& report, hal::BusStatus& status) noexcept {
  BusEvent event = BusEvent::None;
  if (report.has_counters) {
    status.tx_error_counter = report.tx_error_counter;
    status.rx_error_counter = report.rx_error_counter;
  }
  if ((report.classes & wire::kErrCrtl) != 0) {
    ++status.controller_problems;
    if ((report.controller & wire::kCrtlRxOverflow) != 0) {
      ++status.rx_overflows;
    }
  }
  if (report.restarted()) {
    status.state = hal::BusState::ErrorActive;
    ++status.restart_count;
    event = BusEvent::Restarted;
  }
  if (report.bus_off()) {
    if (status.state != hal::BusState::BusOff) {
      ++status.bus_off_count;
      event = BusEvent::EnteredBusOff;
    }
    status.state = hal::BusState::BusOff;
  } else if (report.has_state && status.state != hal::BusState::BusOff) {
    status.state = report.state;
  }
  return event;
}

Result<KernelFilter> to_kernel_filter(const CanFilter& filter) noexcept {
  const std::uint32_t limit = filter.extended ? wire::kEffMask : wire::kSffMask;
  if (filter.id > limit || filter.mask > limit) {
    return Error::InvalidArgument;
  }
  KernelFilter k;
  k.can_id = filter.id | (filter.extended ? wire::kEffFlag : 0U) |
             (filter.rtr == RtrMatch::RemoteOnly ? wire::kRtrFlag : 0U);
  k.can_mask = filter.mask | wire::kEffFlag | (filter.rtr != RtrMatch::Both ? wire::kRtrFlag : 0U);
  return k;
}

bool kernel_filter_matches(const KernelFilter& filter, std::uint32_t can_id) noexcept {
  return (can_id & filter.can_mask) == (filter.can_id & filter.can_mask);
}

bool filter_accepts(const CanFilter& filter, const hal::CanFrame& frame) noexcept {
  if (frame.extended() != filter.extended || (frame.id & filter.mask) != (filter.id & filter.mask)) {
    return false;
  }
  switch (filter.rtr) {
    case RtrMatch::Both: return true;
    case RtrMatch::DataOnly: return !frame.rtr();
    case RtrMatch::RemoteOnly: return frame.rtr();
  }
  return false;
}

hal::Nanoseconds monotonic_receive_time(hal::Nanoseconds mono_now, hal::Nanoseconds real_now,
                                        hal::Nanoseconds real_stamp,
                                        hal::Nanoseconds previous) noexcept {
  std::int64_t age = saturating_sub(real_now.count(), real_stamp.count());
  if (age < 0) {
    age = 0;
  }
  hal::Nanoseconds t{saturating_sub(mono_now.count(), age)};
  if (t > mono_now) {
    t = mono_now;
  }
  if (t < previous) {
    t = previous;
  }
  return t;
}

std::uint32_t TxBacklog::push(const hal::CanFrame& frame, hal::Nanoseconds now, bool command) noexcept {
  std::uint32_t dropped = 0;
  for (std::size_t i = 0; i < size_ && !command; ++i) {
    if (!items_[i].command && same_message(items_[i].frame, frame)) {
      erase(i);
      dropped = 1;
      break;
    }
  }
  if (dropped == 0 && size_ == kCapacity) {
    std::size_t victim = 0;
    while (victim < size_ && items_[victim].command) ++victim;
    erase(victim < size_ ? victim : 0);
    dropped = 1;
  }
  items_[size_] = Item{frame, now, command};
  ++size_;
  return dropped;
}

std::uint32_t TxBacklog::expire(hal::Nanoseconds now, hal::Nanoseconds max_age) noexcept {
  const hal::Nanoseconds cutoff{saturating_sub(now.count(), max_age.count())};
  std::uint32_t dropped = 0;
  std::size_t i = 0;
  while (i < size_) {
    if (!items_[i].command && items_[i].queued < cutoff) {
      erase(i);
      ++dropped;
    } else {
      ++i;
    }
  }
  return dropped;
}

std::uint32_t TxBacklog::clear() noexcept {
  const auto dropped = static_cast<std::uint32_t>(size_);
  size_ = 0;
  return dropped;
}

void TxBacklog::pop_front() noexcept {
  if (size_ > 0) {
    erase(0);
  }
}

void TxBacklog::erase(std::size_t index) noexcept {
  for (std::size_t i = index + 1; i < size_; ++i) {
    items_[i - 1] = items_[i];
  }
  --size_;
}

}  // namespace spb::port::linux_
