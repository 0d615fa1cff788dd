// The PRL+ object table (hal/canopen/prl_objects.hpp) against the virtual PRL+ drive over the
// in-process bus: every object in the table is answered with exactly its type's size, and the
// virtual drive's 0x603F shows the code of an injected EMCY until it is gone.

#include <gtest/gtest.h>

#include <chrono>
#include <memory>

#include "spb/hal/canopen/emcy.hpp"
#include "spb/hal/canopen/prl_objects.hpp"
#include "spb/hal/canopen/protocol.hpp"
#include "spb/hal/canopen/sdo_client.hpp"
#include "spb/port/sim/in_process_can_bus.hpp"
#include "spb/port/sim/virtual_prl_arm.hpp"

namespace {

using namespace std::chrono_literals;
using spb::hal::Nanoseconds;
namespace co = spb::hal::canopen;

struct Rig {
  Rig() : net(std::make_unique<spb::port::sim::InProcessCanBus>()), arm(net->endpoint(1), config()) {
    arm.power_on(now);
    EXPECT_TRUE(sdo.bind(net->endpoint(0), 3, 10ms).ok());
  }
  static spb::port::sim::VirtualPrlConfig config() {
    spb::port::sim::VirtualPrlConfig c;
    c.nodes = 1;
    return c;
  }
  // Runs an upload to completion (1 ms steps, 50 ms at most).
  bool upload(std::uint16_t index, std::uint8_t sub) {
    if (!sdo.upload(index, sub, now).ok()) return false;
    for (int i = 0; i < 50 && sdo.state() == co::SdoClient::State::Busy; ++i) {
      now += 1ms;
      net->set_now(now);
      arm.update(now);
      spb::hal::CanFrame f;
      while (true) {
        const auto r = net->endpoint(0).receive(f);
        if (!r.ok() || !r.value()) break;
        (void)sdo.handle(f, now);
      }
      sdo.update(now);
    }
    return sdo.state() == co::SdoClient::State::Done;
  }
  std::unique_ptr<spb::port::sim::InProcessCanBus> net;
  spb::port::sim::VirtualPrlArm arm;
  co::SdoClient sdo;
  Nanoseconds now{0};
};

TEST(PrlObjectTable, EveryObjectIsAnsweredByTheVirtualDriveWithItsTypesSize) {
  Rig rig;
  for (const co::ObjectInfo& o : co::prl_objects()) {
    ASSERT_TRUE(rig.upload(o.index, o.sub)) << o.name << " abort 0x" << std::hex << rig.sdo.abort_code();
    const std::size_t size = co::data_type_size(o.type);
    if (size == 0) {
      EXPECT_GT(rig.sdo.size(), 4U) << o.name;  // the device name: a segmented upload
    } else {
      EXPECT_EQ(rig.sdo.size(), size) << o.name;
    }
  }
}

TEST(PrlObjectTable, ErrorCodeShowsTheInjectedEmcyAndErrorRegisterItsGenericBit) {
  Rig rig;
  ASSERT_TRUE(rig.upload(co::object::kErrorCode, 0));
  EXPECT_EQ(rig.sdo.value(), 0U);
  rig.arm.node(0).inject_emcy(0x7121);
  ASSERT_TRUE(rig.upload(co::object::kErrorCode, 0));
  EXPECT_EQ(rig.sdo.value(), 0x7121U);
  ASSERT_TRUE(rig.upload(co::object::kErrorRegister, 0));
  EXPECT_EQ(rig.sdo.value(), 0x01U);
  rig.arm.node(0).reset(rig.now);
  ASSERT_TRUE(rig.upload(co::object::kErrorCode, 0));
  EXPECT_EQ(rig.sdo.value(), 0U);
}

}  // namespace
