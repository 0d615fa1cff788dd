// The pure parts of `spb canopen` (apps/spb/canopen_values.hpp): node ids, INDEX:SUB, value
// types, values to bytes and back, and the decoders of device type, error register and
// statusword.

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "spb/canopen_values.hpp"

namespace {

using spb::app::ValueType;

TEST(CanopenValues, NodeIdsAreDecimal1To127Only) {
  std::uint8_t node = 0;
  EXPECT_TRUE(spb::app::parse_node("1", node));
  EXPECT_EQ(node, 1);
  EXPECT_TRUE(spb::app::parse_node("127", node));
  EXPECT_EQ(node, 127);
  for (const char* bad : {"0", "128", "-3", "+3", "0x05", "5 ", " 5", "", "5a", "1e1"}) {
    EXPECT_FALSE(spb::app::parse_node(bad, node)) << bad;
  }
}

TEST(CanopenValues, ObjectAddressesAreHexWithOptionalPrefixAndSub) {
  std::uint16_t index = 0;
  std::uint8_t sub = 9;
  ASSERT_TRUE(spb::app::parse_object_address("6041", index, sub));
  EXPECT_EQ(index, 0x6041);
  EXPECT_EQ(sub, 0);
  ASSERT_TRUE(spb::app::parse_object_address("0x1018:04", index, sub));
  EXPECT_EQ(index, 0x1018);
  EXPECT_EQ(sub, 4);
  ASSERT_TRUE(spb::app::parse_object_address("0X60c2:0x2", index, sub));
  EXPECT_EQ(index, 0x60C2);
  EXPECT_EQ(sub, 2);
  for (const char* bad : {"", "0x", "0", "0:0", "10000", "6041:", "6041:100", "6041:1:2", "g041", "6041 ", "-1",
                          "6041:-1", ":1", "0x0x6041", "+6041"}) {
    EXPECT_FALSE(spb::app::parse_object_address(bad, index, sub)) << bad;
  }
  EXPECT_EQ(spb::app::format_address(0x1A02, 0x0B), "0x1A02:0B");
}

TEST(CanopenValues, TypeNamesRoundTrip) {
  for (ValueType t : {ValueType::U8, ValueType::U16, ValueType::U32, ValueType::I8, ValueType::I16, ValueType::I32,
                      ValueType::Str, ValueType::Hex}) {
    ValueType back = ValueType::Hex;
    ASSERT_TRUE(spb::app::parse_value_type(spb::app::to_string(t), back));
    EXPECT_EQ(back, t);
  }
  ValueType t = ValueType::U8;
  EXPECT_FALSE(spb::app::parse_value_type("U16", t));
  EXPECT_FALSE(spb::app::parse_value_type("u64", t));
  EXPECT_FALSE(spb::app::parse_value_type("", t));
}

std::vector<std::uint8_t> encoded(ValueType t, const char* text) {
  std::vector<std::uint8_t> bytes;
  std::string why;
  EXPECT_TRUE(spb::app::encode_value(t, text, 64, bytes, why)) << text << ": " << why;
  return bytes;
}

TEST(CanopenValues, IntegersEncodeLittleEndianWithinTheirTypesRange) {
  EXPECT_EQ(encoded(ValueType::U16, "1600"), (std::vector<std::uint8_t>{0x40, 0x06}));
  EXPECT_EQ(encoded(ValueType::U32, "0xDEADBEEF"), (std::vector<std::uint8_t>{0xEF, 0xBE, 0xAD, 0xDE}));
  EXPECT_EQ(encoded(ValueType::I16, "-2"), (std::vector<std::uint8_t>{0xFE, 0xFF}));
  EXPECT_EQ(encoded(ValueType::I8, "-128"), (std::vector<std::uint8_t>{0x80}));
  EXPECT_EQ(encoded(ValueType::I8, "0xff"), (std::vector<std::uint8_t>{0xFF}));  // a bit pattern
  EXPECT_EQ(encoded(ValueType::I32, "-123456"), (std::vector<std::uint8_t>{0xC0, 0x1D, 0xFE, 0xFF}));
  std::vector<std::uint8_t> bytes;
  std::string why;
  for (const auto& [t, text] : std::vector<std::pair<ValueType, const char*>>{
           {ValueType::U8, "256"}, {ValueType::U8, "-1"}, {ValueType::U16, "0x10000"}, {ValueType::U16, "0x0001F"},
           {ValueType::I8, "128"}, {ValueType::I16, "-32769"}, {ValueType::U32, "4294967296"},
           {ValueType::I32, "2147483648"}, {ValueType::U16, "1.5"}, {ValueType::U16, "12abc"}, {ValueType::U16, ""},
           {ValueType::U16, "0x"}, {ValueType::U16, " 5"}, {ValueType::Hex, "123"}, {ValueType::Hex, "zz"},
           {ValueType::Hex, ""}, {ValueType::Str, ""}}) {
    EXPECT_FALSE(spb::app::encode_value(t, text, 64, bytes, why)) << spb::app::to_string(t) << " " << text;
    EXPECT_FALSE(why.empty());
  }
  EXPECT_FALSE(spb::app::encode_value(ValueType::Str, std::string(65, 'a'), 64, bytes, why));
  EXPECT_EQ(encoded(ValueType::Str, "PRL+"), (std::vector<std::uint8_t>{'P', 'R', 'L', '+'}));
  EXPECT_EQ(encoded(ValueType::Hex, "0102ff"), (std::vector<std::uint8_t>{0x01, 0x02, 0xFF}));
}

std::string formatted(ValueType t, std::vector<std::uint8_t> bytes) {
  std::string out;
  std::string why;
  EXPECT_TRUE(spb::app::format_value(t, bytes.data(), bytes.size(), out, why)) << why;
  return out;
}

TEST(CanopenValues, FormattedValuesShowDecimalAndTheirBits) {
  EXPECT_EQ(formatted(ValueType::U16, {0x40, 0x06}), "1600 (0x0640)");
  EXPECT_EQ(formatted(ValueType::I16, {0xFE, 0xFF}), "-2 (0xfffe)");
  EXPECT_EQ(formatted(ValueType::I32, {0x00, 0x00, 0x00, 0x80}), "-2147483648 (0x80000000)");
  EXPECT_EQ(formatted(ValueType::U32, {0xFF, 0xFF, 0xFF, 0xFF}), "4294967295 (0xffffffff)");
  EXPECT_EQ(formatted(ValueType::I8, {0x7F}), "127 (0x7f)");
  EXPECT_EQ(formatted(ValueType::Str, {'a', '\n', 'b'}), "'a\\nb'");
  EXPECT_EQ(formatted(ValueType::Hex, {0x53, 0x00, 0xab}), "53 00 ab");
  std::string out;
  std::string why;
  const std::uint8_t two[] = {1, 2};
  EXPECT_FALSE(spb::app::format_value(ValueType::U32, two, 2, out, why));
  EXPECT_EQ(why, "u32 needs 4 bytes, the node sent 2");
}

TEST(CanopenValues, EveryIntegerRoundTripsThroughBytes) {
  std::mt19937 rng(19);
  for (ValueType t : {ValueType::U8, ValueType::U16, ValueType::U32, ValueType::I8, ValueType::I16, ValueType::I32}) {
    const std::size_t size = spb::app::value_size(t);
    for (int i = 0; i < 200; ++i) {
      std::vector<std::uint8_t> bytes(size);
      for (auto& b : bytes) b = static_cast<std::uint8_t>(rng());
      std::string text;
      std::string why;
      ASSERT_TRUE(spb::app::format_value(t, bytes.data(), bytes.size(), text, why));
      const std::string decimal = text.substr(0, text.find(' '));
      std::vector<std::uint8_t> back;
      ASSERT_TRUE(spb::app::encode_value(t, decimal, 64, back, why)) << decimal << ": " << why;
      EXPECT_EQ(back, bytes) << spb::app::to_string(t) << " " << text;
    }
  }
}

TEST(CanopenValues, DecodersNameDeviceTypeErrorRegisterAndStatusword) {
  EXPECT_EQ(spb::app::describe_device_type(0x00020192), "CiA 402 drive (servo drive)");
  EXPECT_EQ(spb::app::describe_device_type(0x00000191), "CiA 401 device");
  EXPECT_EQ(spb::app::describe_error_register(0x00), "none");
  EXPECT_EQ(spb::app::describe_error_register(0x11), "generic error, communication error");
  EXPECT_EQ(spb::app::describe_statusword(0x0608), "fault; remote, target reached");
  EXPECT_EQ(spb::app::describe_statusword(0x0237), "operation enabled; voltage enabled, remote");
  EXPECT_EQ(spb::app::describe_statusword(0x0040), "switch on disabled");
}

}  // namespace
