// The drive configuration file parser (a CiA 306 DCF subset): the shipped PRL+ file gives the
// built-in start-up values, a csp file selects csp with its own RPDO map, and every kind of
// bad file is refused with the line that is wrong.

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "spb/hal/canopen/drive_config.hpp"
#include "spb/hal/canopen/protocol.hpp"

namespace {

namespace co = spb::hal::canopen;

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Parsed {
  spb::Status status;
  co::DriveConfigFile file;
  co::DriveConfigError error;
};

Parsed parse(const std::string& text) {
  Parsed p;
  p.status = co::parse_drive_config(text, p.file, p.error);
  return p;
}

// The mode section every good file needs, then `rest`.
std::string with_mode(const std::string& rest, int mode = 7) {
  // Appended, not "literal" + std::string&&: GCC 12 at -O3 warns falsely (-Warray-bounds) on that.
  std::string text = "[6060]\nParameterValue=";
  text.append(std::to_string(mode)).append("\n").append(rest);
  return text;
}

TEST(DriveConfig, TheShippedPrlPlusFileGivesTheBuiltInStartUp) {
  const std::string text = read_text(std::string(SPB_SOURCE_DIR) + "/config/prl_plus.dcf");
  ASSERT_FALSE(text.empty());
  const Parsed p = parse(text);
  ASSERT_TRUE(p.status.ok()) << p.error.line << ": " << p.error.message.data();
  EXPECT_EQ(p.file.mode, co::OperationMode::InterpolatedPosition);
  EXPECT_EQ(p.file.interpolation_period_ms, 4);
  EXPECT_EQ(p.file.sync_timeout_factor, 25);
  EXPECT_EQ(p.file.vl_factor_numerator, 1);
  EXPECT_EQ(p.file.vl_factor_denominator, 6000);
  EXPECT_EQ(p.file.extra_write_count, 0);
  // The maps are the master's built-in ones for ip: the same SDO sequence either way.
  co::JointConfig from_file;
  from_file.mode = co::OperationMode::InterpolatedPosition;
  co::apply_drive_config(p.file, from_file);
  co::JointConfig built_in;
  built_in.mode = co::OperationMode::InterpolatedPosition;
  built_in.sync_timeout_factor = 25;
  std::array<co::SdoStep, co::kMaxConfigSteps> a{};
  std::array<co::SdoStep, co::kMaxConfigSteps> b{};
  const std::size_t na = co::build_config_sequence(from_file, a);
  const std::size_t nb = co::build_config_sequence(built_in, b);
  ASSERT_EQ(na, nb);
  for (std::size_t i = 0; i < na; ++i) {
    EXPECT_EQ(a[i].index, b[i].index) << i;
    EXPECT_EQ(a[i].sub, b[i].sub) << i;
    EXPECT_EQ(a[i].value, b[i].value) << i;
    EXPECT_EQ(a[i].kind, b[i].kind) << i;
  }
}

TEST(DriveConfig, ACspFileWithItsOwnMapsAndExtraObjects) {
  const Parsed p = parse(
      "; csp drive\n"
      "[FileInfo]\nFileName=x.dcf\n"
      "[6060]\nDataType=0x0002\nParameterValue=8\n"
      "[60c2sub1]\nParameterValue=2\n"
      "[6065]\nParameterValue=0x1388\n"
      "[607Dsub1]\nParameterValue=-170000\n"
      "[2101]\nDataType=0x0006\nParameterValue=300\n"
      "[1600sub0]\nParameterValue=2\n[1600sub1]\nParameterValue=0x60400010\n[1600sub2]\nParameterValue=0x607A0020\n"
      "[1A00sub0]\nParameterValue=3\n[1A00sub1]\nParameterValue=0x60410010\n[1A00sub2]\nParameterValue=0x60610008\n"
      "[1A00sub3]\nParameterValue=0x60640020\n"
      "[1A02sub0]\nParameterValue=1\n[1A02sub1]\nParameterValue=0x606C0020\n");
  ASSERT_TRUE(p.status.ok()) << p.error.line << ": " << p.error.message.data();
  EXPECT_EQ(p.file.mode, co::OperationMode::CyclicSyncPosition);
  EXPECT_EQ(p.file.interpolation_period_ms, 2);
  EXPECT_EQ(p.file.following_error_window_mdeg, 5000U);
  ASSERT_EQ(p.file.extra_write_count, 2);
  EXPECT_EQ(p.file.extra_writes[0].index, 0x607D);
  EXPECT_EQ(p.file.extra_writes[0].size, 4);
  EXPECT_EQ(p.file.extra_writes[0].value, static_cast<std::uint32_t>(-170000));
  EXPECT_EQ(p.file.extra_writes[1].index, 0x2101);
  EXPECT_EQ(p.file.extra_writes[1].size, 2);
  EXPECT_EQ(p.file.extra_writes[1].value, 300U);
  co::JointConfig c;
  co::apply_drive_config(p.file, c);
  const spb::Result<co::PdoLayout> l = co::pdo_layout(c);
  ASSERT_TRUE(l.ok());
  EXPECT_EQ(l.value().rpdo_length, 6);
  EXPECT_EQ(l.value().position_target, 2);
  EXPECT_EQ(l.value().tpdo1_length, 7);
  EXPECT_EQ(l.value().position, 3);
  EXPECT_EQ(l.value().tpdo3_length, 4);
  EXPECT_EQ(l.value().velocity, 8);
  // The extra objects are written and read back before the PDO mapping.
  std::array<co::SdoStep, co::kMaxConfigSteps> steps{};
  const std::size_t n = co::build_config_sequence(c, steps);
  bool wrote = false;
  for (std::size_t i = 0; i < n; ++i) {
    if (steps[i].index == 0x2101 && steps[i].kind == co::SdoStep::Kind::Write) {
      wrote = true;
      EXPECT_EQ(steps[i].size, 2);
      ASSERT_LT(i + 1, n);
      EXPECT_EQ(steps[i + 1].kind, co::SdoStep::Kind::Expect);
    }
  }
  EXPECT_TRUE(wrote);
}

struct Bad {
  const char* what;
  std::string text;
  std::uint32_t line;
  const char* message_part;
};

TEST(DriveConfig, EveryBadFileIsRefusedWithItsLine) {
  const Bad cases[] = {
      {"unknown object", with_mode("[6081]\nParameterValue=1\n"), 3, "0x6081:0 is unknown"},
      {"object the master owns", with_mode("\n[1017]\nParameterValue=20\n"), 4, "written by the master itself"},
      {"unknown section", with_mode("[Objects]\n"), 3, "unknown section [Objects]"},
      {"unknown key", with_mode("[200E]\nParameterValue=5\nValue=3\n"), 5, "unknown key 'Value'"},
      {"bad value", with_mode("[200E]\nParameterValue=five\n"), 4, "bad value 'five' for 0x200E:0"},
      {"value out of range", with_mode("[200E]\nParameterValue=300\n"), 4, "(UNSIGNED8)"},
      {"bad type", with_mode("[200E]\nDataType=0x0007\nParameterValue=5\n"), 4, "but 0x200E:0 is UNSIGNED8"},
      {"unsupported mode", "[6060]\nParameterValue=1\n", 2, "mode of operation 1"},
      {"duplicate object", with_mode("[200E]\nParameterValue=5\n[200e]\nParameterValue=6\n"), 5,
       "duplicate section for object 0x200E:0 (first on line 3)"},
      {"duplicate key", with_mode("[200E]\nParameterValue=5\nParameterValue=6\n"), 5, "ParameterValue given twice"},
      {"missing value", with_mode("[200E]\nDataType=0x0005\n[604Csub1]\nParameterValue=1\n"), 3,
       "no ParameterValue for object 0x200E:0"},
      {"missing mode", "[200E]\nParameterValue=5\n", 0, "missing [6060]"},
      {"manufacturer object without type", with_mode("[2101]\nParameterValue=5\n"), 3, "needs a DataType"},
      {"60C2 index not ms", with_mode("[60C2sub2]\nParameterValue=-6\n"), 4, "must be -3"},
      {"map entry missing", with_mode("[1600sub0]\nParameterValue=3\n[1600sub1]\nParameterValue=0x60400010\n"), 3,
       "count 3 but no entry sub2"},
      {"map without count", with_mode("[1A02sub1]\nParameterValue=0x60640020\n"), 3, "without its count"},
      {"map entry beyond count",
       with_mode("[1A00sub0]\nParameterValue=1\n[1A00sub1]\nParameterValue=0x60410010\n[1A00sub2]\nParameterValue=0x60610008\n"),
       7, "beyond the count 1"},
      {"map over 64 bits",
       with_mode("[1A02sub0]\nParameterValue=3\n[1A02sub1]\nParameterValue=0x60640020\n[1A02sub2]\nParameterValue=0x606C0020\n"
                 "[1A02sub3]\nParameterValue=0x60410010\n"),
       3, "holds 80 bits"},
      {"map the master cannot fill",
       with_mode("[1600sub0]\nParameterValue=2\n[1600sub1]\nParameterValue=0x60400010\n[1600sub2]\nParameterValue=0x607A0020\n"),
       3, "do not fit mode ip"},
      {"text before a section", "ParameterValue=7\n", 1, "before any [SECTION]"},
      {"not key=value", with_mode("[200E]\nParameterValue 5\n"), 4, "expected KEY=VALUE"},
  };
  for (const Bad& b : cases) {
    const Parsed p = parse(b.text);
    EXPECT_FALSE(p.status.ok()) << b.what;
    EXPECT_EQ(p.error.line, b.line) << b.what << ": " << p.error.message.data();
    EXPECT_NE(std::string(p.error.message.data()).find(b.message_part), std::string::npos)
        << b.what << ": " << p.error.message.data();
  }
}

TEST(DriveConfig, TooManyExtraObjectsIsACapacityError) {
  std::string text = with_mode("");
  for (int i = 0; i < 9; ++i) text += "[21" + std::to_string(10 + i) + "]\nDataType=0x0005\nParameterValue=1\n";
  const Parsed p = parse(text);
  EXPECT_EQ(p.status.error(), spb::Error::CapacityExceeded);
  EXPECT_EQ(p.error.line, 27U);
}

TEST(DriveConfig, RecordHeadersAsDcfToolsWriteThemAreAccepted) {
  const Parsed p = parse(with_mode(
      "[1A02]\nParameterName=TPDO3 mapping\nObjectType=0x9\nSubNumber=3\n"
      "[1A02sub0]\nParameterValue=2\n[1A02sub1]\nParameterValue=0x60640020\n[1A02sub2]\nParameterValue=0x606C0020\n"));
  ASSERT_TRUE(p.status.ok()) << p.error.line << ": " << p.error.message.data();
  EXPECT_EQ(p.file.tpdo3.count, 2);
  const Parsed bad = parse(with_mode("[1A02]\nObjectType=0x9\nParameterValue=2\n"));
  EXPECT_FALSE(bad.status.ok());
  EXPECT_EQ(bad.error.line, 5U) << bad.error.message.data();
}

TEST(DriveConfig, HexValuesAreRawBitsAndCrLfLinesWork) {
  const Parsed p = parse("[6060]\r\nParameterValue=0x08\r\n[60C2sub2]\r\nParameterValue=0xFD\r\n");
  ASSERT_TRUE(p.status.ok()) << p.error.line << ": " << p.error.message.data();
  EXPECT_EQ(p.file.mode, co::OperationMode::CyclicSyncPosition);
}

// Seeded mutations of the shipped file (bytes replaced, lines dropped or repeated, the text cut
// anywhere): never a crash, and every refusal names a line of the text with a message.
TEST(DriveConfig, MutatedFilesAreParsedOrRefusedWithALineNeverACrash) {
  const std::string good = read_text(std::string(SPB_SOURCE_DIR) + "/config/prl_plus.dcf");
  ASSERT_FALSE(good.empty());
  std::mt19937 rng(20261219);
  const std::string alphabet = "[]=;#\n\r x0123456789abcdefsubABCDEF-+ParameterValueDataType";
  int refused = 0;
  for (int k = 0; k < 3000; ++k) {
    std::string text = good;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits && !text.empty(); ++e) {
      const std::size_t at = rng() % text.size();
      switch (rng() % 4) {
        case 0: text[at] = alphabet[rng() % alphabet.size()]; break;
        case 1: text.erase(at, rng() % 40); break;
        case 2: text.insert(at, text.substr(rng() % text.size(), rng() % 60)); break;
        default: text.resize(at); break;
      }
    }
    const Parsed p = parse(text);
    if (p.status.ok()) continue;
    ++refused;
    const auto lines = static_cast<std::uint32_t>(std::count(text.begin(), text.end(), '\n') + 1);
    EXPECT_LE(p.error.line, lines) << text;
    EXPECT_GT(std::string(p.error.message.data()).size(), 5U) << text;
  }
  EXPECT_GT(refused, 1000) << "the mutations must mostly break the file";
}

}  // namespace
