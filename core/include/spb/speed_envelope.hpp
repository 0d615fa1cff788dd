#pragma once
// The look-ahead of the tracking cycle: speed-factor caps found ahead on the path, kept as
// "sigma may be at most s_j when the trajectory clock reaches tau_j". With sigma allowed to
// fall at d(sigma)/d(tau) >= -k (the tracking cycle's slow-down rate), the cap they impose now,
// at clock time tau, is
//
//   E(tau) = min over the caps with tau_j >= tau of  s_j + k (tau_j - tau)
//          = min_j c_j - k tau,   c_j = s_j + k tau_j,
//
// a sliding-window minimum: a ring kept increasing in c from front to back (a monotonic
// deque), so each push and each query costs O(1) amortised. Caps closer together than
// span = 2 horizon / Capacity (horizon: how far ahead caps are pushed) are grouped into one
// entry with the group's last tau and smallest c: never looser than its members, stricter by at
// most k * span, and the ring never holds more than Capacity / 2 + 1 entries.

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>

namespace spb {

/// Look-ahead caps on the speed factor, in fixed memory (Capacity entries). Real-time safe.
template <class Scalar, int Capacity = 256>
class SpeedEnvelope {
  static_assert(Capacity >= 2, "the envelope needs room for two caps");

 public:
  /// Empties the envelope and sets the slow-down rate k (1/s of clock time, > 0) and how far
  /// ahead of the clock caps will be pushed (s, > 0).
  void reset(Scalar slowdown_rate, Scalar horizon) noexcept {
    k_ = slowdown_rate;
    span_ = Scalar(2) * horizon / Scalar(Capacity);
    head_ = 0;
    size_ = 0;
    grouping_ = false;
  }

  /// Adds the cap `cap` (speed factor) at clock time `tau` (s), found for `joint`. Caps must
  /// come in non-decreasing tau. O(1) amortised.
  void push(Scalar tau, Scalar cap, std::int32_t joint) noexcept {
    const Scalar c = cap + k_ * tau;
    if (grouping_ && tau - group_start_ < span_) {
      Cap& last = back();
      last.tau = tau;
      if (c < last.c) {
        last.c = c;
        last.joint = joint;
        --size_;  // re-insert to keep the ring increasing in c
        insert(last);
      }
      return;
    }
    grouping_ = true;
    group_start_ = tau;
    const Cap first = {tau, c, joint};
    insert(first);
  }

  /// The cap E(tau) on the speed factor now, at clock time `tau`; caps behind tau are dropped.
  /// +infinity when there is none. O(1) amortised.
  [[nodiscard]] Scalar cap(Scalar tau) noexcept {
    while (size_ > 0 && at(0).tau < tau) {
      head_ = (head_ + 1) % Capacity;
      --size_;
    }
    if (size_ == 0) grouping_ = false;
    return size_ == 0 ? std::numeric_limits<Scalar>::infinity() : at(0).c - k_ * tau;
  }

  /// Joint behind the cap that cap() returned last (-1 when there is none).
  [[nodiscard]] std::int32_t joint() const noexcept { return size_ == 0 ? -1 : at(0).joint; }
  /// Number of caps held.
  [[nodiscard]] int size() const noexcept { return size_; }

 private:
  struct Cap {
    Scalar tau;
    Scalar c;
    std::int32_t joint;
  };

  void insert(Cap e) noexcept {
    while (size_ > 0 && back().c >= e.c) --size_;
    if (size_ == Capacity) {
      Cap& last = back();
      if (last.c < e.c) {
        e.c = last.c;
        e.joint = last.joint;
      }
      --size_;
    }
    at(size_) = e;
    ++size_;
  }

  Cap& at(int i) noexcept { return ring_[static_cast<std::size_t>((head_ + i) % Capacity)]; }
  const Cap& at(int i) const noexcept { return ring_[static_cast<std::size_t>((head_ + i) % Capacity)]; }
  Cap& back() noexcept { return at(size_ - 1); }

  std::array<Cap, static_cast<std::size_t>(Capacity)> ring_{};
  Scalar k_ = Scalar(1);
  Scalar span_ = Scalar(0);
  Scalar group_start_ = Scalar(0);
  bool grouping_ = false;
  int head_ = 0;
  int size_ = 0;
};

}  // namespace spb
