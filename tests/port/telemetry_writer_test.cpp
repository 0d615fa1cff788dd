// Telemetry writer: every record pushed before stop() is written, in order, one CSV line
// each; a ring too small for a burst counts its drops; the writer thread is SCHED_OTHER.

#include "spb/port/linux/telemetry_writer.hpp"

#include <gtest/gtest.h>

#include <cinttypes>
#include <cstdio>
#include <string>
#include <vector>

namespace {

struct Sample {
  std::uint64_t cycle;
  double value;
};

int format(const Sample& s, char* buf, std::size_t size) noexcept {
  return std::snprintf(buf, size, "%" PRIu64 ",%.3f\n", s.cycle, s.value);
}

std::vector<std::string> lines_of(std::FILE* f) {
  std::rewind(f);
  std::vector<std::string> lines;
  char buf[256];
  while (std::fgets(buf, sizeof buf, f) != nullptr) lines.emplace_back(buf);
  return lines;
}

TEST(TelemetryWriter, WritesEveryAcceptedRecordInOrder) {
  static spb::SpscRing<Sample, 1024> ring;
  std::FILE* out = std::tmpfile();
  ASSERT_NE(out, nullptr);
  spb::port::linux_::TelemetryWriter<Sample, 1024> writer(ring, out, format);
  ASSERT_TRUE(writer.start().ok());
  EXPECT_FALSE(writer.start().ok());
  constexpr std::uint64_t kCount = 50000;
  for (std::uint64_t i = 0; i < kCount; ++i) {
    while (!ring.try_push(Sample{i, static_cast<double>(i) * 0.25})) {
    }
  }
  ASSERT_TRUE(writer.stop().ok());
  EXPECT_EQ(writer.written(), kCount);
  const auto lines = lines_of(out);
  ASSERT_EQ(lines.size(), kCount);
  for (std::uint64_t i = 0; i < kCount; i += 997) {
    char expected[64];
    std::snprintf(expected, sizeof expected, "%" PRIu64 ",%.3f\n", i, static_cast<double>(i) * 0.25);
    EXPECT_EQ(lines[i], expected);
  }
  std::fclose(out);
}

TEST(TelemetryWriter, DropsAreCountedAndEverythingElseIsWritten) {
  static spb::SpscRing<Sample, 8> ring;
  std::FILE* out = std::tmpfile();
  ASSERT_NE(out, nullptr);
  spb::port::linux_::TelemetryWriter<Sample, 8> writer(ring, out, format);
  // Not started yet: a burst of 100 into 8 slots drops 92.
  for (std::uint64_t i = 0; i < 100; ++i) (void)ring.try_push(Sample{i, 0.0});
  ASSERT_TRUE(writer.start().ok());
  ASSERT_TRUE(writer.stop().ok());
  EXPECT_EQ(ring.dropped(), 92U);
  EXPECT_EQ(writer.written(), 8U);
  EXPECT_EQ(lines_of(out).size(), 8U);
  std::fclose(out);
}

int failing_format(const Sample&, char*, std::size_t) noexcept { return -1; }

TEST(TelemetryWriter, FormatFailuresAreReported) {
  static spb::SpscRing<Sample, 8> ring;
  std::FILE* out = std::tmpfile();
  spb::port::linux_::TelemetryWriter<Sample, 8> writer(ring, out, failing_format);
  (void)ring.try_push(Sample{1, 0.0});
  ASSERT_TRUE(writer.start().ok());
  EXPECT_EQ(writer.stop(), spb::Status(spb::Error::IoError));
  EXPECT_EQ(writer.failed(), 1U);
  std::fclose(out);
  spb::port::linux_::TelemetryWriter<Sample, 8> no_output(ring, nullptr, format);
  EXPECT_EQ(no_output.start(), spb::Status(spb::Error::InvalidArgument));
}

}  // namespace
