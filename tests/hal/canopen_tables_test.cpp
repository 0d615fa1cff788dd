// The CiA tables of hal/canopen: SDO abort codes (CiA 301 table 22), EMCY / CiA 402 error codes
// (0x603F), operation mode names, error register bits, and the PRL+ object table's order,
// lookup and consistency with the object indices of protocol.hpp.

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <set>
#include <string>

#include "spb/hal/canopen/cia402.hpp"
#include "spb/hal/canopen/emcy.hpp"
#include "spb/hal/canopen/nmt.hpp"
#include "spb/hal/canopen/prl_objects.hpp"
#include "spb/hal/canopen/protocol.hpp"
#include "spb/hal/canopen/sdo_abort.hpp"

namespace {

namespace co = spb::hal::canopen;

TEST(SdoAbort, EveryCodeOfCia301Table22HasItsOwnMeaning) {
  const std::uint32_t table22[] = {
      0x05030000, 0x05040000, 0x05040001, 0x05040002, 0x05040003, 0x05040004, 0x05040005, 0x06010000,
      0x06010001, 0x06010002, 0x06020000, 0x06040041, 0x06040042, 0x06040043, 0x06040047, 0x06060000,
      0x06070010, 0x06070012, 0x06070013, 0x06090011, 0x06090030, 0x06090031, 0x06090032, 0x06090036,
      0x060A0023, 0x08000000, 0x08000020, 0x08000021, 0x08000022, 0x08000023, 0x08000024};
  std::set<std::string> meanings;
  for (std::uint32_t code : table22) {
    const std::string m = co::describe_sdo_abort(code);
    EXPECT_NE(m, "unknown abort code") << std::hex << code;
    meanings.insert(m);
  }
  EXPECT_EQ(meanings.size(), std::size(table22));
  EXPECT_STREQ(co::describe_sdo_abort(co::sdo_abort::kNoObject), "object does not exist in the object dictionary");
  EXPECT_STREQ(co::describe_sdo_abort(0x06070013), "data type does not match, length of service parameter too low");
  EXPECT_STREQ(co::describe_sdo_abort(0), "unknown abort code");
  EXPECT_STREQ(co::describe_sdo_abort(0x06020001), "unknown abort code");
}

TEST(ErrorCode, CommonCia402CodesAreNamedAndOthersGetTheirClass) {
  EXPECT_STREQ(co::describe_emcy(0x7121), "motor blocked");
  EXPECT_STREQ(co::describe_emcy(0x7310), "speed error");
  EXPECT_STREQ(co::describe_emcy(0x8611), "following error");
  EXPECT_STREQ(co::describe_emcy(0x3120), "mains under-voltage");
  EXPECT_STREQ(co::describe_emcy(0xF001), "deceleration");
  EXPECT_STREQ(co::describe_emcy(0x1000), "generic error");
  EXPECT_STREQ(co::describe_emcy(0x7399), "additional modules");  // unnamed: its class
  EXPECT_STREQ(co::describe_emcy(0xFF12), "device specific");
}

TEST(ErrorRegister, BitsAreNamedAsCia301Lists) {
  EXPECT_STREQ(co::error_register_bit_name(0), "generic error");
  EXPECT_STREQ(co::error_register_bit_name(4), "communication error");
  EXPECT_STREQ(co::error_register_bit_name(7), "manufacturer specific");
  EXPECT_STREQ(co::error_register_bit_name(8), "");
  EXPECT_STREQ(co::error_register_bit_name(-1), "");
}

TEST(NmtState, NamesOfTheHeartbeatStates) {
  EXPECT_STREQ(co::to_string(co::NmtState::BootUp), "boot-up");
  EXPECT_STREQ(co::to_string(co::NmtState::PreOperational), "pre-operational");
  EXPECT_STREQ(co::to_string(co::NmtState::Stopped), "stopped");
  EXPECT_STREQ(co::to_string(co::NmtState::Operational), "operational");
}

TEST(OperationMode, NamesOfCia402Modes) {
  EXPECT_STREQ(co::describe_operation_mode(2), "velocity (vl)");
  EXPECT_STREQ(co::describe_operation_mode(7), "interpolated position");
  EXPECT_STREQ(co::describe_operation_mode(8), "cyclic synchronous position");
  EXPECT_STREQ(co::describe_operation_mode(5), "reserved");
  EXPECT_STREQ(co::describe_operation_mode(-3), "manufacturer specific");
}

TEST(PrlObjects, SortedUniqueNamedAndFoundByIndexAndSub) {
  const auto objects = co::prl_objects();
  ASSERT_FALSE(objects.empty());
  std::set<std::string> names;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const co::ObjectInfo& o = objects[i];
    if (i > 0) {
      const co::ObjectInfo& p = objects[i - 1];
      EXPECT_TRUE(p.index < o.index || (p.index == o.index && p.sub < o.sub)) << std::hex << o.index;
    }
    EXPECT_GT(std::strlen(o.name), 0U);
    names.insert(o.name);
    const co::ObjectInfo* found = co::find_prl_object(o.index, o.sub);
    ASSERT_NE(found, nullptr);
    EXPECT_EQ(found, &o);
  }
  EXPECT_EQ(names.size(), objects.size());  // every name says which object it is
  EXPECT_EQ(co::find_prl_object(0x6041, 1), nullptr);
  EXPECT_EQ(co::find_prl_object(0x2345, 0), nullptr);
  EXPECT_EQ(co::find_prl_object(0xFFFF, 0xFF), nullptr);
  EXPECT_EQ(co::find_prl_object(0x0000, 0), nullptr);
}

TEST(PrlObjects, TheObjectsTheMasterUsesAreTypedAsCia402Defines) {
  namespace o = co::object;
  const struct {
    std::uint16_t index;
    std::uint8_t sub;
    co::DataType type;
    bool writable;
  } expected[] = {
      {o::kStatusword, 0, co::DataType::Unsigned16, false},    {o::kControlword, 0, co::DataType::Unsigned16, true},
      {o::kErrorCode, 0, co::DataType::Unsigned16, false},     {o::kModesOfOperation, 0, co::DataType::Integer8, true},
      {o::kModesOfOperationDisplay, 0, co::DataType::Integer8, false},
      {o::kPositionActual, 0, co::DataType::Integer32, false}, {o::kVlTargetVelocity, 0, co::DataType::Integer16, true},
      {o::kDeviceName, 0, co::DataType::VisibleString, false}, {o::kProducerHeartbeat, 0, co::DataType::Unsigned16, true},
      {o::kErrorRegister, 0, co::DataType::Unsigned8, false},  {o::kIpDataRecord, 1, co::DataType::Integer32, true},
  };
  for (const auto& e : expected) {
    const co::ObjectInfo* info = co::find_prl_object(e.index, e.sub);
    ASSERT_NE(info, nullptr) << std::hex << e.index;
    EXPECT_EQ(info->type, e.type) << info->name;
    EXPECT_EQ(info->writable, e.writable) << info->name;
  }
  EXPECT_EQ(co::data_type_size(co::DataType::Integer16), 2U);
  EXPECT_EQ(co::data_type_size(co::DataType::VisibleString), 0U);
  EXPECT_STREQ(co::to_string(co::DataType::Unsigned32), "UNSIGNED32");
}

}  // namespace
