#include "spb/port/sim/in_process_can_bus.hpp"

namespace spb::port::sim {

using hal::CanFrame;

bool valid_can_frame(const CanFrame& f) noexcept {
  const std::uint32_t max_id = f.extended() ? 0x1FFF'FFFFU : 0x7FFU;
  if (f.id > max_id) return false;
  if ((f.flags & ~(CanFrame::kExtended | CanFrame::kRtr | CanFrame::kFd | CanFrame::kBrs)) != 0) return false;
  if (!f.fd()) return f.len <= 8 && (f.flags & CanFrame::kBrs) == 0;
  if (f.rtr()) return false;
  if (f.len <= 8) return true;
  switch (f.len) {
    case 12: case 16: case 20: case 24: case 32: case 48: case 64: return true;
    default: return false;
  }
}

InProcessCanBus::InProcessCanBus() noexcept {
  for (Endpoint& e : endpoints_) e.network_ = this;
}

hal::CanBus& InProcessCanBus::endpoint(std::size_t i) noexcept {
  return endpoints_[i < kMaxEndpoints ? i : kMaxEndpoints - 1];
}

std::size_t InProcessCanBus::index_of(const Endpoint& e) const noexcept {
  for (std::size_t i = 0; i < kMaxEndpoints; ++i) {
    if (&endpoints_[i] == &e) return i;
  }
  return kMaxEndpoints;
}

void InProcessCanBus::set_bus_off(bool off) noexcept {
  if (off == bus_off_) return;
  bus_off_ = off;
  for (Endpoint& e : endpoints_) {
    if (off) {
      e.status_.state = hal::BusState::BusOff;
      ++e.status_.bus_off_count;
      e.status_.tx_error_counter = 255;
      e.head_ = 0;
      e.count_ = 0;
    } else {
      e.status_.state = hal::BusState::ErrorActive;
      ++e.status_.restart_count;
      e.status_.tx_error_counter = 0;
    }
  }
}

const CanFrame& InProcessCanBus::logged(std::size_t i) const noexcept {
  return log_[(log_head_ + i) % kLogDepth];
}

std::size_t InProcessCanBus::logged_sender(std::size_t i) const noexcept {
  return log_sender_[(log_head_ + i) % kLogDepth];
}

void InProcessCanBus::clear_log() noexcept {
  log_head_ = 0;
  log_count_ = 0;
  log_dropped_ = 0;
}

Status InProcessCanBus::transmit(const Endpoint& from, const CanFrame& frame) noexcept {
  if (!valid_can_frame(frame)) return Error::InvalidArgument;
  if (bus_off_) return Error::BusOff;
  const std::size_t sender = index_of(from);
  if (log_count_ == kLogDepth) {
    log_head_ = (log_head_ + 1) % kLogDepth;
    --log_count_;
    ++log_dropped_;
  }
  const std::size_t slot = (log_head_ + log_count_) % kLogDepth;
  log_[slot] = frame;
  log_[slot].timestamp = hal::Nanoseconds{0};
  log_sender_[slot] = static_cast<std::uint8_t>(sender);
  ++log_count_;
  for (std::size_t i = 0; i < kMaxEndpoints; ++i) {
    if (i == sender) continue;
    Endpoint& e = endpoints_[i];
    if (e.count_ == kQueueDepth) {
      ++e.status_.rx_overflows;
      continue;
    }
    CanFrame& q = e.queue_[(e.head_ + e.count_) % kQueueDepth];
    q = frame;
    q.timestamp = now_;
    ++e.count_;
  }
  return {};
}

Status InProcessCanBus::Endpoint::do_send(const CanFrame& frame) noexcept {
  const Status s = network_->transmit(*this, frame);
  if (!s.ok() && s.error() == Error::BusOff) ++status_.tx_dropped;
  return s;
}

Result<bool> InProcessCanBus::Endpoint::do_receive(CanFrame& frame) noexcept {
  if (network_->bus_off_) return Error::BusOff;
  if (count_ == 0) return false;
  frame = queue_[head_];
  head_ = (head_ + 1) % kQueueDepth;
  --count_;
  return true;
}

hal::BusStatus InProcessCanBus::Endpoint::do_status() const noexcept { return status_; }

}  // namespace spb::port::sim
