// libFuzzer target for the CANopen master's frame handling: a CanopenDrives<7> fed arbitrary
// frames (random ids, lengths, payloads, hence random SDO responses, boot-ups, heartbeats,
// EMCYs and PDOs) interleaved with time steps and API calls. It must never crash, never
// report a non-finite measurement, and keep its state reports consistent.
//
// Input: a sequence of 12-byte records: op, id low, id high, len, 8 payload bytes.
//   op % 8 == 0, 1: deliver the frame as is; 2: a boot-up of node 3 + (id low % 7);
//   3: an answer to the master's last SDO request (acknowledge, or expedited upload of the
//   payload), so that fuzzing reaches the cyclic states; 4: advance time by (id low) ms;
//   5: enable(); 6: disable(), or release() when bit 6 of len is set; 7: command a velocity
//   made from the payload.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "spb/hal/canopen/canopen_drives.hpp"

namespace {

namespace co = spb::hal::canopen;
using spb::hal::CanFrame;
using spb::hal::Nanoseconds;

constexpr int kDofs = 7;

class FuzzBus final : public spb::hal::CanBus {
 public:
  static constexpr std::size_t kDepth = 64;
  void push(const CanFrame& f) noexcept {
    if (count_ < kDepth) queue_[(head_ + count_++) % kDepth] = f;
  }
  void reset() noexcept {
    head_ = 0;
    count_ = 0;
    bus_off = false;
    queue_full = false;
    last_sdo = CanFrame{};
  }
  bool bus_off = false;
  bool queue_full = false;  // a full txqueue: the port holds frames back (WouldBlock)
  CanFrame last_sdo{};

 private:
  spb::Status do_send(const CanFrame& f) noexcept override {
    if (bus_off) return spb::Error::BusOff;
    if (f.len > 8 || f.id > 0x7FF || f.flags != 0) std::abort();  // only valid classic frames
    if ((f.id & 0x780U) == 0x600U) last_sdo = f;
    return queue_full ? spb::Status(spb::Error::WouldBlock) : spb::Status{};
  }
  spb::Result<bool> do_receive(CanFrame& f) noexcept override {
    if (bus_off) return spb::Error::BusOff;
    if (count_ == 0) return false;
    f = queue_[head_];
    head_ = (head_ + 1) % kDepth;
    --count_;
    return true;
  }
  spb::hal::BusStatus do_status() const noexcept override {
    spb::hal::BusStatus s;
    if (bus_off) s.state = spb::hal::BusState::BusOff;
    return s;
  }
  CanFrame queue_[kDepth]{};
  std::size_t head_ = 0;
  std::size_t count_ = 0;
};

void check(const co::CanopenDrives<kDofs>& drives) {
  const auto st = drives.status();
  if (st.fault_joint < -1 || st.fault_joint >= kDofs) std::abort();
  const auto m = drives.read();
  for (int i = 0; i < kDofs; ++i) {
    if (!std::isfinite(m.position(i)) || !std::isfinite(m.velocity(i))) std::abort();
    const co::JointPhase p = drives.joint(i).phase();
    if (st.state == spb::hal::DriveState::Enabled && p != co::JointPhase::Enabled) std::abort();
    if (p == co::JointPhase::Fault && st.state != spb::hal::DriveState::Fault) std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static FuzzBus bus;
  bus.reset();
  auto config = co::consecutive_nodes<kDofs>(3);
  static co::CanopenDrives<kDofs>* drives = nullptr;
  alignas(co::CanopenDrives<kDofs>) static unsigned char storage[sizeof(co::CanopenDrives<kDofs>)];
  drives = new (storage) co::CanopenDrives<kDofs>(bus, config);
  Nanoseconds now{0};
  (void)drives->enable();
  for (std::size_t at = 0; at + 12 <= size; at += 12) {
    const std::uint8_t* r = data + at;
    CanFrame f;
    f.id = (static_cast<std::uint32_t>(r[1]) | (static_cast<std::uint32_t>(r[2]) << 8)) & 0x7FFU;
    f.len = static_cast<std::uint8_t>(r[3] % 9);
    f.flags = (r[3] & 0x80) != 0 ? CanFrame::kRtr : 0;
    for (int i = 0; i < 8; ++i) f.data[static_cast<std::size_t>(i)] = r[4 + i];
    switch (r[0] % 8) {
      case 4: now += Nanoseconds{static_cast<long>(r[1]) * 1'000'000}; break;
      case 5: (void)drives->enable(); break;
      case 6:
        if ((r[3] & 0x40U) != 0) {
          (void)drives->release();
        } else {
          drives->disable();
        }
        break;
      case 7: {
        Eigen::Matrix<double, kDofs, 1> v;
        for (int i = 0; i < kDofs; ++i) v(i) = (static_cast<double>(r[4 + i % 8]) - 128.0) / 64.0;
        (void)drives->command_velocity(v);
        break;
      }
      case 2:
        f.id = 0x700U + 3U + r[1] % 7U;
        f.len = 1;
        f.data[0] = 0;
        bus.push(f);
        break;
      case 3: {
        const CanFrame& q = bus.last_sdo;
        f.id = q.id - 0x80U;
        f.len = 8;
        f.data[1] = q.data[1];
        f.data[2] = q.data[2];
        f.data[3] = q.data[3];
        f.data[0] = (q.data[0] & 0xE0U) == 0x40U ? static_cast<std::uint8_t>(0x43U | (r[3] & 0x0CU)) : 0x60U;
        bus.push(f);
        break;
      }
      default: bus.push(f); break;
    }
    bus.bus_off = r[0] == 0xFF;
    bus.queue_full = r[0] == 0xFE;
    now += Nanoseconds{1'000'000};
    (void)drives->update(now);
    check(*drives);
  }
  drives->~CanopenDrives();
  return 0;
}
