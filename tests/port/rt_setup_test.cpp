// RT setup: nothing requested changes nothing; out-of-range requests fail with
// InvalidArgument; a privileged request either takes effect or fails with PermissionDenied,
// and failures are printed one line each. Runs the changes on a scratch thread.

#include "spb/port/linux/rt_setup.hpp"

#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <sys/prctl.h>

#include <cstdio>
#include <cstring>
#include <string>
#include <thread>

namespace {

using spb::Error;
using spb::port::linux_::apply_rt_setup;
using spb::port::linux_::RtOptions;
using spb::port::linux_::RtReport;
using spb::port::linux_::RtStep;

std::string printed(const RtReport& report, int* count) {
  std::FILE* f = std::tmpfile();
  *count = spb::port::linux_::print_rt_failures(report, f, "spb: ");
  std::rewind(f);
  std::string text;
  char buf[512];
  while (std::fgets(buf, sizeof buf, f) != nullptr) text += buf;
  std::fclose(f);
  return text;
}

TEST(RtSetup, DefaultsRequestNothing) {
  const RtReport report = apply_rt_setup(RtOptions{});
  EXPECT_EQ(report.failures(), 0);
  for (std::size_t i = 0; i < report.steps.size(); ++i) {
    EXPECT_FALSE(report.steps[i].requested);
    EXPECT_EQ(report.steps[i].step, static_cast<RtStep>(i));
  }
}

TEST(RtSetup, OutOfRangeRequestsAreInvalidAndReportedOnceEach) {
  std::thread([] {
    RtOptions options;
    options.prefault_stack = spb::port::linux_::kMaxPrefaultStack + 1;
    options.cpu = 1 << 20;
    options.fifo_priority = 1000;
    const RtReport report = apply_rt_setup(options);
    EXPECT_EQ(report.failures(), 3);
    EXPECT_EQ(report.steps[1].status, spb::Status(Error::InvalidArgument));
    EXPECT_EQ(report.steps[3].status, spb::Status(Error::InvalidArgument));
    EXPECT_EQ(report.steps[4].status, spb::Status(Error::InvalidArgument));
    int count = 0;
    const std::string text = printed(report, &count);
    EXPECT_EQ(count, 3);
    EXPECT_NE(text.find("spb: stack prefault failed: invalid argument"), std::string::npos) << text;
    EXPECT_NE(text.find("SCHED_FIFO priority failed"), std::string::npos) << text;
    int policy = -1;
    sched_param param{};
    ASSERT_EQ(pthread_getschedparam(pthread_self(), &policy, &param), 0);
    EXPECT_EQ(policy, SCHED_OTHER);
  }).join();
}

TEST(RtSetup, PrivilegedStepsTakeEffectOrSayPermissionDenied) {
  std::thread([] {
    RtOptions options;
    options.prefault_stack = 256 * 1024;
    options.timer_slack_1ns = true;
    options.cpu = 0;
    options.fifo_priority = 10;
    const RtReport report = apply_rt_setup(options);
    EXPECT_TRUE(report.steps[1].status.ok());
    EXPECT_TRUE(report.steps[2].status.ok());
    // 1 ns, or 0 once SCHED_FIFO applies (recent kernels give RT tasks no slack at all).
    EXPECT_LE(prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0), 1);
    EXPECT_GE(prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0), 0);
    if (report.steps[3].status.ok()) {
      cpu_set_t set;
      ASSERT_EQ(pthread_getaffinity_np(pthread_self(), sizeof set, &set), 0);
      EXPECT_EQ(CPU_COUNT(&set), 1);
      EXPECT_TRUE(CPU_ISSET(0, &set));
    }
    int policy = -1;
    sched_param param{};
    ASSERT_EQ(pthread_getschedparam(pthread_self(), &policy, &param), 0);
    if (report.steps[4].status.ok()) {
      EXPECT_EQ(policy, SCHED_FIFO);
      EXPECT_EQ(param.sched_priority, 10);
    } else {
      EXPECT_EQ(report.steps[4].status.error(), Error::PermissionDenied);
      EXPECT_EQ(policy, SCHED_OTHER);
      int count = 0;
      EXPECT_NE(printed(report, &count).find("needs root or CAP_SYS_NICE"), std::string::npos);
    }
  }).join();
}

}  // namespace
