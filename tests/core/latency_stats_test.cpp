// Latency histogram: exact min/max, quantiles within one bin of the exact order statistic,
// overflow ranks reported as the max, empty and negative inputs.

#include "spb/latency_stats.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace {

TEST(LatencyHistogram, QuantilesAreWithinOneBinOfTheExactOnes) {
  std::mt19937 rng(7);
  std::lognormal_distribution<double> dist(3.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    spb::LatencyHistogram<100> h(std::chrono::nanoseconds(10));
    std::vector<std::int64_t> values;
    for (int i = 0; i < 1000; ++i) {
      const auto v = static_cast<std::int64_t>(dist(rng));
      values.push_back(v);
      h.record(std::chrono::nanoseconds(v));
    }
    std::sort(values.begin(), values.end());
    EXPECT_EQ(h.min().count(), values.front());
    EXPECT_EQ(h.max().count(), values.back());
    for (double q : {0.5, 0.9, 0.99}) {
      const auto exact = values[static_cast<std::size_t>(std::ceil(q * 1000.0)) - 1];
      const auto got = h.quantile(q).count();
      if (exact < 1000) {
        EXPECT_GE(got, exact) << q;
        EXPECT_LE(got, exact + 10) << q;
      } else {
        EXPECT_EQ(got, values.back()) << "overflow ranks report the max";
      }
    }
    EXPECT_EQ(h.overflow(), static_cast<std::uint64_t>(std::count_if(values.begin(), values.end(),
                                                                       [](std::int64_t v) { return v >= 1000; })));
  }
}

TEST(LatencyHistogram, EmptyAndNegativeSamples) {
  spb::LatencyHistogram<4> h;
  EXPECT_EQ(h.summary().p99.count(), 0);
  h.record(std::chrono::nanoseconds(-5));
  EXPECT_EQ(h.min().count(), 0);
  EXPECT_EQ(h.quantile(0.5).count(), 0);
  EXPECT_EQ(h.count(), 1U);
  h.clear();
  EXPECT_EQ(h.count(), 0U);
}

}  // namespace
