#include "spb/hal/canopen/drive_config.hpp"

#include <cstddef>

#include "spb/hal/canopen/protocol.hpp"

namespace spb::hal::canopen {

namespace {

// CiA 301 data type codes (DataType= in a DCF).
constexpr std::uint16_t kInteger8 = 0x0002;
constexpr std::uint16_t kInteger16 = 0x0003;
constexpr std::uint16_t kInteger32 = 0x0004;
constexpr std::uint16_t kUnsigned8 = 0x0005;
constexpr std::uint16_t kUnsigned16 = 0x0006;
constexpr std::uint16_t kUnsigned32 = 0x0007;

enum class Role : std::uint8_t { Mode, PeriodValue, PeriodIndex, SyncTimeout, VlFactor, FollowingWindow, Extra, Map };

struct Known {
  std::uint16_t index;
  std::uint8_t sub_min;
  std::uint8_t sub_max;
  std::uint16_t type;
  Role role;
};

constexpr Known kObjects[] = {
    {object::kModesOfOperation, 0, 0, kInteger8, Role::Mode},
    {object::kIpTimePeriod, 1, 1, kUnsigned8, Role::PeriodValue},
    {object::kIpTimePeriod, 2, 2, kInteger8, Role::PeriodIndex},
    {object::kSyncTimeoutFactor, 0, 0, kUnsigned8, Role::SyncTimeout},
    {object::kVlDimensionFactor, 1, 2, kInteger32, Role::VlFactor},
    {object::kFollowingErrorWindow, 0, 0, kUnsigned32, Role::FollowingWindow},
    {object::kSoftwarePositionLimit, 1, 2, kInteger32, Role::Extra},
    {object::kRpdo1Mapping, 0, 0, kUnsigned8, Role::Map},
    {object::kRpdo1Mapping, 1, 8, kUnsigned32, Role::Map},
    {object::kTpdo1Mapping, 0, 0, kUnsigned8, Role::Map},
    {object::kTpdo1Mapping, 1, 8, kUnsigned32, Role::Map},
    {object::kTpdo3Mapping, 0, 0, kUnsigned8, Role::Map},
    {object::kTpdo3Mapping, 1, 8, kUnsigned32, Role::Map},
};

constexpr std::string_view kSkippedSections[] = {
    "fileinfo",        "deviceinfo",          "comments",           "dummyusage",
    "mandatoryobjects", "optionalobjects",    "manufacturerobjects", "devicecomissioning",
};

constexpr std::string_view kIgnoredKeys[] = {
    "parametername", "accesstype", "defaultvalue", "pdomapping", "lowlimit", "highlimit", "objflags",
};

char lower(char c) noexcept { return c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c; }

bool equal_nocase(std::string_view a, std::string_view b) noexcept {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (lower(a[i]) != lower(b[i])) return false;
  }
  return true;
}

std::string_view trim(std::string_view s) noexcept {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

int hex_digit(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  c = lower(c);
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

// Unsigned hex digits only (no prefix), at most `max_digits`.
bool parse_hex_digits(std::string_view s, std::size_t max_digits, std::uint32_t& out) noexcept {
  if (s.empty() || s.size() > max_digits) return false;
  std::uint32_t v = 0;
  for (char c : s) {
    const int d = hex_digit(c);
    if (d < 0) return false;
    v = (v << 4) | static_cast<std::uint32_t>(d);
  }
  out = v;
  return true;
}

// Decimal, -decimal or 0x hex into a 64-bit value; `hex` tells which.
bool parse_number(std::string_view s, std::int64_t& out, bool& hex) noexcept {
  hex = s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X');
  if (hex) {
    std::uint32_t v = 0;
    if (!parse_hex_digits(s.substr(2), 8, v)) return false;
    out = v;
    return true;
  }
  bool negative = false;
  if (!s.empty() && (s[0] == '-' || s[0] == '+')) {
    negative = s[0] == '-';
    s.remove_prefix(1);
  }
  if (s.empty() || s.size() > 10) return false;
  std::int64_t v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + (c - '0');
  }
  out = negative ? -v : v;
  return true;
}

struct TypeInfo {
  std::uint8_t size;
  bool is_signed;
  const char* name;
};

TypeInfo type_info(std::uint16_t t) noexcept {
  switch (t) {
    case kInteger8: return {1, true, "INTEGER8"};
    case kInteger16: return {2, true, "INTEGER16"};
    case kInteger32: return {4, true, "INTEGER32"};
    case kUnsigned8: return {1, false, "UNSIGNED8"};
    case kUnsigned16: return {2, false, "UNSIGNED16"};
    case kUnsigned32: return {4, false, "UNSIGNED32"};
    default: return {0, false, nullptr};
  }
}

// The value of `text` as data type `t`, as raw bits in `raw` and signed in `value`. Hex is the
// raw bits (0xFD = -3 as INTEGER8); decimal must be in the type's range.
bool parse_value(std::string_view text, std::uint16_t t, std::uint32_t& raw, std::int64_t& value) noexcept {
  const TypeInfo info = type_info(t);
  std::int64_t v = 0;
  bool hex = false;
  if (info.size == 0 || !parse_number(text, v, hex)) return false;
  const unsigned bits = 8U * info.size;
  const std::int64_t umax = (std::int64_t{1} << bits) - 1;
  if (hex) {
    if (v > umax) return false;
    raw = static_cast<std::uint32_t>(v);
    value = info.is_signed && v > (umax >> 1) ? v - umax - 1 : v;
    return true;
  }
  const std::int64_t lo = info.is_signed ? -(std::int64_t{1} << (bits - 1)) : 0;
  const std::int64_t hi = info.is_signed ? (std::int64_t{1} << (bits - 1)) - 1 : umax;
  if (v < lo || v > hi) return false;
  value = v;
  raw = static_cast<std::uint32_t>(static_cast<std::uint64_t>(v) & static_cast<std::uint64_t>(umax));
  return true;
}

// Builds a message in a fixed buffer (truncating, always NUL-terminated).
class Message {
 public:
  explicit Message(std::array<char, 128>& buffer) noexcept : b_(buffer) { b_[0] = '\0'; }
  Message& text(std::string_view s) noexcept {
    for (char c : s) put(c);
    return *this;
  }
  Message& hex(std::uint32_t v, int digits) noexcept {
    put('0');
    put('x');
    for (int i = digits - 1; i >= 0; --i) put("0123456789ABCDEF"[(v >> (4 * i)) & 0xFU]);
    return *this;
  }
  Message& dec(std::int64_t v) noexcept {
    if (v < 0) {
      put('-');
      v = -v;
    }
    char digits[20];
    int n = 0;
    do {
      digits[n++] = static_cast<char>('0' + v % 10);
      v /= 10;
    } while (v > 0 && n < 20);
    while (n > 0) put(digits[--n]);
    return *this;
  }
  Message& object(std::uint16_t index, std::uint8_t sub) noexcept { return hex(index, 4).text(":").dec(sub); }

 private:
  void put(char c) noexcept {
    if (n_ + 1 < b_.size()) {
      b_[n_++] = c;
      b_[n_] = '\0';
    }
  }
  std::array<char, 128>& b_;
  std::size_t n_ = 0;
};

// One PDO map being read: the entries seen and the lines they were on.
struct MapState {
  std::uint16_t index = 0;
  bool any = false;
  bool has_count = false;
  std::uint32_t count_line = 0;
  std::uint8_t count = 0;
  std::array<bool, PdoMap::kMaxEntries> seen{};
  std::array<std::uint32_t, PdoMap::kMaxEntries> lines{};
  std::uint32_t first_line = 0;
  PdoMap* out = nullptr;
};

class Parser {
 public:
  Parser(DriveConfigFile& out, DriveConfigError& error) noexcept : out_(out), error_(error) {
    maps_[0].index = object::kRpdo1Mapping;
    maps_[0].out = &out.rpdo1;
    maps_[1].index = object::kTpdo1Mapping;
    maps_[1].out = &out.tpdo1;
    maps_[2].index = object::kTpdo3Mapping;
    maps_[2].out = &out.tpdo3;
  }

  Status run(std::string_view text) noexcept {
    out_ = DriveConfigFile{};
    error_ = DriveConfigError{};
    std::uint32_t line = 0;
    while (!text.empty() || line == 0) {
      ++line;
      const std::size_t end = text.find('\n');
      const std::string_view raw = text.substr(0, end);
      text.remove_prefix(end == std::string_view::npos ? text.size() : end + 1);
      if (!take_line(trim(raw), line)) return status_;
      if (text.empty()) break;
    }
    if (!finish_section()) return status_;
    return finish();
  }

 private:
  bool fail(std::uint32_t line, Error e = Error::InvalidArgument) noexcept {
    error_.line = line;
    status_ = e;
    return false;
  }
  Message message() noexcept { return Message(error_.message); }

  bool take_line(std::string_view s, std::uint32_t line) noexcept {
    if (s.empty() || s[0] == ';' || s[0] == '#') return true;
    if (s[0] == '[') {
      if (s.back() != ']') {
        message().text("a section header must end with ']'");
        return fail(line);
      }
      if (!finish_section()) return false;
      return start_section(trim(s.substr(1, s.size() - 2)), line);
    }
    const std::size_t eq = s.find('=');
    if (eq == std::string_view::npos) {
      message().text("expected KEY=VALUE or [SECTION]");
      return fail(line);
    }
    if (!in_section_) {
      message().text("KEY=VALUE before any [SECTION]");
      return fail(line);
    }
    if (skipping_) return true;
    const std::string_view key = trim(s.substr(0, eq));
    const std::string_view value = trim(s.substr(eq + 1));
    if (equal_nocase(key, "ParameterValue")) {
      if (value_line_ != 0) {
        message().text("ParameterValue given twice for ").object(index_, sub_);
        return fail(line);
      }
      value_line_ = line;
      value_ = value;
      return true;
    }
    if (equal_nocase(key, "DataType")) {
      std::int64_t t = 0;
      bool hex = false;
      if (type_line_ != 0) {
        message().text("DataType given twice for ").object(index_, sub_);
        return fail(line);
      }
      if (!parse_number(value, t, hex) || type_info(static_cast<std::uint16_t>(t)).size == 0 || t > 0xFFFF) {
        message().text("DataType must be 0x0002..0x0007 (INTEGER8..UNSIGNED32)");
        return fail(line);
      }
      type_line_ = line;
      type_ = static_cast<std::uint16_t>(t);
      return true;
    }
    // The header of an ARRAY or RECORD ([1600] with SubNumber=, ObjectType=0x8/0x9) carries
    // no value of its own: its sub-indices are the [IIIIsubS] sections.
    if (equal_nocase(key, "SubNumber")) {
      header_ = true;
      return true;
    }
    if (equal_nocase(key, "ObjectType")) {
      std::int64_t t = 0;
      bool hex = false;
      if (!parse_number(value, t, hex) || (t != 7 && t != 8 && t != 9)) {
        message().text("ObjectType must be 0x7 (VAR), 0x8 (ARRAY) or 0x9 (RECORD)");
        return fail(line);
      }
      header_ = header_ || t != 7;
      return true;
    }
    for (std::string_view k : kIgnoredKeys) {
      if (equal_nocase(key, k)) return true;
    }
    message().text("unknown key '").text(key.substr(0, 40)).text("'");
    return fail(line);
  }

  bool start_section(std::string_view name, std::uint32_t line) noexcept {
    in_section_ = true;
    skipping_ = false;
    value_line_ = 0;
    type_line_ = 0;
    header_ = false;
    section_line_ = line;
    for (std::string_view k : kSkippedSections) {
      if (equal_nocase(name, k)) {
        skipping_ = true;
        return true;
      }
    }
    std::uint32_t index = 0;
    std::uint32_t sub = 0;
    const std::size_t split = name.size() > 4 && equal_nocase(name.substr(4, 3), "sub") ? 4 : std::string_view::npos;
    const bool ok = split == std::string_view::npos ? name.size() == 4 && parse_hex_digits(name, 4, index)
                                                    : parse_hex_digits(name.substr(0, 4), 4, index) &&
                                                          parse_hex_digits(name.substr(7), 2, sub);
    if (!ok) {
      message().text("unknown section [").text(name.substr(0, 40)).text("] (expected [IIII] or [IIIIsubS] in hex)");
      return fail(line);
    }
    index_ = static_cast<std::uint16_t>(index);
    sub_ = static_cast<std::uint8_t>(sub);
    // [IIII] and [IIIIsubS] are different sections (a record header and its sub 0).
    const std::uint32_t key = (index << 16) | (split == std::string_view::npos ? 0U : 0x100U | sub);
    for (std::size_t i = 0; i < seen_count_; ++i) {
      if (seen_[i] == key) {
        message().text("duplicate section for object ").object(index_, sub_).text(" (first on line ").dec(seen_lines_[i]).text(")");
        return fail(line);
      }
    }
    if (seen_count_ == seen_.size()) {
      message().text("more than ").dec(static_cast<std::int64_t>(seen_.size())).text(" objects");
      return fail(line, Error::CapacityExceeded);
    }
    seen_lines_[seen_count_] = line;
    seen_[seen_count_++] = key;
    return true;
  }

  bool finish_section() noexcept {
    if (!in_section_ || skipping_) return true;
    in_section_ = false;
    if (header_) {
      if (value_line_ != 0) {
        message().text("a record or array header [").hex(index_, 4).text("] takes no ParameterValue");
        return fail(value_line_);
      }
      return true;
    }
    if (value_line_ == 0) {
      message().text("no ParameterValue for object ").object(index_, sub_);
      return fail(section_line_);
    }
    const Known* known = nullptr;
    for (const Known& k : kObjects) {
      if (k.index == index_ && sub_ >= k.sub_min && sub_ <= k.sub_max) known = &k;
    }
    const bool manufacturer = index_ >= 0x2000 && index_ <= 0x5FFF;
    if (known == nullptr && !manufacturer) {
      const bool master_owned = index_ == object::kConsumerHeartbeat || index_ == object::kProducerHeartbeat ||
                                (index_ >= 0x1400 && index_ <= 0x15FF) || (index_ >= 0x1800 && index_ <= 0x19FF) ||
                                index_ == object::kControlword || index_ == object::kIpSubModeSelect;
      message().text("object ").object(index_, sub_).text(master_owned ? " is written by the master itself"
                                                                        : " is unknown to spb's configuration");
      return fail(section_line_);
    }
    const std::uint16_t type = known != nullptr ? known->type : type_;
    if (known == nullptr && type_line_ == 0) {
      message().text("manufacturer object ").object(index_, sub_).text(" needs a DataType");
      return fail(section_line_);
    }
    if (known != nullptr && type_line_ != 0 && type_ != known->type) {
      message().text("DataType ").hex(type_, 4).text(" but ").object(index_, sub_).text(" is ").text(type_info(known->type).name);
      return fail(type_line_);
    }
    std::uint32_t raw = 0;
    std::int64_t v = 0;
    if (!parse_value(value_, type, raw, v)) {
      message().text("bad value '").text(value_.substr(0, 24)).text("' for ").object(index_, sub_).text(" (").text(type_info(type).name).text(")");
      return fail(value_line_);
    }
    const Role role = known != nullptr ? known->role : Role::Extra;
    switch (role) {
      case Role::Mode:
        if (v != 2 && v != 7 && v != 8) {
          message().text("mode of operation ").dec(v).text(": spb's master runs 2 (vl), 7 (ip) or 8 (csp)");
          return fail(value_line_);
        }
        out_.mode = static_cast<OperationMode>(v);
        mode_given_ = true;
        return true;
      case Role::PeriodValue:
        if (v < 1) {
          message().text("0x60C2:1 must be 1..255 ms");
          return fail(value_line_);
        }
        out_.interpolation_period_ms = static_cast<std::uint8_t>(v);
        return true;
      case Role::PeriodIndex:
        if (v != -3) {
          message().text("0x60C2:2 must be -3 (milliseconds), got ").dec(v);
          return fail(value_line_);
        }
        return true;
      case Role::SyncTimeout:
        if (v < 1) {
          message().text("0x200E must be at least 1");
          return fail(value_line_);
        }
        out_.sync_timeout_factor = static_cast<std::uint8_t>(v);
        return true;
      case Role::VlFactor:
        if (v <= 0) {
          message().text("0x604C:").dec(sub_).text(" must be positive");
          return fail(value_line_);
        }
        (sub_ == 1 ? out_.vl_factor_numerator : out_.vl_factor_denominator) = static_cast<std::int32_t>(v);
        return true;
      case Role::FollowingWindow:
        if (raw == 0) {
          message().text("0x6065 must be positive");
          return fail(value_line_);
        }
        out_.following_error_window_mdeg = raw;
        return true;
      case Role::Extra:
        if (out_.extra_write_count == out_.extra_writes.size()) {
          message().text("more than ").dec(static_cast<std::int64_t>(out_.extra_writes.size())).text(" extra objects");
          return fail(section_line_, Error::CapacityExceeded);
        }
        out_.extra_writes[out_.extra_write_count++] = SdoWrite{index_, sub_, type_info(type).size, raw};
        return true;
      case Role::Map:
        return take_map_entry(raw);
    }
    return true;
  }

  bool take_map_entry(std::uint32_t raw) noexcept {
    MapState* m = nullptr;
    for (MapState& s : maps_) {
      if (s.index == index_) m = &s;
    }
    if (m == nullptr) return true;
    if (!m->any) m->first_line = section_line_;
    m->any = true;
    if (sub_ == 0) {
      if (raw == 0 || raw > PdoMap::kMaxEntries) {
        message().text("mapping count ").object(index_, 0).text(" must be 1..8 (the master needs this PDO)");
        return fail(value_line_);
      }
      m->has_count = true;
      m->count = static_cast<std::uint8_t>(raw);
      m->count_line = section_line_;
      return true;
    }
    m->seen[sub_ - 1U] = true;
    m->lines[sub_ - 1U] = section_line_;
    m->out->entries[sub_ - 1U] = raw;
    return true;
  }

  Status finish() noexcept {
    if (!mode_given_) {
      message().text("missing [6060] (modes of operation): vl, ip or csp must be chosen");
      fail(0);
      return status_;
    }
    for (MapState& m : maps_) {
      if (!m.any) continue;
      if (!m.has_count) {
        message().text("mapping ").hex(m.index, 4).text(" without its count [").hex(m.index, 4).text("sub0]");
        fail(m.first_line);
        return status_;
      }
      std::uint32_t bits = 0;
      for (std::uint8_t i = 0; i < PdoMap::kMaxEntries; ++i) {
        if (i < m.count && !m.seen[i]) {
          message().text("mapping ").hex(m.index, 4).text(" count ").dec(m.count).text(" but no entry sub").dec(i + 1);
          fail(m.count_line);
          return status_;
        }
        if (i >= m.count && m.seen[i]) {
          message().text("entry ").object(m.index, static_cast<std::uint8_t>(i + 1)).text(" beyond the count ").dec(m.count);
          fail(m.lines[i]);
          return status_;
        }
        if (i < m.count) bits += m.out->entries[i] & 0xFFU;
      }
      if (bits > 64) {
        message().text("mapping ").hex(m.index, 4).text(" holds ").dec(bits).text(" bits, more than a CAN frame's 64");
        fail(m.count_line);
        return status_;
      }
      m.out->count = m.count;
    }
    // The maps must be ones the master can fill (RPDO) and read (TPDOs) in the chosen mode.
    JointConfig probe;
    apply_drive_config(out_, probe);
    if (!pdo_layout(probe).ok()) {
      const MapState* culprit = nullptr;
      for (const MapState& m : maps_) {
        if (m.any && culprit == nullptr) culprit = &m;
      }
      message().text("the PDO mappings do not fit mode ").text(mode_name(out_.mode)).text(
          ": RPDO1 needs 0x6040 and the mode's target only, TPDOs 0x6041, 0x6061, 0x6064, 0x606C");
      fail(culprit != nullptr ? culprit->count_line : 0);
      return status_;
    }
    return {};
  }

  DriveConfigFile& out_;
  DriveConfigError& error_;
  Status status_{};
  bool in_section_ = false;
  bool skipping_ = false;
  std::uint32_t section_line_ = 0;
  std::uint16_t index_ = 0;
  std::uint8_t sub_ = 0;
  std::uint32_t value_line_ = 0;
  std::string_view value_{};
  std::uint32_t type_line_ = 0;
  std::uint16_t type_ = 0;
  bool mode_given_ = false;
  bool header_ = false;
  std::array<std::uint32_t, 96> seen_{};
  std::array<std::uint32_t, 96> seen_lines_{};
  std::size_t seen_count_ = 0;
  std::array<MapState, 3> maps_{};
};

}  // namespace

Status parse_drive_config(std::string_view text, DriveConfigFile& out, DriveConfigError& error) noexcept {
  Parser p(out, error);
  return p.run(text);
}

void apply_drive_config(const DriveConfigFile& f, JointConfig& c) noexcept {
  c.mode = f.mode;
  if (f.interpolation_period_ms != 0) c.interpolation_period_ms = f.interpolation_period_ms;
  if (f.sync_timeout_factor != 0) c.sync_timeout_factor = f.sync_timeout_factor;
  if (f.vl_factor_numerator != 0) c.vl_factor_numerator = f.vl_factor_numerator;
  if (f.vl_factor_denominator != 0) c.vl_factor_denominator = f.vl_factor_denominator;
  if (f.following_error_window_mdeg != 0) c.following_error_window_mdeg = f.following_error_window_mdeg;
  if (f.rpdo1.count != 0) c.rpdo1 = f.rpdo1;
  if (f.tpdo1.count != 0) c.tpdo1 = f.tpdo1;
  if (f.tpdo3.count != 0) c.tpdo3 = f.tpdo3;
  c.extra_writes = f.extra_writes;
  c.extra_write_count = f.extra_write_count;
}

}  // namespace spb::hal::canopen
