#pragma once
// A fixed-capacity line of text with number formatting, for firmware output. newlib's printf
// of floating-point values (and its assert) pull in malloc; this does not.

#include <cstddef>
#include <cstdint>

namespace spb::port::cortex_m {

/// Builds one line of text in a fixed buffer; text past the capacity is dropped and
/// truncated() turns true. No heap. Real-time safe.
class TextLine {
 public:
  /// Capacity in characters, excluding the terminating NUL.
  static constexpr std::size_t kCapacity = 191;

  /// Appends a NUL-terminated string.
  TextLine& add(const char* text) noexcept;
  /// Appends a signed decimal integer.
  TextLine& add(std::int64_t value) noexcept;
  /// Appends an unsigned decimal integer.
  TextLine& add_unsigned(std::uint64_t value) noexcept;
  /// Appends `value` in fixed-point notation with `decimals` digits (0..9) after the point,
  /// rounded to nearest; "nan", "inf" and "-inf" for non-finite values; "overflow" for
  /// magnitudes of 1e18 and above.
  TextLine& add_fixed(double value, int decimals) noexcept;
  /// Appends `value` in scientific notation with `digits` (1..9) significant digits, e.g.
  /// "1.25e-07"; non-finite values as in add_fixed.
  TextLine& add_scientific(double value, int digits) noexcept;

  /// The text so far, NUL-terminated.
  [[nodiscard]] const char* c_str() const noexcept { return buffer_; }
  /// Number of characters so far.
  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  /// True when some text did not fit.
  [[nodiscard]] bool truncated() const noexcept { return truncated_; }
  /// Empties the line.
  void clear() noexcept;

 private:
  void put(char c) noexcept;
  bool add_non_finite(double value) noexcept;

  char buffer_[kCapacity + 1] = {};
  std::size_t size_ = 0;
  bool truncated_ = false;
};

}  // namespace spb::port::cortex_m
