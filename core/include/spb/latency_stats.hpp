#pragma once
// Fixed-size latency histogram for the cyclic executive (release jitter, execution time).
// Linear bins of a fixed width; values past the last bin land in an overflow bin, and the
// exact minimum and maximum are kept apart, so the max is never lost to binning.

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>

namespace spb {

/// Summary of a LatencyHistogram (nanoseconds). Percentiles are the upper edge of the bin
/// holding that rank, clamped to [min, max]: their resolution is the bin width.
struct LatencySummary {
  std::uint64_t count = 0;
  std::chrono::nanoseconds min{0};
  std::chrono::nanoseconds p50{0};
  std::chrono::nanoseconds p99{0};
  std::chrono::nanoseconds max{0};
};

/// Histogram of Bins linear bins of bin_width each, plus an overflow bin. Negative samples
/// count as 0 (a clock that wakes early still has zero lateness). No heap; real-time safe.
template <std::size_t Bins>
class LatencyHistogram {
  static_assert(Bins >= 1, "a histogram needs at least one bin");

 public:
  /// bin_width <= 0 is treated as 1 ns.
  explicit constexpr LatencyHistogram(std::chrono::nanoseconds bin_width = std::chrono::microseconds(1)) noexcept
      : width_(bin_width.count() > 0 ? bin_width.count() : 1) {}

  /// Adds one sample. Real-time safe, O(1).
  constexpr void record(std::chrono::nanoseconds value) noexcept {
    const std::int64_t v = value.count() > 0 ? value.count() : 0;
    const auto bin = static_cast<std::uint64_t>(v / width_);
    if (bin < Bins) {
      ++bins_[static_cast<std::size_t>(bin)];
    } else {
      ++overflow_;
    }
    if (count_ == 0 || v < min_) min_ = v;
    if (count_ == 0 || v > max_) max_ = v;
    ++count_;
  }

  /// Forgets all samples.
  constexpr void clear() noexcept {
    bins_.fill(0);
    overflow_ = 0;
    count_ = 0;
    min_ = 0;
    max_ = 0;
  }

  [[nodiscard]] constexpr std::uint64_t count() const noexcept { return count_; }
  /// Number of linear bins; bins() * bin_width() is the range resolved below the overflow bin.
  [[nodiscard]] static constexpr std::size_t bins() noexcept { return Bins; }
  /// Samples at or past Bins * bin_width.
  [[nodiscard]] constexpr std::uint64_t overflow() const noexcept { return overflow_; }
  [[nodiscard]] constexpr std::chrono::nanoseconds bin_width() const noexcept {
    return std::chrono::nanoseconds(width_);
  }
  /// Exact smallest sample (0 when empty).
  [[nodiscard]] constexpr std::chrono::nanoseconds min() const noexcept { return std::chrono::nanoseconds(min_); }
  /// Exact largest sample (0 when empty).
  [[nodiscard]] constexpr std::chrono::nanoseconds max() const noexcept { return std::chrono::nanoseconds(max_); }

  /// Value below which a fraction q (0..1, clamped) of the samples lie, to one bin width:
  /// the upper edge of the bin holding the ceil(q*count)-th sample, clamped to [min, max].
  /// Ranks in the overflow bin report max. 0 when empty. Not real-time: O(Bins).
  [[nodiscard]] constexpr std::chrono::nanoseconds quantile(double q) const noexcept {
    if (count_ == 0) return std::chrono::nanoseconds(0);
    if (!(q > 0.0)) return min();
    if (q >= 1.0) return max();
    const double exact_rank = q * static_cast<double>(count_);
    auto rank = static_cast<std::uint64_t>(exact_rank);
    if (static_cast<double>(rank) < exact_rank) ++rank;
    if (rank == 0) rank = 1;
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i < Bins; ++i) {
      seen += bins_[i];
      if (seen >= rank) {
        std::int64_t edge = (static_cast<std::int64_t>(i) + 1) * width_;
        if (edge > max_) edge = max_;
        if (edge < min_) edge = min_;
        return std::chrono::nanoseconds(edge);
      }
    }
    return max();
  }

  /// count, min, p50, p99, max. Not real-time: O(Bins).
  [[nodiscard]] constexpr LatencySummary summary() const noexcept {
    return LatencySummary{count_, min(), quantile(0.5), quantile(0.99), max()};
  }

 private:
  std::array<std::uint64_t, Bins> bins_{};
  std::uint64_t overflow_ = 0;
  std::uint64_t count_ = 0;
  std::int64_t width_;
  std::int64_t min_ = 0;
  std::int64_t max_ = 0;
};

}  // namespace spb
