#include "spb/port/cortex_m/text_line.hpp"

namespace spb::port::cortex_m {
namespace {

constexpr std::uint64_t kPow10[] = {1ULL,          10ULL,          100ULL,
                                    1000ULL,       10000ULL,       100000ULL,
                                    1000000ULL,    10000000ULL,    100000000ULL,
                                    1000000000ULL};

}  // namespace

void TextLine::put(char c) noexcept {
  if (size_ < kCapacity) {
    buffer_[size_++] = c;
    buffer_[size_] = '\0';
  } else {
    truncated_ = true;
  }
}

void TextLine::clear() noexcept {
  size_ = 0;
  buffer_[0] = '\0';
  truncated_ = false;
}

TextLine& TextLine::add(const char* text) noexcept {
  if (text == nullptr) {
    return add("(null)");
  }
  for (; *text != '\0'; ++text) {
    put(*text);
  }
  return *this;
}

TextLine& TextLine::add_unsigned(std::uint64_t value) noexcept {
  char digits[20];
  int n = 0;
  do {
    digits[n++] = static_cast<char>('0' + value % 10U);
    value /= 10U;
  } while (value != 0U);
  while (n > 0) {
    put(digits[--n]);
  }
  return *this;
}

TextLine& TextLine::add(std::int64_t value) noexcept {
  if (value < 0) {
    put('-');
    return add_unsigned(~static_cast<std::uint64_t>(value) + 1U);
  }
  return add_unsigned(static_cast<std::uint64_t>(value));
}

bool TextLine::add_non_finite(double value) noexcept {
  if (value != value) {
    add("nan");
    return true;
  }
  if (value > 1.7976931348623157e308 || value < -1.7976931348623157e308) {
    add(value < 0.0 ? "-inf" : "inf");
    return true;
  }
  return false;
}

TextLine& TextLine::add_fixed(double value, int decimals) noexcept {
  if (add_non_finite(value)) {
    return *this;
  }
  decimals = decimals < 0 ? 0 : (decimals > 9 ? 9 : decimals);
  const bool negative = value < 0.0;
  const double magnitude = negative ? -value : value;
  if (magnitude >= 1e18) {
    return add("overflow");
  }
  const std::uint64_t scale = kPow10[decimals];
  const double scaled = magnitude * static_cast<double>(scale) + 0.5;
  std::uint64_t whole = 0;
  std::uint64_t fraction = 0;
  if (scaled < 1.8e19) {
    const auto units = static_cast<std::uint64_t>(scaled);
    whole = units / scale;
    fraction = units % scale;
  } else {
    whole = static_cast<std::uint64_t>(magnitude + 0.5);
  }
  if (negative && (whole != 0U || fraction != 0U)) {
    put('-');
  }
  add_unsigned(whole);
  if (decimals > 0) {
    put('.');
    for (int d = decimals - 1; d >= 0; --d) {
      put(static_cast<char>('0' + (fraction / kPow10[d]) % 10U));
    }
  }
  return *this;
}

TextLine& TextLine::add_scientific(double value, int digits) noexcept {
  if (add_non_finite(value)) {
    return *this;
  }
  digits = digits < 1 ? 1 : (digits > 9 ? 9 : digits);
  if (value < 0.0) {
    put('-');
    value = -value;
  }
  int exponent = 0;
  if (value != 0.0) {
    while (value >= 10.0) {
      value /= 10.0;
      ++exponent;
    }
    while (value < 1.0) {
      value *= 10.0;
      --exponent;
    }
  }
  auto mantissa = static_cast<std::uint64_t>(value * static_cast<double>(kPow10[digits - 1]) + 0.5);
  if (mantissa >= kPow10[digits]) {
    mantissa /= 10U;
    ++exponent;
  }
  add_unsigned(mantissa / kPow10[digits - 1]);
  if (digits > 1) {
    put('.');
    for (int d = digits - 2; d >= 0; --d) {
      put(static_cast<char>('0' + (mantissa / kPow10[d]) % 10U));
    }
  }
  put('e');
  put(exponent < 0 ? '-' : '+');
  const int e = exponent < 0 ? -exponent : exponent;
  if (e < 10) {
    put('0');
  }
  add(static_cast<std::int64_t>(e));
  return *this;
}

}  // namespace spb::port::cortex_m
