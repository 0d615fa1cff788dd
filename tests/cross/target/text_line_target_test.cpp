// The firmware's number formatting (port/cortex_m text_line.hpp) on the target's FPU.
#include <cstring>

#include "spb/port/cortex_m/text_line.hpp"
#include "target_test.hpp"

namespace {

using spb::port::cortex_m::TextLine;

bool equals(const TextLine& line, const char* expected) { return std::strcmp(line.c_str(), expected) == 0; }

}  // namespace

TEST(TextLine, FormatsIntegersAndFixedPoint) {
  TextLine line;
  line.add(std::int64_t{-42}).add(" ").add_unsigned(18446744073709551615ULL).add(" ");
  line.add_fixed(3.14159, 3).add(" ").add_fixed(-0.0004, 3).add(" ").add_fixed(2.5, 0);
  EXPECT_TRUE(equals(line, "-42 18446744073709551615 3.142 0.000 3")) << line.c_str();
}

TEST(TextLine, FormatsScientificAndNonFinite) {
  TextLine line;
  line.add_scientific(1.25e-7, 3).add(" ").add_scientific(-9.9999e5, 3).add(" ");
  line.add_fixed(std::nan(""), 2).add(" ").add_scientific(-HUGE_VAL, 2);
  EXPECT_TRUE(equals(line, "1.25e-07 -1.00e+06 nan -inf")) << line.c_str();
}

TEST(TextLine, TruncatesAtCapacity) {
  TextLine line;
  for (int i = 0; i < 100; ++i) line.add("abc");
  EXPECT_EQ(line.size(), TextLine::kCapacity);
  EXPECT_TRUE(line.truncated());
  EXPECT_EQ(std::strlen(line.c_str()), TextLine::kCapacity);
}
