// No heap in the trajectory core: generation plus 10^6 samples (cursor marching, random access
// and every evaluation level) make zero allocations, counted by alloc_counter and refused by
// Eigen's runtime malloc check (tests build with EIGEN_RUNTIME_NO_MALLOC).
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "alloc_counter.hpp"
#include "spb/trajectory.hpp"

namespace spb::test {
namespace {

template <class Scalar>
std::array<Waypoint<Scalar>, kDefaultTrajectoryCapacity> waypoints() {
  std::array<Waypoint<Scalar>, kDefaultTrajectoryCapacity> w{};
  for (int i = 0; i < kDefaultTrajectoryCapacity; ++i) {
    const double s = static_cast<double>(i);
    auto& p = w[static_cast<std::size_t>(i)];
    p.t = Scalar(0.5 * s);
    p.tb = Scalar(0.2);
    p.x = Eigen::Vector3d(std::sin(s), std::cos(0.5 * s), 0.1 * s).cast<Scalar>();
    const Eigen::Vector3d axis = Eigen::Vector3d(std::sin(1.3 * s), 1.0, std::cos(0.7 * s)).normalized();
    p.q = Eigen::Quaterniond(Eigen::AngleAxisd(0.4 * s, axis)).cast<Scalar>();
    if (i % 7 == 3) p.q.coeffs() = -p.q.coeffs();
    if (i % 11 == 5) p.q = w[static_cast<std::size_t>(i - 1)].q;
  }
  return w;
}

template <class Scalar>
void run_without_heap(const char* label) {
  // Static storage: the object itself lives outside the heap, as in firmware.
  static Trajectory<kDefaultTrajectoryCapacity, Scalar> trajectory;
  const auto w = waypoints<Scalar>();
  constexpr long kSamples = 1'000'000;
  double checksum = 0;
  const AllocationCounter counter;
  Eigen::internal::set_is_malloc_allowed(false);
  const Status status = trajectory.generate(w);
  TrajectoryCursor cursor;
  TrajectoryCursor cursor_velocity;
  const double t0 = double(trajectory.start_time()) - 0.5;
  const double span = double(trajectory.end_time()) - t0 + 1.0;
  for (long k = 0; k < kSamples; ++k) {
    const Scalar t = Scalar(t0 + span * double(k) / double(kSamples));
    const Sample<Scalar> s = k % 1000 == 999 ? trajectory.sample(Scalar(t0 + span * double(k % 977) / 977.0))
                             : k % 4 == 1    ? trajectory.template evaluate<Eval::Velocity>(t, cursor_velocity)
                                             : trajectory.sample(t, cursor);
    checksum += double(s.q.w() + s.omega.x() + s.alpha.y() + s.x.z());
  }
  Eigen::internal::set_is_malloc_allowed(true);
  const std::size_t allocations = counter.count();
  ASSERT_TRUE(status.ok()) << to_string(status.error());
  EXPECT_TRUE(std::isfinite(checksum));
  EXPECT_EQ(allocations, 0u);
  std::printf("[%s] generation (64 waypoints) + %ld samples: %zu heap allocations\n", label, kSamples, allocations);
}

TEST(TrajectoryNoHeap, CounterSeesAllocations) {
  const AllocationCounter counter;
  auto p = std::make_unique<std::vector<double>>(100, 1.0);
  EXPECT_GE(counter.count(), 2u) << "the counter must see operator new, or the tests below prove nothing";
  EXPECT_EQ(p->size(), 100u);
}

TEST(TrajectoryNoHeap, DoubleGenerationAndMillionSamples) { run_without_heap<double>("double"); }

TEST(TrajectoryNoHeap, FloatGenerationAndMillionSamples) { run_without_heap<float>("float"); }

}  // namespace
}  // namespace spb::test
