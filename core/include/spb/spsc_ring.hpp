#pragma once
// Lock-free single-producer / single-consumer ring of fixed capacity. The real-time loop
// pushes (never blocks, never allocates); a non-real-time thread pops. A push into a full
// ring is refused and counted: nothing is ever lost silently.

#include <array>
#include <atomic>
#include <cstddef>
#include <type_traits>

namespace spb {

/// Ring of Capacity slots of T (Capacity a power of two, T trivially copyable). Exactly one
/// thread may call try_push and exactly one other thread try_pop; the counters may be read
/// from either. All calls are lock-free, wait-free and real-time safe.
template <class T, std::size_t Capacity>
class SpscRing {
  static_assert(Capacity >= 2 && (Capacity & (Capacity - 1)) == 0, "Capacity must be a power of two >= 2");
  static_assert(std::is_trivially_copyable_v<T>, "T must be trivially copyable");
  static_assert(std::atomic<std::size_t>::is_always_lock_free, "size_t atomics must be lock-free");

 public:
  /// Producer side: copies item in; false (and dropped() + 1) when the ring is full.
  bool try_push(const T& item) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_.load(std::memory_order_acquire) >= Capacity) {
      dropped_.store(dropped_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
      return false;
    }
    slots_[head & kMask] = item;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  /// Consumer side: moves the oldest item to out; false when the ring is empty.
  bool try_pop(T& out) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) return false;
    out = slots_[tail & kMask];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  /// Items currently queued (a snapshot; exact when called by either side while the other
  /// is idle).
  [[nodiscard]] std::size_t size() const noexcept {
    const std::size_t tail = tail_.load(std::memory_order_acquire);
    return head_.load(std::memory_order_acquire) - tail;
  }
  /// Items accepted by try_push since construction (wraps at SIZE_MAX).
  [[nodiscard]] std::size_t pushed() const noexcept { return head_.load(std::memory_order_acquire); }
  /// Items refused by try_push because the ring was full.
  [[nodiscard]] std::size_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  [[nodiscard]] static constexpr std::size_t capacity() noexcept { return Capacity; }

 private:
  static constexpr std::size_t kMask = Capacity - 1;
  static constexpr std::size_t kLine = 64;

  alignas(kLine) std::atomic<std::size_t> head_{0};
  alignas(kLine) std::atomic<std::size_t> tail_{0};
  alignas(kLine) std::atomic<std::size_t> dropped_{0};
  alignas(kLine) std::array<T, Capacity> slots_{};
};

}  // namespace spb
