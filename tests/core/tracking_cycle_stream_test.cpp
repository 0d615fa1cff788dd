// The tracking cycle on a WaypointStream, on a virtual clock with an ideal velocity-commanded
// LWA4D (phi += v dt), as tracking_cycle_test.cpp: a path streamed through a ring of 16 knots,
// fed ahead of the clock, gives the commands of the same waypoints as one offline Trajectory;
// a stream that runs dry brings the arm to rest on its last waypoint with the command bounded
// in velocity, acceleration and jerk, holds there without stopping and resumes when more
// arrive; a refused waypoint leaves the run going; an empty stream cannot start; float runs.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <vector>

#include "case_count.hpp"
#include "spb/lwa4d.hpp"
#include "spb/tracking_cycle.hpp"
#include "spb/waypoint_stream.hpp"
#include "tracking_cycle_checks.hpp"

namespace {

using Vector7 = Eigen::Matrix<double, 7, 1>;
using Traj = spb::Trajectory<spb::kDefaultTrajectoryCapacity, double>;
using Stream = spb::WaypointStream<16, double, 16>;
using OfflineCycle = spb::TrackingCycle<7, double>;
using StreamCycle = spb::TrackingCycle<7, double, Stream>;
using Output = spb::TrackingOutput<7, double>;

constexpr double kDt = 0.001;

// n random reachable waypoints 0.8-2.5 s apart (some too fast for the joints, so the governor
// slows the clock).
std::vector<spb::Waypoint<double>> reachable_path(std::mt19937& rng, int n, Vector7& start) {
  return spb::test::reachable_waypoints(rng, n, 2.5, start);
}

template <class Cycle>
struct RecordOf {
  std::vector<typename Cycle::Output> out;
  std::vector<typename Cycle::JointVector> phi;
  spb::StopReason reason = spb::StopReason::None;
};
using Record = RecordOf<StreamCycle>;

// Runs `cycle` (started) from `start` until it disables; feed(k) runs before cycle k's update.
// A finished output requests the stop Completed, as spb sim and spb run do.
template <class Cycle>
RecordOf<Cycle> simulate(Cycle& cycle, const typename Cycle::JointVector& start,
                         const std::function<void(long)>& feed, long max_cycles) {
  using Scalar = typename Cycle::JointVector::Scalar;
  RecordOf<Cycle> run;
  typename Cycle::JointVector phi = start;
  typename Cycle::Input in;
  for (long k = 0; k < max_cycles; ++k) {
    feed(k);
    in.position = phi;
    in.valid = true;
    in.stamp = std::chrono::milliseconds(k);
    in.cycle = static_cast<std::uint64_t>(k);
    typename Cycle::Output out;
    if (!run.out.empty() && run.out.back().finished) cycle.request_stop(spb::StopReason::Completed);
    cycle.update(in, out);
    if (!out.disable) phi += out.velocity * static_cast<Scalar>(kDt);
    run.out.push_back(out);
    run.phi.push_back(phi);
    if (out.disable) break;
  }
  run.reason = cycle.reason();
  return run;
}

const spb::Chain<7, double>& chain() {
  static const spb::Chain<7, double> c = spb::lwa4d_chain<double>();
  return c;
}

template <class Cycle>
void configure(Cycle& cycle) {
  ASSERT_TRUE(cycle.configure({}, {}, spb::lwa4d_limits<double>(), spb::lwa4d_nominal<double>()).ok());
}

RecordOf<OfflineCycle> offline(const std::vector<spb::Waypoint<double>>& w, const Vector7& start) {
  Traj path;
  EXPECT_TRUE(path.generate(w).ok());
  OfflineCycle cycle(chain());
  configure(cycle);
  EXPECT_TRUE(cycle.start(path).ok());
  return simulate(cycle, start, [](long) {}, 200000);
}

// Pushes w[next..] while the queue takes them; `upto`: one past the last one to push.
void push_some(Stream& stream, const std::vector<spb::Waypoint<double>>& w, std::size_t& next, std::size_t upto) {
  while (next < upto && stream.push(w[next], next + 1 == w.size()).ok()) ++next;
}

using spb::test::expect_bounded;

template <class A, class B>
double largest_difference(const A& a, const B& b) {
  double worst = 0.0;
  for (std::size_t k = 0; k < std::min(a.out.size(), b.out.size()); ++k) {
    worst = std::max(worst, (a.out[k].velocity - b.out[k].velocity).template lpNorm<Eigen::Infinity>());
    worst = std::max(worst, std::abs(a.out[k].clock_time - b.out[k].clock_time));
  }
  return worst;
}

TEST(TrackingCycleStream, FedAheadThroughSixteenKnotsGivesTheOfflineCommands) {
  std::mt19937 rng(29);
  for (int trial = 0; trial < spb::test::case_count(3); ++trial) {
    SCOPED_TRACE(trial);
    Vector7 start;
    const auto w = reachable_path(rng, 24, start);
    const auto expected = offline(w, start);
    ASSERT_EQ(expected.reason, spb::StopReason::Completed);

    Stream stream;
    StreamCycle cycle(chain());
    configure(cycle);
    std::size_t next = 0;
    push_some(stream, w, next, w.size());
    ASSERT_TRUE(cycle.start(stream).ok());
    int most_knots = 0;
    const Record run = simulate(
        cycle, start,
        [&](long) {
          push_some(stream, w, next, w.size());
          most_knots = std::max(most_knots, stream.knots_in_use());
        },
        200000);
    EXPECT_EQ(next, w.size());
    EXPECT_LE(most_knots, 16);
    EXPECT_EQ(run.reason, spb::StopReason::Completed);
    EXPECT_EQ(run.out.size(), expected.out.size());
    EXPECT_LT(largest_difference(run, expected), 1e-9);
    EXPECT_EQ(stream.refused(), 0U);
    EXPECT_EQ(stream.state(), spb::StreamState::Finished);
  }
}

TEST(TrackingCycleStream, RunningDryComesToRestOnTheLastWaypointHoldsAndResumes) {
  std::mt19937 rng(31);
  Vector7 start;
  const auto w = reachable_path(rng, 8, start);
  Stream stream;
  StreamCycle cycle(chain());
  configure(cycle);
  std::size_t next = 0;
  constexpr std::size_t kFirst = 4;  // waypoints 0-3 now, the rest after the rest
  push_some(stream, w, next, kFirst);
  ASSERT_TRUE(cycle.start(stream).ok());
  long rested_at = -1;
  long resumed_at = -1;
  const Record run = simulate(
      cycle, start,
      [&](long k) {
        if (rested_at < 0 && stream.state() == spb::StreamState::Resting) rested_at = k;
        // Two seconds at rest, then the rest of the path.
        if (rested_at >= 0 && k >= rested_at + 2000) {
          if (resumed_at < 0) resumed_at = k;
          push_some(stream, w, next, w.size());
        }
      },
      200000);
  ASSERT_GT(rested_at, 0) << "the stream never ran dry";
  ASSERT_GT(resumed_at, rested_at);
  expect_bounded(run);
  EXPECT_EQ(run.reason, spb::StopReason::Completed);
  EXPECT_GT(stream.time_shift(), 0.0);
  // At rest on waypoint 3: the reference is its pose, at rest, and the arm holds there, running.
  const Output& resting = run.out[static_cast<std::size_t>(resumed_at - 1)];
  EXPECT_EQ(resting.state, spb::TrackingState::Running);
  EXPECT_FALSE(resting.finished);
  EXPECT_EQ(resting.reference.index, static_cast<std::int32_t>(kFirst - 1));
  EXPECT_LT((resting.reference.x - w[kFirst - 1].x).norm(), 1e-12);
  EXPECT_LT(std::abs(std::abs(resting.reference.q.dot(w[kFirst - 1].q)) - 1.0), 1e-12);
  EXPECT_EQ(resting.reference.v.norm(), 0.0);
  // Holding: the position loop (k_x = 20/s) has closed, the orientation loop (k_phi = 0.5/s)
  // is closing its last few mrad.
  EXPECT_LT(resting.position_error, 1e-4);
  EXPECT_LT(resting.orientation_error, 0.01);
  EXPECT_LT(resting.velocity.lpNorm<Eigen::Infinity>(), 5e-3);
  for (long k = rested_at; k < resumed_at; ++k) {
    ASSERT_EQ(run.out[static_cast<std::size_t>(k)].state, spb::TrackingState::Running) << "cycle " << k;
  }
  // Never past waypoint 3 before the resume.
  for (long k = 0; k < resumed_at; ++k) {
    ASSERT_LE(run.out[static_cast<std::size_t>(k)].reference.index, static_cast<std::int32_t>(kFirst - 1));
  }
  const spb::Pose<double> end = chain().forward_kinematics(run.phi.back());
  EXPECT_LT((end.x - w.back().x).norm(), 1e-3);
  EXPECT_EQ(run.out.back().reference.index, static_cast<std::int32_t>(w.size() - 1));
}

TEST(TrackingCycleStream, ARefusedWaypointLeavesTheRunGoing) {
  std::mt19937 rng(37);
  Vector7 start;
  const auto w = reachable_path(rng, 10, start);
  auto run_with = [&](bool bad) {
    Stream stream;
    StreamCycle cycle(chain());
    configure(cycle);
    std::size_t next = 0;
    push_some(stream, w, next, 3);
    EXPECT_TRUE(cycle.start(stream).ok());
    bool pushed_bad = !bad;
    Record run = simulate(
        cycle, start,
        [&](long k) {
          if (k == 500 && !pushed_bad) {
            spb::Waypoint<double> nonunit = w[3];
            nonunit.q.coeffs() *= 1.5;
            pushed_bad = stream.push(nonunit).ok();
          }
          if (k > 500) push_some(stream, w, next, w.size());
        },
        200000);
    EXPECT_TRUE(pushed_bad);
    EXPECT_EQ(stream.refused(), bad ? 1U : 0U);
    if (bad) {
      EXPECT_EQ(stream.last_refusal().error(), spb::Error::NotUnitQuaternion);
    }
    return run;
  };
  const Record clean = run_with(false);
  const Record refused = run_with(true);
  EXPECT_EQ(clean.reason, spb::StopReason::Completed);
  EXPECT_EQ(refused.reason, spb::StopReason::Completed);
  ASSERT_EQ(refused.out.size(), clean.out.size());
  EXPECT_EQ(largest_difference(refused, clean), 0.0) << "the refused waypoint changed the motion";
}

TEST(TrackingCycleStream, AnEmptyStreamCannotStartAndAStartedOneWaitsInPlace) {
  Stream stream;
  StreamCycle cycle(chain());
  configure(cycle);
  EXPECT_EQ(cycle.start(stream).error(), spb::Error::TooFewWaypoints);
  // One waypoint only: the arm holds at it, running, not finished, until more come.
  const Vector7 start = spb::lwa4d_nominal<double>();
  const spb::Pose<double> p = chain().forward_kinematics(start);
  ASSERT_TRUE(stream.push(spb::Waypoint<double>{0.0, 0.3, p.x, p.q}).ok());
  ASSERT_TRUE(cycle.start(stream).ok());
  const Record run = simulate(cycle, start, [](long) {}, 1000);
  ASSERT_EQ(run.out.size(), 1000U);
  EXPECT_EQ(run.out.back().state, spb::TrackingState::Running);
  EXPECT_FALSE(run.out.back().finished);
  EXPECT_LT(run.out.back().velocity.lpNorm<Eigen::Infinity>(), 1e-9);
}

TEST(TrackingCycleStream, FloatRunsTheSameCycle) {
  using StreamF = spb::WaypointStream<16, float, 16>;
  const auto chain_f = spb::lwa4d_chain<float>();
  spb::TrackingCycle<7, float, StreamF> cycle(chain_f);
  ASSERT_TRUE(cycle.configure({}, {}, spb::lwa4d_limits<float>(), spb::lwa4d_nominal<float>()).ok());
  const Eigen::Matrix<float, 7, 1> start = spb::lwa4d_nominal<float>();
  const spb::Pose<float> p0 = chain_f.forward_kinematics(start);
  StreamF stream;
  ASSERT_TRUE(stream.push({0.0F, 0.5F, p0.x, p0.q}).ok());
  ASSERT_TRUE(cycle.start(stream).ok());
  const Eigen::Vector3f target = p0.x + Eigen::Vector3f(0.05F, 0.02F, -0.03F);
  const auto run = simulate(
      cycle, start,
      [&](long k) {
        if (k == 700) {
          ASSERT_TRUE(stream.push({2.0F, 0.5F, target, p0.q}, true).ok());
        }
      },
      6000);
  ASSERT_FALSE(run.out.empty());
  EXPECT_TRUE(run.out.back().disable);
  EXPECT_EQ(run.reason, spb::StopReason::Completed);
  float worst = 0.0F;
  for (const auto& o : run.out) worst = std::max(worst, o.position_error);
  EXPECT_LT(worst, 1e-3F);
  EXPECT_LT((chain_f.forward_kinematics(run.phi.back()).x - target).norm(), 1e-3F);
}

}  // namespace
