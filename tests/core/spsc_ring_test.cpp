// SPSC ring: FIFO order, full/empty edges, counted drops, wrap-around, and a two-thread run in
// which every record is either received in order or counted as dropped.

#include "spb/spsc_ring.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <random>
#include <thread>

#include "alloc_counter.hpp"

namespace {

struct Record {
  std::uint64_t seq;
  double payload[5];
};

TEST(SpscRing, IsFifoAndRefusesAndCountsWhenFull) {
  spb::SpscRing<int, 4> ring;
  int out = -1;
  EXPECT_FALSE(ring.try_pop(out));
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(ring.try_push(i));
  EXPECT_EQ(ring.size(), 4U);
  EXPECT_FALSE(ring.try_push(99));
  EXPECT_FALSE(ring.try_push(100));
  EXPECT_EQ(ring.dropped(), 2U);
  EXPECT_EQ(ring.pushed(), 4U);
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(ring.try_pop(out));
    EXPECT_EQ(out, i);
  }
  EXPECT_FALSE(ring.try_pop(out));
  EXPECT_EQ(ring.size(), 0U);
}

TEST(SpscRing, RandomInterleavingMatchesAModelQueue) {
  std::mt19937 rng(42);
  spb::SpscRing<std::uint32_t, 8> ring;
  std::uint32_t next_in = 0;
  std::uint32_t next_out = 0;
  std::uint64_t model_dropped = 0;
  spb::test::AllocationCounter allocations;
  for (int step = 0; step < 100000; ++step) {
    if (rng() % 2 == 0) {
      const bool full = next_in - next_out == 8;
      const bool accepted = ring.try_push(next_in);
      EXPECT_EQ(accepted, !full);
      if (accepted) {
        ++next_in;
      } else {
        ++model_dropped;
      }
    } else {
      std::uint32_t out = 0;
      const bool got = ring.try_pop(out);
      EXPECT_EQ(got, next_in != next_out);
      if (got) {
        EXPECT_EQ(out, next_out++);
      }
    }
    ASSERT_EQ(ring.size(), next_in - next_out);
  }
  EXPECT_EQ(allocations.count(), 0U);
  EXPECT_EQ(ring.dropped(), model_dropped);
  EXPECT_GT(model_dropped, 0U);
}

TEST(SpscRing, TwoThreadsLoseNothingUncounted) {
  static spb::SpscRing<Record, 64> ring;
  constexpr std::uint64_t kCount = 200000;
  std::atomic<bool> done{false};
  std::uint64_t received = 0;
  std::uint64_t expected_seq_min = 0;
  bool in_order = true;
  bool payload_ok = true;
  std::thread consumer([&] {
    Record r{};
    for (;;) {
      // Read done before popping: once done is seen, an empty ring means the end.
      const bool finished = done.load(std::memory_order_acquire);
      if (!ring.try_pop(r)) {
        if (finished) break;
        continue;
      }
      in_order = in_order && r.seq >= expected_seq_min;
      expected_seq_min = r.seq + 1;
      payload_ok = payload_ok && r.payload[4] == static_cast<double>(r.seq) * 0.5;
      ++received;
    }
  });
  for (std::uint64_t i = 0; i < kCount; ++i) {
    Record r{};
    r.seq = i;
    for (double& p : r.payload) p = static_cast<double>(i) * 0.5;
    (void)ring.try_push(r);
  }
  done.store(true, std::memory_order_release);
  consumer.join();
  EXPECT_TRUE(in_order);
  EXPECT_TRUE(payload_ok);
  EXPECT_EQ(received + ring.dropped(), kCount);
  EXPECT_EQ(ring.pushed(), received);
}

}  // namespace
