#include "spb/strict_number.hpp"

#include <charconv>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <string>

namespace spb::app {
namespace {

bool is_digit(char c) { return c >= '0' && c <= '9'; }

char lower(char c) { return c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c; }

bool equals_ignoring_case(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (lower(a[i]) != b[i]) return false;
  }
  return true;
}

// Length of the run of digits at the start of `s`.
std::size_t digits(std::string_view s) {
  std::size_t n = 0;
  while (n < s.size() && is_digit(s[n])) ++n;
  return n;
}

bool decimal_syntax(std::string_view s) {
  if (!s.empty() && (s.front() == '+' || s.front() == '-')) s.remove_prefix(1);
  const std::size_t whole = digits(s);
  s.remove_prefix(whole);
  std::size_t fraction = 0;
  if (!s.empty() && s.front() == '.') {
    s.remove_prefix(1);
    fraction = digits(s);
    s.remove_prefix(fraction);
  }
  if (whole + fraction == 0) return false;
  if (!s.empty() && (s.front() == 'e' || s.front() == 'E')) {
    s.remove_prefix(1);
    if (!s.empty() && (s.front() == '+' || s.front() == '-')) s.remove_prefix(1);
    const std::size_t exponent = digits(s);
    if (exponent == 0) return false;
    s.remove_prefix(exponent);
  }
  return s.empty();
}

}  // namespace

NumberStatus parse_decimal(std::string_view text, double& out) {
  std::string_view word = text;
  if (!word.empty() && (word.front() == '+' || word.front() == '-')) word.remove_prefix(1);
  if (equals_ignoring_case(word, "inf") || equals_ignoring_case(word, "infinity") ||
      equals_ignoring_case(word, "nan")) {
    return NumberStatus::NotFinite;
  }
  if (!decimal_syntax(text)) return NumberStatus::NotANumber;
  // strtod reads '.' (spb never calls setlocale, so the locale is "C"). It sets ERANGE on
  // overflow (then returns HUGE_VAL) and on underflow (a subnormal or zero result, accepted).
  const std::string copy(text);
  errno = 0;
  char* end = nullptr;
  out = std::strtod(copy.c_str(), &end);
  if (end != copy.c_str() + copy.size()) return NumberStatus::NotANumber;
  if (errno == ERANGE && std::isinf(out)) return NumberStatus::TooLarge;
  return NumberStatus::Ok;
}

bool parse_decimal_in(std::string_view text, double min, double max, double& out) {
  double value = 0.0;
  if (parse_decimal(text, value) != NumberStatus::Ok || !(value >= min && value <= max)) return false;
  out = value;
  return true;
}

bool parse_integer(std::string_view text, std::int64_t min, std::int64_t max, std::int64_t& out) {
  std::string_view s = text;
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const std::size_t sign = !s.empty() && s.front() == '-' && s.data() == text.data() ? 1 : 0;
  if (s.size() <= sign || !is_digit(s[sign])) return false;
  std::int64_t value = 0;
  const auto [end, error] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (error != std::errc() || end != s.data() + s.size() || value < min || value > max) return false;
  out = value;
  return true;
}

bool parse_unsigned(std::string_view text, std::uint64_t& out) {
  if (text.empty() || !is_digit(text.front())) return false;
  std::uint64_t value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size()) return false;
  out = value;
  return true;
}

bool parse_hex(std::string_view text, std::uint64_t max, std::uint64_t& out) {
  if (text.empty() || text.front() == '-' || text.front() == '+') return false;
  std::uint64_t value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value, 16);
  if (error != std::errc() || end != text.data() + text.size() || value > max) return false;
  out = value;
  return true;
}

}  // namespace spb::app
