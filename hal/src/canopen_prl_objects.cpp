#include "spb/hal/canopen/prl_objects.hpp"

#include <algorithm>
#include <array>

#include "spb/hal/canopen/protocol.hpp"

namespace spb::hal::canopen {

namespace {

namespace o = object;
constexpr DataType u8 = DataType::Unsigned8;
constexpr DataType u16 = DataType::Unsigned16;
constexpr DataType u32 = DataType::Unsigned32;
constexpr DataType i8 = DataType::Integer8;
constexpr DataType i16 = DataType::Integer16;
constexpr DataType i32 = DataType::Integer32;
constexpr DataType str = DataType::VisibleString;
constexpr bool ro = false;
constexpr bool rw = true;

constexpr std::array kObjects = {
    ObjectInfo{o::kDeviceType, 0, u32, ro, "device type"},
    ObjectInfo{o::kErrorRegister, 0, u8, ro, "error register"},
    ObjectInfo{o::kDeviceName, 0, str, ro, "manufacturer device name"},
    ObjectInfo{o::kConsumerHeartbeat, 0, u8, ro, "consumer heartbeat time: entries"},
    ObjectInfo{o::kConsumerHeartbeat, 1, u32, rw, "consumer heartbeat time 1"},
    ObjectInfo{o::kConsumerHeartbeat, 2, u32, rw, "consumer heartbeat time 2"},
    ObjectInfo{o::kConsumerHeartbeat, 3, u32, rw, "consumer heartbeat time 3"},
    ObjectInfo{o::kProducerHeartbeat, 0, u16, rw, "producer heartbeat time"},
    ObjectInfo{o::kIdentity, 0, u8, ro, "identity: entries"},
    ObjectInfo{o::kIdentity, 1, u32, ro, "identity: vendor id"},
    ObjectInfo{o::kIdentity, 2, u32, ro, "identity: product code"},
    ObjectInfo{o::kIdentity, 3, u32, ro, "identity: revision number"},
    ObjectInfo{o::kIdentity, 4, u32, ro, "identity: serial number"},
    ObjectInfo{o::kRpdo1Communication, 1, u32, rw, "RPDO1 COB-ID"},
    ObjectInfo{o::kRpdo1Communication, 2, u8, rw, "RPDO1 transmission type"},
    ObjectInfo{o::kRpdo1Mapping, 0, u8, rw, "RPDO1 mapped objects"},
    ObjectInfo{o::kRpdo1Mapping, 1, u32, rw, "RPDO1 mapping 1"},
    ObjectInfo{o::kRpdo1Mapping, 2, u32, rw, "RPDO1 mapping 2"},
    ObjectInfo{o::kRpdo1Mapping, 3, u32, rw, "RPDO1 mapping 3"},
    ObjectInfo{o::kTpdo1Communication, 1, u32, rw, "TPDO1 COB-ID"},
    ObjectInfo{o::kTpdo1Communication, 2, u8, rw, "TPDO1 transmission type"},
    ObjectInfo{o::kTpdo3Communication, 1, u32, rw, "TPDO3 COB-ID"},
    ObjectInfo{o::kTpdo3Communication, 2, u8, rw, "TPDO3 transmission type"},
    ObjectInfo{o::kTpdo1Mapping, 0, u8, rw, "TPDO1 mapped objects"},
    ObjectInfo{o::kTpdo1Mapping, 1, u32, rw, "TPDO1 mapping 1"},
    ObjectInfo{o::kTpdo1Mapping, 2, u32, rw, "TPDO1 mapping 2"},
    ObjectInfo{o::kTpdo3Mapping, 0, u8, rw, "TPDO3 mapped objects"},
    ObjectInfo{o::kTpdo3Mapping, 1, u32, rw, "TPDO3 mapping 1"},
    ObjectInfo{o::kTpdo3Mapping, 2, u32, rw, "TPDO3 mapping 2"},
    ObjectInfo{o::kSyncTimeoutFactor, 0, u8, rw, "sync timeout factor (Schunk)"},
    ObjectInfo{o::kExtendedStatus, 0, u8, ro, "extended status (Schunk)"},
    ObjectInfo{o::kErrorCode, 0, u16, ro, "error code"},
    ObjectInfo{o::kControlword, 0, u16, rw, "controlword"},
    ObjectInfo{o::kStatusword, 0, u16, ro, "statusword"},
    ObjectInfo{o::kVlTargetVelocity, 0, i16, rw, "vl target velocity"},
    ObjectInfo{o::kVlDimensionFactor, 1, i32, rw, "vl dimension factor numerator"},
    ObjectInfo{o::kVlDimensionFactor, 2, i32, rw, "vl dimension factor denominator"},
    ObjectInfo{o::kModesOfOperation, 0, i8, rw, "modes of operation"},
    ObjectInfo{o::kModesOfOperationDisplay, 0, i8, ro, "modes of operation display"},
    ObjectInfo{o::kPositionActual, 0, i32, ro, "position actual value"},
    ObjectInfo{o::kVelocityActual, 0, i32, ro, "velocity actual value"},
    ObjectInfo{o::kSoftwarePositionLimit, 1, i32, rw, "software position limit: min"},
    ObjectInfo{o::kSoftwarePositionLimit, 2, i32, rw, "software position limit: max"},
    ObjectInfo{o::kIpSubModeSelect, 0, i16, rw, "interpolation sub mode select"},
    ObjectInfo{o::kIpDataRecord, 1, i32, rw, "interpolation data record: set-point"},
    ObjectInfo{o::kIpTimePeriod, 1, u8, rw, "interpolation time period: value"},
    ObjectInfo{o::kIpTimePeriod, 2, i8, rw, "interpolation time period: index"},
    ObjectInfo{o::kSupportedDriveModes, 0, u32, ro, "supported drive modes"},
};

constexpr bool before(const ObjectInfo& a, const ObjectInfo& b) noexcept {
  return a.index != b.index ? a.index < b.index : a.sub < b.sub;
}

static_assert(std::is_sorted(kObjects.begin(), kObjects.end(), before), "the PRL+ object table is kept in index:sub order");

}  // namespace

std::span<const ObjectInfo> prl_objects() noexcept { return kObjects; }

const ObjectInfo* find_prl_object(std::uint16_t index, std::uint8_t sub) noexcept {
  const ObjectInfo key{index, sub};
  const auto* it = std::lower_bound(kObjects.begin(), kObjects.end(), key, before);
  return it != kObjects.end() && it->index == index && it->sub == sub ? it : nullptr;
}

}  // namespace spb::hal::canopen
