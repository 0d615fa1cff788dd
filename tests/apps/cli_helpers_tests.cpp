// The spb program's shared helpers, in-process: the strict number parser reads back every
// double it is given in %.17g and refuses what is not plain decimal; printable() never lets a
// control byte through, keeps text that needs no escaping, and stays within its bound; the
// plots' unit choice shows every magnitude as a number from 1 to 1000 where one exists.
// Seeded random inputs.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <string>

#include "spb/gnuplot.hpp"
#include "spb/printable.hpp"
#include "spb/strict_number.hpp"

namespace {

using spb::app::NumberStatus;
using spb::app::parse_decimal;

TEST(StrictNumber, ReadsBackEveryDoubleItsShortestDecimalGives) {
  std::mt19937_64 rng(17);
  for (int i = 0; i < 20000; ++i) {
    std::uint64_t bits = rng();
    double v = 0.0;
    std::memcpy(&v, &bits, sizeof v);
    if (!std::isfinite(v)) continue;
    char text[40];
    std::snprintf(text, sizeof text, "%.17g", v);
    double back = 0.0;
    ASSERT_EQ(parse_decimal(text, back), NumberStatus::Ok) << text;
    EXPECT_EQ(back, v) << text;
  }
}

TEST(StrictNumber, AcceptsSubnormalsAndRefusesWhatIsNotPlainDecimal) {
  double v = 0.0;
  EXPECT_EQ(parse_decimal("1e-320", v), NumberStatus::Ok);
  EXPECT_GT(v, 0.0);
  EXPECT_EQ(parse_decimal("4.9e-324", v), NumberStatus::Ok);
  EXPECT_EQ(v, std::numeric_limits<double>::denorm_min());
  EXPECT_EQ(parse_decimal("1e-400", v), NumberStatus::Ok);
  EXPECT_EQ(v, 0.0);
  EXPECT_EQ(parse_decimal("1e999", v), NumberStatus::TooLarge);
  EXPECT_EQ(parse_decimal("-1e309", v), NumberStatus::TooLarge);
  for (const char* s : {"nan", "-inf", "Infinity", "+NaN"}) EXPECT_EQ(parse_decimal(s, v), NumberStatus::NotFinite) << s;
  for (const char* s : {"", " 1", "1 ", "0x10", "1e", "e5", ".", "-", "1.2.3", "1,5", "5hz", "++1", "1e+-3", "0x1p3"}) {
    EXPECT_EQ(parse_decimal(s, v), NumberStatus::NotANumber) << "'" << s << "'";
  }
  for (const char* s : {"1", "-0", "+.5", "5.", "1E3", "-2.5e-3"}) EXPECT_EQ(parse_decimal(s, v), NumberStatus::Ok) << s;
}

TEST(StrictNumber, IntegersWithinTheirRangeOnly) {
  std::int64_t n = 0;
  EXPECT_TRUE(spb::app::parse_integer("7", 0, 7, n));
  EXPECT_EQ(n, 7);
  EXPECT_FALSE(spb::app::parse_integer("8", 0, 7, n));
  EXPECT_FALSE(spb::app::parse_integer("2147483648", 0, 7, n));
  EXPECT_FALSE(spb::app::parse_integer("99999999999999999999", 0, INT64_MAX, n));
  for (const char* s : {"", "1.0", "1e3", " 1", "0x7", "-", "+-1"}) EXPECT_FALSE(spb::app::parse_integer(s, -9, 9, n)) << s;
  EXPECT_TRUE(spb::app::parse_integer("-9", -9, 9, n));
  std::uint64_t u = 0;
  EXPECT_TRUE(spb::app::parse_unsigned("18446744073709551615", u));
  EXPECT_FALSE(spb::app::parse_unsigned("18446744073709551616", u));
  EXPECT_FALSE(spb::app::parse_unsigned("-1", u));
  EXPECT_TRUE(spb::app::parse_hex("FFFF", 0xFFFF, u));
  EXPECT_FALSE(spb::app::parse_hex("10000", 0xFFFF, u));
  EXPECT_FALSE(spb::app::parse_hex("0x10", 0xFFFF, u));
}

TEST(Printable, NeverLetsAControlByteThroughAndStaysBounded) {
  std::mt19937 rng(17);
  for (int i = 0; i < 5000; ++i) {
    std::string text(rng() % 300, '\0');
    for (char& c : text) c = static_cast<char>(rng() % 256);
    const std::string p = spb::app::printable(text, 80);
    for (const char c : p) ASSERT_FALSE(static_cast<unsigned char>(c) < 0x20 || c == 0x7F) << p;
    EXPECT_LE(p.size(), 80U * 8U + 32U);
    if (text.size() <= 80) {
      EXPECT_EQ(p.find("... ("), std::string::npos) << p;
    }
  }
}

TEST(Printable, KeepsPlainTextAndEscapesTheRest) {
  EXPECT_EQ(spb::app::printable("plain text, UTF-8 \xC3\xA9"), "plain text, UTF-8 \xC3\xA9");
  EXPECT_EQ(spb::app::printable("a\x1B[2Jb\r\n\t\\"), "a\\x1B[2Jb\\r\\n\\t\\\\");
  EXPECT_EQ(spb::app::printable("\xEF\xBB\xBFt\xE2\x80\xAE\xC2\x9B\xFF"), "\\u{FEFF}t\\u{202E}\\u{009B}\\xFF");
  EXPECT_EQ(spb::app::in_quotes("bob's"), "'bob\\'s'");
  EXPECT_EQ(spb::app::printable(std::string(100, 'a'), 10), "aaaaaaaaaa... (100 bytes)");
}

}  // namespace

