// libFuzzer target for the SocketCAN wire codec (port/linux/src/can_wire.cpp): frame decoding,
// re-encoding, error-frame interpretation folded into a bus state, filter translation,
// receive-time conversion and the transmit backlog, all from arbitrary bytes.
// ctest runs it for a few seconds (label fuzz). Longer, by hand, keeping a corpus:
//   cmake --build build/dev --target can_wire_fuzz
//   mkdir -p build/fuzz-corpus && build/dev/tests/fuzz/can_wire_fuzz -max_total_time=1800 \
//     -max_len=512 build/fuzz-corpus
// A crash leaves crash-<hash> in the working directory; rerun it with the file as argument.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "spb/port/linux/can_wire.hpp"

namespace {

namespace lx = spb::port::linux_;
using spb::hal::BusState;
using spb::hal::CanFrame;
using spb::hal::Nanoseconds;

void check(bool condition) {
  if (!condition) {
    std::abort();
  }
}

std::uint32_t read_u32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  std::memcpy(&v, p, sizeof v);
  return v;
}

std::int64_t read_i64(const std::uint8_t* p) {
  std::int64_t v = 0;
  std::memcpy(&v, p, sizeof v);
  return v;
}

void check_frame(const CanFrame& f) {
  check(f.id <= (f.extended() ? lx::wire::kEffMask : lx::wire::kSffMask));
  check(f.fd() ? lx::valid_fd_length(f.len) : f.len <= 8);
  lx::WireBuffer again;
  const auto size = lx::encode_frame(f, true, again);
  check(size.ok());
  CanFrame back;
  const auto kind = lx::decode_frame(again.data(), size.value(), back);
  check(kind.ok() && kind.value() == lx::WireKind::Data);
  check(back.id == f.id && back.flags == f.flags && back.len == f.len && back.data == f.data);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  spb::hal::BusStatus status;
  bool off = false;
  lx::TxBacklog backlog;
  std::size_t pushed = 0;
  std::size_t removed = 0;
  Nanoseconds previous{0};
  std::size_t offset = 0;
  while (offset < size) {
    const std::uint8_t op = data[offset++];
    const std::size_t left = size - offset;
    const std::uint8_t* p = data + offset;
    switch (op % 4) {
      case 0: {
        const std::size_t frame_size = (op & 0x80) != 0 ? lx::wire::kFdMtu : lx::wire::kClassicMtu;
        lx::WireBuffer buffer{};
        const std::size_t n = left < frame_size ? left : frame_size;
        std::memcpy(buffer.data(), p, n);
        offset += n;
        CanFrame f;
        const auto kind = lx::decode_frame(buffer.data(), (op & 0x40) != 0 ? n : frame_size, f);
        if (!kind.ok()) {
          check(kind.error() == spb::Error::ProtocolError);
          break;
        }
        if (kind.value() == lx::WireKind::Data) {
          check_frame(f);
          lx::CanFilter filter;
          filter.extended = (op & 0x20) != 0;
          const std::uint32_t limit = filter.extended ? lx::wire::kEffMask : lx::wire::kSffMask;
          filter.id = read_u32(buffer.data() + 8) & limit;
          filter.mask = read_u32(buffer.data() + 12) & limit;
          filter.rtr = static_cast<lx::RtrMatch>(op % 3);
          const auto k = lx::to_kernel_filter(filter);
          check(k.ok());
          check(lx::kernel_filter_matches(k.value(), lx::wire_can_id(f)) ==
                lx::filter_accepts(filter, f));
          break;
        }
        const auto report = lx::decode_error_frame(f);
        const auto before = status;
        const auto event = lx::apply_error_report(report, status);
        if (report.restarted()) {
          off = false;
        }
        if (report.bus_off()) {
          check((event == lx::BusEvent::EnteredBusOff) == !(off));
          off = true;
        }
        check((status.state == BusState::BusOff) == off);
        check(status.bus_off_count >= before.bus_off_count &&
              status.bus_off_count <= before.bus_off_count + 1);
        check(static_cast<int>(status.state) <= static_cast<int>(BusState::BusOff));
        break;
      }
      case 1: {
        if (left < 24) {
          return 0;
        }
        offset += 24;
        const Nanoseconds mono{read_i64(p)};
        const Nanoseconds real{read_i64(p + 8)};
        const Nanoseconds stamp{read_i64(p + 16)};
        const Nanoseconds t = lx::monotonic_receive_time(mono, real, stamp, previous);
        check(t >= previous);
        if (previous <= mono) {
          check(t <= mono);
        }
        previous = t;
        break;
      }
      case 2: {
        if (left < 3) {
          return 0;
        }
        offset += 3;
        CanFrame f;
        f.id = p[0] % 24U;
        f.flags = (p[1] & 1) != 0 ? CanFrame::kExtended : std::uint8_t{0};
        const Nanoseconds now{static_cast<std::int64_t>(p[2]) * 100'000};
        const std::uint32_t dropped = backlog.push(f, now);
        check(dropped <= 1);
        ++pushed;
        removed += dropped;
        break;
      }
      default: {
        if ((op & 0x10) != 0) {
          removed += backlog.expire(Nanoseconds{static_cast<std::int64_t>(op) * 100'000},
                                    Nanoseconds{2'000'000});
        } else if (!backlog.empty()) {
          backlog.pop_front();
          ++removed;
        }
        break;
      }
    }
    check(backlog.size() <= lx::TxBacklog::kCapacity);
    check(pushed == removed + backlog.size());
  }
  return 0;
}
