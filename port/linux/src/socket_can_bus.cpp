#include "spb/port/linux/socket_can_bus.hpp"

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <net/if_arp.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cerrno>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <ctime>

namespace spb::port::linux_ {

static_assert(wire::kEffFlag == CAN_EFF_FLAG && wire::kRtrFlag == CAN_RTR_FLAG &&
              wire::kErrFlag == CAN_ERR_FLAG);
static_assert(wire::kSffMask == CAN_SFF_MASK && wire::kEffMask == CAN_EFF_MASK &&
              wire::kErrMask == CAN_ERR_MASK);
static_assert(wire::kClassicMtu == CAN_MTU && wire::kFdMtu == CANFD_MTU &&
              wire::kDataOffset == offsetof(struct can_frame, data) &&
              wire::kDataOffset == offsetof(struct canfd_frame, data));
static_assert(offsetof(struct can_frame, len) == 4 && offsetof(struct canfd_frame, flags) == 5);
static_assert(wire::kFdBrs == CANFD_BRS && wire::kFdEsi == CANFD_ESI);
static_assert(wire::kErrTxTimeout == CAN_ERR_TX_TIMEOUT && wire::kErrLostArb == CAN_ERR_LOSTARB &&
              wire::kErrCrtl == CAN_ERR_CRTL && wire::kErrProt == CAN_ERR_PROT &&
              wire::kErrTrx == CAN_ERR_TRX && wire::kErrAck == CAN_ERR_ACK &&
              wire::kErrBusOff == CAN_ERR_BUSOFF && wire::kErrBusError == CAN_ERR_BUSERROR &&
              wire::kErrRestarted == CAN_ERR_RESTARTED);
static_assert(wire::kCrtlRxOverflow == CAN_ERR_CRTL_RX_OVERFLOW &&
              wire::kCrtlTxOverflow == CAN_ERR_CRTL_TX_OVERFLOW &&
              wire::kCrtlRxWarning == CAN_ERR_CRTL_RX_WARNING &&
              wire::kCrtlTxWarning == CAN_ERR_CRTL_TX_WARNING &&
              wire::kCrtlRxPassive == CAN_ERR_CRTL_RX_PASSIVE &&
              wire::kCrtlTxPassive == CAN_ERR_CRTL_TX_PASSIVE &&
              wire::kCrtlActive == CAN_ERR_CRTL_ACTIVE);
#ifdef CAN_ERR_CNT
static_assert(wire::kErrCnt == CAN_ERR_CNT);
#endif

namespace {

constexpr int kMaxFramesPerReceive = 64;

hal::Nanoseconds read_clock(clockid_t id) noexcept {
  timespec ts{};
  clock_gettime(id, &ts);
  return hal::Nanoseconds{static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec};
}

/// The monotonic and the realtime clock read as one pair. A preemption between two plain reads
/// (a vCPU stall of milliseconds under emulation) would shift every converted receive time
/// by its length, so the monotonic read is bracketed by two realtime reads and paired with
/// their midpoint: the error is at most half the bracket. The tightest of a few tries is kept.
struct ClockPair {
  hal::Nanoseconds mono;
  hal::Nanoseconds real;
};

ClockPair read_clock_pair() noexcept {
  constexpr int kTries = 3;
  constexpr hal::Nanoseconds kTightEnough{20'000};
  ClockPair best{};
  hal::Nanoseconds best_bracket = hal::Nanoseconds::max();
  for (int i = 0; i < kTries && best_bracket > kTightEnough; ++i) {
    const hal::Nanoseconds before = read_clock(CLOCK_REALTIME);
    const hal::Nanoseconds mono = read_clock(CLOCK_MONOTONIC);
    const hal::Nanoseconds after = read_clock(CLOCK_REALTIME);
    // A realtime clock stepped back between the reads gives the widest bracket there is.
    const hal::Nanoseconds bracket = after >= before ? after - before : hal::Nanoseconds::max();
    if (i == 0 || bracket < best_bracket) {
      best = {mono, before + (after - before) / 2};
      best_bracket = bracket;
    }
  }
  return best;
}

bool set_int_option(int fd, int level, int name, int value) noexcept {
  return setsockopt(fd, level, name, &value, sizeof value) == 0;
}

}  // namespace

SocketCanBus::~SocketCanBus() { close(); }

Status SocketCanBus::fail_open(Error error, const char* format, ...) noexcept {
  va_list args;
  va_start(args, format);
  std::vsnprintf(message_.data(), message_.size(), format, args);
  va_end(args);
  return error;
}

Status SocketCanBus::open(const SocketCanConfig& config) noexcept {
  if (fd_ >= 0) {
    return fail_open(Error::InvalidArgument, "already open; close() first");
  }
  const char* name = config.interface;
  if (name == nullptr || name[0] == '\0' || std::strlen(name) >= IFNAMSIZ) {
    return fail_open(Error::InvalidArgument, "interface name must be 1 to %d characters",
                     IFNAMSIZ - 1);
  }
  if (config.setpoint_count > config.setpoints.size()) {
    return fail_open(Error::InvalidArgument, "%zu set-point filters given, at most %zu", config.setpoint_count,
                     config.setpoints.size());
  }
  if (config.filter_count > SocketCanConfig::kMaxFilters) {
    return fail_open(Error::InvalidArgument, "%zu filters given, at most %zu",
                     config.filter_count, SocketCanConfig::kMaxFilters);
  }
  std::array<can_filter, SocketCanConfig::kMaxFilters> filters{};
  for (std::size_t i = 0; i < config.filter_count; ++i) {
    const auto k = to_kernel_filter(config.filters[i]);
    if (!k) {
      return fail_open(Error::InvalidArgument, "filter %zu: id or mask wider than its format", i);
    }
    filters[i].can_id = k.value().can_id;
    filters[i].can_mask = k.value().can_mask;
  }

  const int s = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (s < 0) {
    const int e = errno;
    if (e == EAFNOSUPPORT) {
      return fail_open(Error::NotSupported,
                       "this kernel lacks SocketCAN: socket(AF_CAN) failed with EAFNOSUPPORT "
                       "(needs CONFIG_CAN and CONFIG_CAN_RAW, or 'modprobe can_raw'; for tests "
                       "use scripts/vm/run-in-vm)");
    }
    if (e == EPROTONOSUPPORT) {
      return fail_open(Error::NotSupported,
                       "this kernel has SocketCAN but no CAN_RAW protocol ('modprobe can_raw')");
    }
    return fail_open(Error::IoError, "socket(AF_CAN, SOCK_RAW, CAN_RAW): %s", std::strerror(e));
  }
  const auto fail = [&](Error error, const char* what) {
    const int e = errno;
    ::close(s);
    return fail_open(error, "%s: %s: %s", name, what, std::strerror(e));
  };

  ifreq ifr{};
  std::strncpy(ifr.ifr_name, name, IFNAMSIZ - 1);
  if (ioctl(s, SIOCGIFINDEX, &ifr) < 0) {
    if (errno == ENODEV) {
      ::close(s);
      return fail_open(Error::NoSuchDevice,
                       "no network interface named '%s' (see 'ip link'; a test bus is made with "
                       "'ip link add dev %s type vcan')",
                       name, name);
    }
    return fail(Error::IoError, "SIOCGIFINDEX");
  }
  const int ifindex = ifr.ifr_ifindex;
  if (ioctl(s, SIOCGIFHWADDR, &ifr) < 0) {
    return fail(Error::IoError, "SIOCGIFHWADDR");
  }
  if (ifr.ifr_hwaddr.sa_family != ARPHRD_CAN) {
    ::close(s);
    return fail_open(Error::InvalidArgument, "'%s' is not a CAN interface (link type %u)", name,
                     static_cast<unsigned>(ifr.ifr_hwaddr.sa_family));
  }
  if (ioctl(s, SIOCGIFFLAGS, &ifr) < 0) {
    return fail(Error::IoError, "SIOCGIFFLAGS");
  }
  if ((static_cast<unsigned>(ifr.ifr_flags) & IFF_UP) == 0) {
    ::close(s);
    return fail_open(Error::DeviceDown,
                     "CAN interface '%s' is down ('ip link set %s up'; a controller also needs "
                     "'ip link set %s type can bitrate N' first)",
                     name, name, name);
  }
  if (config.fd) {
    if (ioctl(s, SIOCGIFMTU, &ifr) < 0) {
      return fail(Error::IoError, "SIOCGIFMTU");
    }
    if (ifr.ifr_mtu != CANFD_MTU) {
      ::close(s);
      return fail_open(Error::NotSupported,
                       "'%s' has MTU %d: it does not carry CAN FD frames (needs MTU %d)", name,
                       ifr.ifr_mtu, static_cast<int>(CANFD_MTU));
    }
    if (!set_int_option(s, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, 1)) {
      return fail(Error::NotSupported, "CAN_RAW_FD_FRAMES");
    }
  }
  if (config.filter_count > 0 &&
      setsockopt(s, SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(),
                 static_cast<socklen_t>(config.filter_count * sizeof(can_filter))) != 0) {
    return fail(Error::IoError, "CAN_RAW_FILTER");
  }
  const can_err_mask_t error_mask = config.error_classes & CAN_ERR_MASK;
  if (setsockopt(s, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &error_mask, sizeof error_mask) != 0) {
    return fail(Error::IoError, "CAN_RAW_ERR_FILTER");
  }
  if (config.confirm_transmit && !set_int_option(s, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, 1)) {
    return fail(Error::IoError, "CAN_RAW_RECV_OWN_MSGS");
  }
  if (!set_int_option(s, SOL_SOCKET, SO_TIMESTAMPNS, 1)) {
    return fail(Error::IoError, "SO_TIMESTAMPNS");
  }
  if (!set_int_option(s, SOL_SOCKET, SO_RXQ_OVFL, 1)) {
    return fail(Error::IoError, "SO_RXQ_OVFL");
  }
  if (config.receive_buffer_bytes > 0 &&
      !set_int_option(s, SOL_SOCKET, SO_RCVBUF, config.receive_buffer_bytes)) {
    return fail(Error::IoError, "SO_RCVBUF");
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifindex;
  if (bind(s, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    return fail(errno == ENODEV ? Error::NoSuchDevice : Error::IoError, "bind");
  }

  fd_ = s;
  fd_frames_ = config.fd;
  stale_after_ = config.stale_after;
  close_flush_ = config.close_flush;
  setpoints_ = config.setpoints;
  setpoint_count_ = config.setpoint_count;
  kernel_drops_ = 0;
  last_rx_ = hal::Nanoseconds{0};
  status_ = hal::BusStatus{};
  counters_ = SocketCanCounters{};
  last_confirmed_ = hal::CanFrame{};
  backlog_.clear();
  message_[0] = '\0';
  return {};
}

Status SocketCanBus::drain(hal::Nanoseconds budget) noexcept {
  const hal::Nanoseconds end = read_clock(CLOCK_MONOTONIC) + budget;
  for (;;) {
    const Status s = do_flush();
    if (s.ok() || s.error() != Error::WouldBlock || read_clock(CLOCK_MONOTONIC) >= end) return s;
    const timespec pause{0, 1'000'000};
    nanosleep(&pause, nullptr);
  }
}

void SocketCanBus::close() noexcept {
  if (fd_ >= 0) {
    if (!backlog_.empty()) (void)drain(close_flush_);
    drop(backlog_.clear());
    ::close(fd_);
    fd_ = -1;
  }
}

SocketCanBus::WriteOutcome SocketCanBus::write_frame(const hal::CanFrame& frame,
                                                     Status& failure) noexcept {
  WireBuffer buffer;
  const auto size = encode_frame(frame, fd_frames_, buffer);
  if (!size) {
    failure = size.status();
    return WriteOutcome::Failed;
  }
  for (;;) {
    const ssize_t written = ::send(fd_, buffer.data(), size.value(), MSG_DONTWAIT);
    if (written == static_cast<ssize_t>(size.value())) {
      ++counters_.tx_written;
      return WriteOutcome::Written;
    }
    if (written >= 0) {
      failure = Error::IoError;
      return WriteOutcome::Failed;
    }
    const int e = errno;
    if (e == EINTR) {
      continue;
    }
    if (e == EAGAIN || e == EWOULDBLOCK || e == ENOBUFS) {
      ++counters_.tx_would_block;
      return WriteOutcome::Full;
    }
    failure = e == ENETDOWN ? Error::DeviceDown : Error::IoError;
    return WriteOutcome::Failed;
  }
}

Status SocketCanBus::do_flush() noexcept {
  if (fd_ < 0) {
    return Error::IoError;
  }
  if (status_.state == hal::BusState::BusOff) {
    drop(backlog_.clear());
    return Error::BusOff;
  }
  if (backlog_.empty()) {
    return {};
  }
  drop(backlog_.expire(read_clock(CLOCK_MONOTONIC), stale_after_));
  while (!backlog_.empty()) {
    Status failure;
    switch (write_frame(backlog_.front(), failure)) {
      case WriteOutcome::Written: backlog_.pop_front(); break;
      case WriteOutcome::Full: return Error::WouldBlock;
      case WriteOutcome::Failed:
        backlog_.pop_front();
        drop(1);
        return failure;
    }
  }
  return {};
}

Status SocketCanBus::do_send(const hal::CanFrame& frame) noexcept {
  if (fd_ < 0) {
    return Error::IoError;
  }
  WireBuffer scratch;
  const auto checked = encode_frame(frame, fd_frames_, scratch);
  if (!checked) {
    return checked.status();
  }
  if (status_.state == hal::BusState::BusOff) {
    drop(backlog_.clear() + 1);
    return Error::BusOff;
  }
  const Status flushed = do_flush();
  if (!flushed.ok() && flushed.error() != Error::WouldBlock) {
    drop(1);
    return flushed;
  }
  if (backlog_.empty()) {
    Status failure;
    switch (write_frame(frame, failure)) {
      case WriteOutcome::Written: return {};
      case WriteOutcome::Failed: drop(1); return failure;
      case WriteOutcome::Full: break;
    }
  }
  bool setpoint = false;
  for (std::size_t i = 0; i < setpoint_count_; ++i) setpoint = setpoint || filter_accepts(setpoints_[i], frame);
  drop(backlog_.push(frame, read_clock(CLOCK_MONOTONIC), !setpoint));
  return Error::WouldBlock;
}

Result<bool> SocketCanBus::do_receive(hal::CanFrame& frame) noexcept {
  if (fd_ < 0) {
    return Error::IoError;
  }
  for (int i = 0; i < kMaxFramesPerReceive; ++i) {
    WireBuffer buffer;
    iovec iov{buffer.data(), buffer.size()};
    alignas(cmsghdr) std::array<char, CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t))>
        control{};
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control.data();
    msg.msg_controllen = control.size();
    const ssize_t n = recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0) {
      const int e = errno;
      if (e == EINTR) {
        continue;
      }
      if (e == EAGAIN || e == EWOULDBLOCK) {
        return false;
      }
      return e == ENETDOWN ? Error::DeviceDown : Error::IoError;
    }
    const ClockPair now = read_clock_pair();
    hal::Nanoseconds real_stamp = now.real;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level != SOL_SOCKET) {
        continue;
      }
      if (c->cmsg_type == SO_TIMESTAMPNS && c->cmsg_len >= CMSG_LEN(sizeof(timespec))) {
        timespec ts{};
        std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
        real_stamp = hal::Nanoseconds{static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 +
                                      ts.tv_nsec};
      } else if (c->cmsg_type == SO_RXQ_OVFL && c->cmsg_len >= CMSG_LEN(sizeof(std::uint32_t))) {
        std::uint32_t drops = 0;
        std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
        status_.rx_overflows += drops - kernel_drops_;
        kernel_drops_ = drops;
      }
    }
    hal::CanFrame received;
    const auto kind = decode_frame(buffer.data(), static_cast<std::size_t>(n), received);
    if (!kind) {
      ++counters_.rx_malformed;
      continue;
    }
    if (kind.value() == WireKind::Error) {
      ++counters_.rx_error_frames;
      if (apply_error_report(decode_error_frame(received), status_) == BusEvent::EnteredBusOff) {
        drop(backlog_.clear());
        return Error::BusOff;
      }
      continue;
    }
    received.timestamp = monotonic_receive_time(now.mono, now.real, real_stamp, last_rx_);
    last_rx_ = received.timestamp;
    if ((static_cast<unsigned>(msg.msg_flags) & MSG_CONFIRM) != 0) {
      ++counters_.tx_confirmed;
      last_confirmed_ = received;
      continue;
    }
    ++counters_.rx_frames;
    frame = received;
    return true;
  }
  return false;
}

}  // namespace spb::port::linux_
