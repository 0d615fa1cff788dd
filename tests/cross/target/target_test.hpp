#pragma once
// A GoogleTest-shaped test runner small enough for a microcontroller image (GoogleTest needs
// the heap, exceptions and stdio): TEST() registers a case at static-initialisation time in an
// intrusive list, EXPECT_* records a failure and goes on, ASSERT_* records it and returns from
// the test, and `<< value` appends context to the failure message. No heap, no exceptions.
// Output goes through semihosting; main() (target_main.cpp) returns the number of failed tests.

#include <cmath>
#include <cstdint>
#include <type_traits>

#include "spb/port/cortex_m/text_line.hpp"

namespace spb::target_test {

/// Property tests draw this many random cases (the host suites draw more).
inline constexpr int kPropertyCases = SPB_TARGET_PROPERTY_CASES;

/// One registered test.
struct TestCase {
  const char* suite;
  const char* name;
  void (*body)();
  TestCase* next;
};

/// Appends tc to the list of tests; used by TEST().
struct Registrar {
  explicit Registrar(TestCase& tc) noexcept;
};

/// Runs every registered test; returns the number that failed.
int run_all() noexcept;

/// Appends a value of any printable type to a line.
template <class T>
void add_value(spb::port::cortex_m::TextLine& line, const T& value) noexcept {
  if constexpr (std::is_same_v<T, bool>) {
    line.add(value ? "true" : "false");
  } else if constexpr (std::is_enum_v<T>) {
    line.add(static_cast<std::int64_t>(value));
  } else if constexpr (std::is_floating_point_v<T>) {
    line.add_scientific(static_cast<double>(value), 7);
  } else if constexpr (std::is_integral_v<T> && std::is_signed_v<T>) {
    line.add(static_cast<std::int64_t>(value));
  } else if constexpr (std::is_integral_v<T>) {
    line.add_unsigned(static_cast<std::uint64_t>(value));
  } else if constexpr (std::is_convertible_v<T, const char*>) {
    line.add(static_cast<const char*>(value));
  } else {
    line.add("(value)");
  }
}

/// A failed check being reported: collects `<<` context and prints on destruction.
class Failure {
 public:
  Failure(const char* file, int line, const char* check) noexcept;
  ~Failure();
  Failure(const Failure&) = delete;
  Failure& operator=(const Failure&) = delete;

  template <class T>
  Failure& operator<<(const T& value) noexcept {
    add_value(line_, value);
    return *this;
  }
  /// Adds "  (a vs b)" with both operands.
  template <class A, class B>
  Failure& operands(const A& a, const B& b) noexcept {
    line_.add(" (");
    add_value(line_, a);
    line_.add(" vs ");
    add_value(line_, b);
    line_.add(") ");
    return *this;
  }

 private:
  spb::port::cortex_m::TextLine line_;
};

/// Makes `return Fatal() = Failure(...) << ...;` a void expression, for ASSERT_*.
struct Fatal {
  void operator=(const Failure&) const noexcept {}
};

/// |a - b| <= tol, false for NaN.
template <class A, class B, class T>
bool near(const A& a, const B& b, const T& tol) noexcept {
  using std::abs;
  return abs(static_cast<double>(a) - static_cast<double>(b)) <= static_cast<double>(tol);
}

}  // namespace spb::target_test

#define SPB_TT_CONCAT2(a, b) a##b
#define SPB_TT_CONCAT(a, b) SPB_TT_CONCAT2(a, b)

#define TEST(suite, name)                                                                    \
  static void suite##_##name##_body();                                                       \
  static ::spb::target_test::TestCase suite##_##name##_case{#suite, #name,                   \
                                                           &suite##_##name##_body, nullptr}; \
  static const ::spb::target_test::Registrar suite##_##name##_registrar{suite##_##name##_case}; \
  static void suite##_##name##_body()

// switch/case wrapping (as in GoogleTest) keeps an unbraced `if (x) EXPECT_...;` unambiguous.
#define SPB_TT_CHECK(cond, text, prefix) \
  switch (0)                             \
  case 0:                                \
  default:                               \
    if (cond)                            \
      ;                                  \
    else                                 \
      prefix ::spb::target_test::Failure(__FILE__, __LINE__, text)

#define SPB_TT_FATAL return ::spb::target_test::Fatal() =

#define EXPECT_TRUE(c) SPB_TT_CHECK((c), #c, ) << " "
#define EXPECT_FALSE(c) SPB_TT_CHECK(!(c), "!(" #c ")", ) << " "
#define EXPECT_EQ(a, b) SPB_TT_CHECK((a) == (b), #a " == " #b, ).operands(a, b)
#define EXPECT_NE(a, b) SPB_TT_CHECK((a) != (b), #a " != " #b, ).operands(a, b)
#define EXPECT_LT(a, b) SPB_TT_CHECK((a) < (b), #a " < " #b, ).operands(a, b)
#define EXPECT_LE(a, b) SPB_TT_CHECK((a) <= (b), #a " <= " #b, ).operands(a, b)
#define EXPECT_GT(a, b) SPB_TT_CHECK((a) > (b), #a " > " #b, ).operands(a, b)
#define EXPECT_GE(a, b) SPB_TT_CHECK((a) >= (b), #a " >= " #b, ).operands(a, b)
#define EXPECT_NEAR(a, b, tol) \
  SPB_TT_CHECK(::spb::target_test::near(a, b, tol), "|" #a " - " #b "| <= " #tol, ).operands(a, b)
#define ASSERT_TRUE(c) SPB_TT_CHECK((c), #c, SPB_TT_FATAL) << " "
#define ASSERT_EQ(a, b) SPB_TT_CHECK((a) == (b), #a " == " #b, SPB_TT_FATAL).operands(a, b)