namespace {

using spb::app::Quantity;
using spb::app::unit_for;

TEST(UnitFor, NamesTheUnitAtEachBoundary) {
  const struct {
    Quantity q;
    double largest;
    double scale;
    const char* name;
  } cases[] = {
      {Quantity::Length, 1.0, 1.0, "m"},        {Quantity::Length, 0.999, 1e3, "mm"},
      {Quantity::Length, 1e-3, 1e3, "mm"},      {Quantity::Length, 9.99e-4, 1e6, "µm"},
      {Quantity::Length, 1e-9, 1e6, "µm"},      {Quantity::Length, 450.0, 1.0, "m"},
      {Quantity::Angle, 0.02, 1e3, "mrad"},     {Quantity::Angle, 3.1, 1.0, "rad"},
      {Quantity::Angle, 5e-5, 1e6, "µrad"},     {Quantity::Time, 2.5, 1.0, "s"},
      {Quantity::Time, 0.5, 1e3, "ms"},         {Quantity::Time, 7.3e-5, 1e6, "µs"},
      {Quantity::Length, 0.0, 1.0, "m"},        {Quantity::Angle, -1.0, 1.0, "rad"},
      {Quantity::Speed, 0.015, 1e3, "mm/s"},    {Quantity::AngularSpeed, 0.4, 1e3, "mrad/s"},
      {Quantity::Speed, 1.5, 1.0, "m/s"},       {Quantity::AngularSpeed, 2e-4, 1e6, "µrad/s"},
      {Quantity::Time, std::nan(""), 1.0, "s"}, {Quantity::Time, std::numeric_limits<double>::infinity(), 1.0, "s"},
  };
  for (const auto& c : cases) {
    const auto u = unit_for(c.q, c.largest);
    EXPECT_EQ(u.scale, c.scale) << c.largest;
    EXPECT_STREQ(u.name, c.name) << c.largest;
  }
}

TEST(UnitFor, ShowsEveryMagnitudeFromAMicroToAThousandAsOneToAThousand) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> exponent(-6.0, 3.0);
  for (int i = 0; i < 20000; ++i) {
    const double largest = std::pow(10.0, exponent(rng));
    for (const Quantity q : {Quantity::Length, Quantity::Angle, Quantity::Time, Quantity::Speed, Quantity::AngularSpeed}) {
      const double shown = largest * unit_for(q, largest).scale;
      ASSERT_GE(shown, 1.0) << largest;
      ASSERT_LT(shown, 1000.0) << largest;
    }
  }
}

}  // namespace
