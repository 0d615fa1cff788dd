// JointMoveCycle, the move to a start configuration one cycle at a time: from several
// configurations of the LWA4D (one next to a position limit, one beyond it) to a target, every
// command within the velocity, acceleration and jerk limits from the first cycle to the last,
// no joint past its limits, arrival on the target within the tolerance shortly after the
// planned minimum time; a stop comes to rest within the same bounds; bad input gets its error;
// no heap.

#include "spb/joint_move_cycle.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

#include "alloc_counter.hpp"
#include "spb/lwa4d.hpp"

namespace {

template <class Scalar>
using Vector7 = Eigen::Matrix<Scalar, 7, 1>;

template <class Scalar>
Vector7<Scalar> degrees(double a, double b, double c, double d, double e, double f, double g) {
  Vector7<Scalar> v;
  v << Scalar(a), Scalar(b), Scalar(c), Scalar(d), Scalar(e), Scalar(f), Scalar(g);
  return v * static_cast<Scalar>(M_PI / 180.0);
}

struct MoveRun {
  double arrival = -1;   // s
  double planned = 0;    // s
  double worst_velocity = 0, worst_acceleration = 0, worst_jerk = 0;  // shares of the limits
  double final_error = 0;
  spb::JointMoveState state = spb::JointMoveState::Idle;
};

// An ideal velocity-controlled arm (the command integrated) moved from `from` to `to`; stops
// at `stop_at` s when >= 0. With `max_gap` > 1 the host stalls: about one cycle in ten comes
// 2 to max_gap periods after the last (a fixed pseudo-random sequence), the arm holding the
// last command through the gap and the cycle called with dt = the gap, as spb run does; the
// bounds are then those the drives see, each change over the gap it spans. The measurement
// then also comes 8 ms late, as over a CANopen bus, so the feedback works.
template <class Scalar>
MoveRun move(const Vector7<Scalar>& from, const Vector7<Scalar>& to, double stop_at = -1, int max_gap = 1) {
  const auto limits = spb::lwa4d_limits<Scalar>();
  spb::JointMoveCycle<7, Scalar> cycle;
  MoveRun r;
  EXPECT_TRUE(cycle.start(from, to, limits).ok());
  r.planned = static_cast<double>(cycle.move().duration());
  Vector7<Scalar> phi = from;
  Vector7<Scalar> last_v = Vector7<Scalar>::Zero();
  Vector7<Scalar> last_a = Vector7<Scalar>::Zero();
  typename spb::JointMoveCycle<7, Scalar>::Output out;
  const double period = 0.001;
  double dt = period;
  std::uint32_t seed = 12345;
  int k = 0;
  constexpr int kLag = 8;         // periods
  Vector7<Scalar> past[kLag];     // the arm at each of the last kLag periods
  for (auto& p : past) p = from;
  for (int n = 0; n < 200000; ++n) {
    const Vector7<Scalar>& measured = max_gap > 1 ? past[k % kLag] : phi;
    cycle.update(measured, stop_at >= 0 && k * period >= stop_at, out, Scalar(dt));
    const Vector7<Scalar> a = (out.velocity - last_v) / Scalar(dt);
    for (int i = 0; i < 7; ++i) {
      r.worst_velocity = std::max(r.worst_velocity, std::abs(double(out.velocity(i))) / double(limits.velocity(i)));
      r.worst_acceleration = std::max(r.worst_acceleration, std::abs(double(a(i))) / double(limits.acceleration(i)));
      r.worst_jerk = std::max(r.worst_jerk, std::abs(double(a(i) - last_a(i))) / dt / double(limits.jerk(i)));
      // Inside the limits, or (starting beyond one) never further out.
      const Scalar out_by = std::max(phi(i) - limits.upper(i), limits.lower(i) - phi(i));
      const Scalar started = std::max(from(i) - limits.upper(i), limits.lower(i) - from(i));
      EXPECT_LE(out_by, std::max(Scalar(0), started) + Scalar(1e-6)) << "joint " << i + 1 << " at " << k * period;
    }
    last_v = out.velocity;
    last_a = a;
    int gap = 1;
    if (max_gap > 1) {
      seed = seed * 1664525u + 1013904223u;
      if ((seed >> 8) % 10 == 0) gap = 2 + static_cast<int>((seed >> 16) % static_cast<std::uint32_t>(max_gap - 1));
    }
    dt = period * gap;
    for (int j = 0; j < gap; ++j) past[(k + j) % kLag] = phi + out.velocity * Scalar(period * j);
    phi += out.velocity * Scalar(dt);
    k += gap;
    if (out.state == spb::JointMoveState::Arrived || out.state == spb::JointMoveState::Stopped) {
      r.arrival = k * period;
      break;
    }
  }
  const double dt_end = period;
  // The command after the end is zero: that last step must be within the bounds too.
  cycle.update(phi, false, out);
  EXPECT_EQ(out.velocity, Vector7<Scalar>::Zero());
  for (int i = 0; i < 7; ++i) {
    const double a = std::abs(double(last_v(i))) / dt_end;
    r.worst_acceleration = std::max(r.worst_acceleration, a / double(limits.acceleration(i)));
    r.worst_jerk = std::max(r.worst_jerk, std::abs(a - double(last_a(i))) / dt_end / double(limits.jerk(i)));
  }
  r.final_error = double((to - phi).cwiseAbs().maxCoeff());
  r.state = cycle.state();
  return r;
}

TEST(JointMoveCycle, ArrivesFromSeveralConfigurationsWithinEveryBound) {
  const auto limits = spb::lwa4d_limits<double>();
  const Vector7<double> target = degrees<double>(0, 34.4, 0, 68.8, 0, 51.6, 0);
  Vector7<double> near_limit = degrees<double>(0, 0, 0, 0, 0, 0, 0);
  near_limit(1) = limits.upper(1) - 0.002;  // joint 2, 2 mrad from its limit
  Vector7<double> beyond = degrees<double>(10, 0, 0, 0, 0, 0, 0);
  beyond(3) = limits.lower(3) - 0.01;       // joint 4 past its limit (where another tool left it)
  const Vector7<double> starts[] = {degrees<double>(0, 0, 0, 0, 0, 0, 0), degrees<double>(-120, -60, 90, -30, 150, -100, 160),
                                    near_limit, beyond, target};
  for (const auto& from : starts) {
    const MoveRun r = move(from, target);
    EXPECT_EQ(r.state, spb::JointMoveState::Arrived);
    EXPECT_LE(r.worst_velocity, 1.0 + 1e-9);
    EXPECT_LE(r.worst_acceleration, 1.0 + 1e-6);
    EXPECT_LE(r.worst_jerk, 1.0 + 1e-6);
    EXPECT_LE(r.final_error, 2e-4);
    EXPECT_GE(r.arrival, r.planned);
    EXPECT_LE(r.arrival, r.planned + 0.05) << "planned " << r.planned;
    std::printf("planned %.3f s, arrived %.3f s, peaks: velocity %.1f %%, acceleration %.1f %%, jerk %.1f %%\n",
                r.planned, r.arrival, 100 * r.worst_velocity, 100 * r.worst_acceleration, 100 * r.worst_jerk);
  }
}

// A loaded host that skips releases (gaps of up to 60 ms): every command, as the drives see
// it over each gap, stays within the limits, and the move still arrives.
TEST(JointMoveCycle, ArrivesWithinEveryBoundWhenTheHostSkipsReleases) {
  const Vector7<double> target = degrees<double>(0, 34.4, 0, 68.8, 0, 51.6, 0);
  const Vector7<double> starts[] = {degrees<double>(0, 0, 0, 0, 0, 0, 0), degrees<double>(-120, -60, 90, -30, 150, -100, 160)};
  for (const auto& from : starts) {
    for (const double stop_at : {-1.0, 1.5}) {
      const MoveRun r = move(from, target, stop_at, 60);
      EXPECT_EQ(r.state, stop_at < 0 ? spb::JointMoveState::Arrived : spb::JointMoveState::Stopped);
      EXPECT_LE(r.worst_velocity, 1.0 + 1e-9);
      EXPECT_LE(r.worst_acceleration, 1.0 + 1e-6);
      EXPECT_LE(r.worst_jerk, 1.0 + 1e-6);
      std::printf("with stalls: planned %.3f s, ended %.3f s, peaks: velocity %.2f %%, acceleration %.2f %%, jerk %.2f %%\n",
                  r.planned, r.arrival, 100 * r.worst_velocity, 100 * r.worst_acceleration, 100 * r.worst_jerk);
    }
  }
}

TEST(JointMoveCycle, FloatArrivesWithinEveryBound) {
  const MoveRun r = move<float>(degrees<float>(0, 0, 0, 0, 0, 0, 0), degrees<float>(0, 34.4f, 0, 68.8f, 0, 51.6f, 0));
  EXPECT_EQ(r.state, spb::JointMoveState::Arrived);
  EXPECT_LE(r.worst_velocity, 1.0 + 1e-5);
  EXPECT_LE(r.worst_acceleration, 1.0 + 1e-3);
  EXPECT_LE(r.worst_jerk, 1.0 + 1e-3);
}

TEST(JointMoveCycle, AStopComesToRestWithinTheBounds) {
  const MoveRun r = move<double>(degrees<double>(0, 0, 0, 0, 0, 0, 0), degrees<double>(60, 34.4, -40, 68.8, 30, 51.6, 90), 1.0);
  EXPECT_EQ(r.state, spb::JointMoveState::Stopped);
  EXPECT_LT(r.arrival, 1.0 + 1.0);
  EXPECT_LE(r.worst_velocity, 1.0 + 1e-9);
  EXPECT_LE(r.worst_acceleration, 1.0 + 1e-6);
  EXPECT_LE(r.worst_jerk, 1.0 + 1e-6);
}

TEST(JointMoveCycle, BadInputGetsItsError) {
  spb::JointMoveCycle<7, double> cycle;
  const auto limits = spb::lwa4d_limits<double>();
  const Vector7<double> zero = Vector7<double>::Zero();
  Vector7<double> target = zero;
  target(3) = 2.5;
  EXPECT_EQ(cycle.start(zero, target, limits), spb::Status(spb::Error::JointLimit, 3));
  EXPECT_EQ(cycle.state(), spb::JointMoveState::Idle);
  target(3) = std::nan("");
  EXPECT_EQ(cycle.start(zero, target, limits), spb::Status(spb::Error::NonFinite, 3));
  spb::JointMoveCycleConfig<double> config;
  config.period = 0;
  EXPECT_EQ(cycle.start(zero, zero, limits, config), spb::Status(spb::Error::InvalidArgument));
  config.period = INFINITY;
  EXPECT_EQ(cycle.start(zero, zero, limits, config), spb::Status(spb::Error::NonFinite));
  spb::JointMoveCycle<7, double>::Output out;
  cycle.update(zero, false, out);
  EXPECT_EQ(out.state, spb::JointMoveState::Idle);
  EXPECT_EQ(out.velocity, zero);
  // A non-finite measurement while moving stops (through the filter).
  ASSERT_TRUE(cycle.start(zero, Vector7<double>::Constant(0.3), limits).ok());
  for (int k = 0; k < 300; ++k) cycle.update(zero + out.velocity * 0.001, false, out);
  Vector7<double> bad = zero;
  bad(0) = std::nan("");
  cycle.update(bad, false, out);
  EXPECT_EQ(out.state, spb::JointMoveState::Stopping);
  EXPECT_TRUE(out.velocity.allFinite());
}

TEST(JointMoveCycle, CyclesAllocateNothing) {
  static spb::JointMoveCycle<7, double> cycle;
  const auto limits = spb::lwa4d_limits<double>();
  Vector7<double> phi = Vector7<double>::Zero();
  spb::JointMoveCycle<7, double>::Output out;
  spb::test::AllocationCounter allocations;
  Eigen::internal::set_is_malloc_allowed(false);
  const bool ok = cycle.start(phi, Vector7<double>::Constant(0.2), limits).ok();
  for (int k = 0; k < 3000; ++k) {
    cycle.update(phi, false, out);
    phi += out.velocity * 0.001;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(allocations.count(), 0u);
  EXPECT_TRUE(ok);
  EXPECT_EQ(out.state, spb::JointMoveState::Arrived);
}

}  // namespace
