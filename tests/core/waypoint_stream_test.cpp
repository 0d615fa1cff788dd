// WaypointStream: a long path streamed through a small ring gives the offline trajectory's
// reference (against one offline trajectory holding every waypoint, and against the shipped
// capacity on overlapping sub-ranges where such a sub-range's trajectory is the same path); a
// starved stream stops on the path exactly at its last waypoint with bounded deceleration and
// resumes continuously; a producer thread; bad waypoints refused with their error and the
// stream unchanged; no heap.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"
#include "case_count.hpp"
#include "spb/quaternion.hpp"
#include "spb/trajectory.hpp"
#include "spb/waypoint_stream.hpp"
#include "trajectory_random.hpp"

namespace spb::test {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// n waypoints 0.1-0.4 s apart, random rotations (random_step: up to 180 degrees, q / -q
// neighbours, repeats), a random walk in position, blends random up to 99.9 % of their room.
template <class Scalar = double>
std::vector<Waypoint<Scalar>> long_path(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<double> t(static_cast<std::size_t>(n));
  std::vector<double> d(static_cast<std::size_t>(n - 1));
  t[0] = 1.0;
  for (int i = 0; i + 1 < n; ++i) {
    d[std::size_t(i)] = 0.1 + 0.3 * unit(rng);
    t[std::size_t(i + 1)] = t[std::size_t(i)] + d[std::size_t(i)];
  }
  std::vector<Waypoint<Scalar>> w(static_cast<std::size_t>(n));
  Eigen::Quaterniond q = Eigen::Quaterniond::UnitRandom();
  Eigen::Vector3d x(0.4, 0.0, 0.5);
  for (int i = 0; i < n; ++i) {
    const auto ui = std::size_t(i);
    const double room = blend_room(d, i, n);
    const double share = unit(rng) < 0.1 ? 0.999 : 0.05 + 0.94 * unit(rng);
    w[ui].t = Scalar(t[ui]);
    w[ui].tb = Scalar(share * (i == 0 || i == n - 1 ? room : 2 * room) * 0.999);
    if (i > 0 && unit(rng) > 0.1) x += 0.05 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    w[ui].x = x.cast<Scalar>();
    Eigen::Quaterniond next = q;
    w[ui].q = i == 0 ? q.cast<Scalar>() : random_step<Scalar>(rng, q, next);
    q = next;
  }
  return w;
}

Waypoint<double> wp(double t, double tb, const Eigen::Vector3d& x, const Eigen::Quaterniond& q) {
  Waypoint<double> w;
  w.t = t;
  w.tb = tb;
  w.x = x;
  w.q = q;
  return w;
}

Eigen::Quaterniond rot(double angle, const Eigen::Vector3d& axis) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis.normalized()));
}

// Largest difference of every field, relative to 1 + 1e-3 of the size of the derivatives (q as
// is: both sides align signs the same way).
template <class Scalar>
double difference(const Sample<Scalar>& a, const Sample<Scalar>& b) {
  return std::max({double((a.x - b.x).norm()), double((a.q.coeffs() - b.q.coeffs()).norm()),
                   double((a.v - b.v).norm()), double((a.omega - b.omega).norm()), double((a.a - b.a).norm()),
                   double((a.alpha - b.alpha).norm()), double((a.jerk - b.jerk).norm()),
                   double((a.angular_jerk - b.angular_jerk).norm())}) /
         (1.0 + std::max(double(b.a.norm() + b.alpha.norm()), double(b.jerk.norm() + b.angular_jerk.norm())) * 1e-3);
}

// Sample instants: a grid of `step` plus every blend start, blend end and waypoint of the offline
// trajectory (where pieces meet), over [t0 - 0.1, tn + 0.1].
template <int C, class Scalar>
std::vector<double> instants(const Trajectory<C, Scalar>& tr, double step) {
  std::vector<double> t;
  for (double s = double(tr.start_time()) - 0.1; s <= double(tr.end_time()) + 0.1; s += step) t.push_back(s);
  for (int p = 0; p < tr.piece_count(); ++p) t.push_back(double(tr.piece_start(p)));
  for (int i = 0; i < tr.size(); ++i) t.push_back(double(tr.waypoint(i).t));
  std::sort(t.begin(), t.end());
  return t;
}

TEST(WaypointStream, TenThousandWaypointsThroughSixteenKnotsMatchTheOfflineTrajectory) {
  for (const BlendProfile profile : {BlendProfile::Parabolic, BlendProfile::C2}) {
    constexpr int kN = 10'000;
    const std::vector<Waypoint<double>> w = long_path(kN, profile == BlendProfile::C2 ? 7u : 3u);
    // One offline trajectory that holds every waypoint (static: 4 MiB).
    static Trajectory<kN, double> offline;
    ASSERT_TRUE(offline.generate(w, profile).ok());
    static WaypointStream<16, double, 16> stream;
    stream.reset(profile);
    std::size_t pushed = 0;
    double worst = 0;
    int max_knots = 0;
    for (const double t : instants(offline, 0.01)) {
      // The producer stays ahead: the queue is kept full.
      while (pushed < w.size() && stream.push(w[pushed], pushed + 1 == w.size()).ok()) ++pushed;
      const Sample<double> s = stream.sample(t);
      const Sample<double> o = offline.sample(t);
      ASSERT_EQ(s.region, o.region) << "t = " << t;
      ASSERT_EQ(s.index, o.index) << "t = " << t;
      worst = std::max(worst, difference(s, o));
      max_knots = std::max(max_knots, stream.knots_in_use());
      ASSERT_LE(worst, 1e-12) << "t = " << t;
    }
    EXPECT_EQ(pushed, w.size());
    EXPECT_EQ(stream.refused(), 0u);
    EXPECT_EQ(stream.state(), StreamState::Finished);
    EXPECT_EQ(stream.time_shift(), 0.0);
    EXPECT_LE(max_knots, 16);
    std::printf("[ stream ] %s: 10,000 waypoints through 16 knots, worst difference %.3g, at most %d knots held\n",
                profile == BlendProfile::C2 ? "c2" : "parabolic", worst, max_knots);
  }
}

// The shipped capacity (64) holds a sub-range [a, a + 63] of the path. Its trajectory starts
// and ends at rest, so it is the same path as the whole only from the end of the blend around
// a + 1 (the first segment that does not touch the sub-range's virtual start) to the start of
// the blend around a + 62 (the last), and from t0 for the first sub-range, to tn for the last.
// Sub-ranges overlapping by 4 waypoints cover the path; each is compared where it exists.
TEST(WaypointStream, MatchesTheShippedCapacityOnOverlappingSubRangesWhereTheyAreTheSamePath) {
  constexpr int kN = 10'000;
  constexpr int kWindow = kDefaultTrajectoryCapacity;
  std::vector<Waypoint<double>> w = long_path(kN, 11u);
  // Quaternions normalised and sign-aligned along the whole path first, as the stream and
  // Trajectory do: a sub-range then starts with the sign the whole path gives its first
  // waypoint (at an exact 180 degree step q_(k-1).q_k is +-1e-17, and the sign chosen there
  // picks the direction of the turn).
  // The decision is taken on what the library computes from what it is given: the input
  // normalised once here, normalised again by the library (not always the same last bit).
  Eigen::Vector4d previous = Eigen::Vector4d::Zero();
  for (auto& p : w) {
    p.q.coeffs() /= p.q.norm();
    Eigen::Vector4d used = p.q.coeffs() / p.q.norm();
    if (used.dot(previous) < 0) {
      p.q.coeffs() = -p.q.coeffs();
      used = -used;
    }
    previous = used;
  }
  static Trajectory<kWindow, double> window;
  static WaypointStream<16, double, 16> stream;
  stream.reset();
  std::size_t pushed = 0;
  double worst = 0;
  long compared = 0;
  double last = -1.0;
  for (int a = 0; a + 1 < kN; a += kWindow - 4) {
    const int b = std::min(a + kWindow - 1, kN - 1);
    // The sub-range's ends start and stop at rest ([t, t + tb], [t - tb, t]): their blends are
    // shortened to fit, which changes nothing where the sub-range is compared.
    std::vector<Waypoint<double>> sub(w.begin() + a, w.begin() + b + 1);
    const std::size_t m = sub.size() - 1;
    sub[0].tb = std::min(sub[0].tb, 0.999 * (sub[1].t - 0.5 * sub[1].tb - sub[0].t));
    sub[m].tb = std::min(sub[m].tb, 0.999 * (sub[m].t - sub[m - 1].t - 0.5 * sub[m - 1].tb));
    if (a == 0) sub[0].tb = w[0].tb;
    if (b == kN - 1) sub[m].tb = w.back().tb;
    ASSERT_TRUE(window.generate(sub).ok());
    const double from = a == 0 ? double(w[0].t) : double(window.piece_start(3));  // linear region after a + 1
    // Up to, not including, the start of the blend around b - 1 (where the acceleration of the
    // parabolic profile steps to the sub-range's own); the last sub-range to the end and after.
    const double to = b == kN - 1 ? double(w[std::size_t(b)].t) + 1.0 : double(window.piece_start(2 * (b - a - 1)));
    for (const double t : instants(window, 0.01)) {
      if (t < from || t >= to || t <= last) continue;  // sub-ranges overlap; the clock goes forward
      last = t;
      while (pushed < w.size() && stream.push(w[pushed], pushed + 1 == w.size()).ok()) ++pushed;
      const Sample<double> s = stream.sample(t);
      const Sample<double> o = window.sample(t);
      ASSERT_EQ(s.region, o.region) << "t = " << t;
      ASSERT_EQ(s.index, o.index + a) << "t = " << t;
      worst = std::max(worst, difference(s, o));
      ASSERT_LE(worst, 1e-12) << "t = " << t;
      ++compared;
    }
    if (b == kN - 1) break;
  }
  EXPECT_LE(worst, 1e-12);
  EXPECT_EQ(stream.state(), StreamState::Finished);
  std::printf("[ stream ] against 64-waypoint sub-ranges: %ld samples, worst difference %.3g\n", compared, worst);
}

TEST(WaypointStream, FloatStreamMatchesTheOfflineTrajectory) {
  const std::vector<Waypoint<float>> w = long_path<float>(60, 5u);
  static Trajectory<64, float> offline;
  ASSERT_TRUE(offline.generate(w).ok());
  static WaypointStream<8, float, 8> stream;
  std::size_t pushed = 0;
  double worst = 0;
  for (const double t : instants(offline, 0.002)) {
    while (pushed < w.size() && stream.push(w[pushed], pushed + 1 == w.size()).ok()) ++pushed;
    const Sample<float> s = stream.sample(float(t));
    const Sample<float> o = offline.sample(float(t));
    worst = std::max(worst, difference(s, o));
  }
  EXPECT_LE(worst, 1e-5);
  EXPECT_EQ(stream.state(), StreamState::Finished);
}

// A stream that runs dry after waypoint 3 stops on the line (and great circle) from 2 to 3,
// never past 3, exactly on it, with |a| <= |v_in| / tb3 (parabolic) or 1.5 |v_in| / tb3 (C2);
// then resumes from rest continuously when more waypoints arrive, at the producer's speed.
TEST(WaypointStream, StarvedStreamStopsOnThePathAtTheLastWaypointAndResumes) {
  for (const BlendProfile profile : {BlendProfile::Parabolic, BlendProfile::C2}) {
    const std::vector<Waypoint<double>> w = {
        wp(0.0, 0.4, {0.4, 0.0, 0.5}, rot(0.0, {0, 0, 1})),
        wp(1.0, 0.4, {0.4, 0.2, 0.5}, rot(0.6, {0, 0, 1})),
        wp(2.0, 0.4, {0.5, 0.2, 0.6}, rot(0.9, {1, 1, 0})),
        wp(3.0, 0.5, {0.5, 0.4, 0.4}, rot(1.5, {0, 1, 1})),
        wp(4.0, 0.4, {0.3, 0.4, 0.4}, rot(1.0, {1, 0, 1})),
        wp(5.0, 0.4, {0.3, 0.2, 0.5}, rot(0.5, {1, 0, 0})),
    };
    WaypointStream<8, double> stream(profile);
    for (int i = 0; i < 4; ++i) ASSERT_TRUE(stream.append(w[std::size_t(i)]).ok());
    const Eigen::Vector3d v_in = (w[3].x - w[2].x) / (w[3].t - w[2].t);
    const double theta = quat_angle(w[2].q, w[3].q);
    const double bound = (profile == BlendProfile::C2 ? 1.5 : 1.0) * v_in.norm() / w[3].tb;
    EXPECT_DOUBLE_EQ(stream.stop_time(), 3.25);
    constexpr double dt = 0.001;
    Sample<double> prev = stream.sample(0.0);
    double last_along = 0;
    double worst_line = 0;
    double worst_a = 0;
    double max_a = 0;
    double max_jump_x = 0;
    double max_jump_v = 0;
    double resumed_at = -1;
    bool appended = false;
    for (int k = 1; k <= 7000; ++k) {
      const double t = k * dt;
      if (!appended && t >= 4.0) {  // 0.75 s after the stop: two more waypoints
        ASSERT_EQ(stream.state(), StreamState::Resting);
        ASSERT_TRUE(stream.append(w[4]).ok());
        ASSERT_TRUE(stream.append(w[5], true).ok());
        appended = true;
      }
      const Sample<double> s = stream.sample(t);
      max_jump_x = std::max(max_jump_x, (s.x - prev.x).norm());
      max_jump_v = std::max(max_jump_v, (s.v - prev.v).norm());
      if (t > 2.7505 && t < 3.2495) {  // the stop blend
        EXPECT_EQ(stream.state(), StreamState::Starving) << t;
        const Eigen::Vector3d from = s.x - w[2].x;
        const double along = from.dot(v_in) / v_in.squaredNorm();
        worst_line = std::max(worst_line, (from - along * v_in).norm());
        EXPECT_LE(along, 1.0 + 1e-12) << t;
        EXPECT_GE(along, last_along - 1e-12) << t;  // never backwards
        last_along = along;
        // On the great circle from q2 to q3, between them.
        worst_line = std::max(worst_line, std::abs(quat_angle(w[2].q, s.q) + quat_angle(s.q, w[3].q) - theta));
        worst_a = std::max(worst_a, s.a.norm() - bound);
        max_a = std::max(max_a, s.a.norm());
      }
      if (t > 3.2505 && t < 3.9995) {
        EXPECT_EQ(stream.state(), StreamState::Resting) << t;
        EXPECT_EQ((s.x - w[3].x).norm(), 0.0);
        EXPECT_LE((s.q.coeffs() - w[3].q.coeffs()).norm(), 1e-15);
        EXPECT_EQ(s.v.norm() + s.omega.norm(), 0.0);
      }
      if (resumed_at < 0 && s.v.norm() > 0 && t > 3.25) resumed_at = t;
      prev = s;
    }
    EXPECT_LE(worst_line, 1e-9);
    EXPECT_LE(worst_a, 1e-12);
    // Resumed from rest with a start blend of tb3 at the last sample, 3.999: waypoint 4 comes
    // 1 s after the virtual knot at 4.249, the producer's segment duration kept.
    EXPECT_NEAR(stream.time_shift(), 1.249, 1e-12);  // from the last sample at rest, 3.999
    EXPECT_NEAR(resumed_at, 4.0, 1e-9);
    EXPECT_EQ(stream.state(), StreamState::Finished);
    const Sample<double> end = stream.sample(7.0);
    EXPECT_LE((end.x - w[5].x).norm(), 1e-15);
    // Continuity over 1 ms: no jump beyond what the motion covers.
    EXPECT_LE(max_jump_x, 0.5 * dt);
    EXPECT_LE(max_jump_v, 5.0 * dt);
    std::printf("[ stream ] %s stop: |a| at most %.3f m/s^2 (bound %.3f), off the path %.2g\n",
                profile == BlendProfile::C2 ? "c2" : "parabolic", max_a, bound, worst_line);
  }
}

// A producer thread pushes 1,000 waypoints while the sampling thread runs through them at
// 1 ms steps of clock time (as fast as it can), first waiting for the producer (as a real loop
// would not) only so that the comparison with the offline trajectory holds; then never waiting,
// with a producer that, every 50 waypoints, waits until the stream has run dry and come to rest:
// the reference stays continuous and ends on the last waypoint however often it stopped.
TEST(WaypointStream, ProducerThreadFeedsTheSamplingThread) {
  constexpr int kN = 1'000;
  const std::vector<Waypoint<double>> w = long_path(kN, 21u);
  static Trajectory<kN, double> offline;
  ASSERT_TRUE(offline.generate(w).ok());
  for (const bool wait : {true, false}) {
    static WaypointStream<16, double, 8> stream;
    stream.reset();
    std::atomic<int> produced{0};
    std::atomic<bool> quit{false};
    std::atomic<int> rests{0};  // times the stream came to rest for want of waypoints
    std::thread producer([&] {
      for (int i = 0; i < kN; ++i) {
        while (!stream.push(w[std::size_t(i)], i + 1 == kN).ok()) {
          if (quit.load()) return;
          std::this_thread::sleep_for(std::chrono::microseconds(50));
        }
        produced.store(i + 1, std::memory_order_release);
        if (!wait && i % 50 == 25) {  // held up until the stream has run dry and come to rest
          const int seen = rests.load();
          while (rests.load() == seen && !quit.load()) std::this_thread::sleep_for(std::chrono::microseconds(50));
        }
      }
    });
    double worst = 0;
    double max_jump_x = 0;
    Sample<double> prev = detail::rest_sample<double>(Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity(), Region::Hold, -1);
    bool started = false;
    int next = 0;  // first waypoint whose time is ahead of t + 1 s
    long starving = 0;
    bool was_resting = false;
    // Clock time runs on while the stream rests, as fast as this thread runs: no bound on it.
    for (double t = 0.0; stream.state() != StreamState::Finished && t < 1e7; t += 0.001) {
      if (wait) {
        while (next < kN && double(w[std::size_t(next)].t) < t + 1.0) ++next;
        while (produced.load(std::memory_order_acquire) < std::min(next + 1, kN)) std::this_thread::yield();
      }
      const Sample<double> s = stream.sample(t);
      if (wait) worst = std::max(worst, difference(s, offline.sample(t)));
      if (started) max_jump_x = std::max(max_jump_x, (s.x - prev.x).norm());
      started = stream.state() != StreamState::Empty;
      if (stream.state() == StreamState::Starving) ++starving;
      const bool resting = stream.state() == StreamState::Resting;
      if (resting && !was_resting) rests.fetch_add(1);
      if (resting) std::this_thread::sleep_for(std::chrono::microseconds(20));  // idle as a loop would
      was_resting = resting;
      prev = s;
    }
    quit.store(true);
    producer.join();
    EXPECT_EQ(stream.state(), StreamState::Finished);
    EXPECT_EQ(stream.refused(), 0u);
    EXPECT_LE((prev.x - w.back().x).norm(), 1e-12);
    EXPECT_LE(max_jump_x, 0.01);  // the path's speed times 1 ms, with room
    if (wait) {
      EXPECT_LE(worst, 1e-12);
      EXPECT_EQ(stream.time_shift(), 0.0);
    } else {
      EXPECT_GE(rests.load(), kN / 50);
      EXPECT_GT(starving, 0);
    }
    std::printf("[ stream ] producer thread (%s): %d waypoints, %ld starving cycles, shift %.3f s, worst %.3g\n",
                wait ? "consumer waits" : "consumer free", kN, starving, stream.time_shift(), worst);
  }
}

// Each bad waypoint is refused with its own error and index; the stream then samples exactly
// what a stream that never saw it samples.
TEST(WaypointStream, BadWaypointsAreRefusedAndTheStreamRunsOnUnchanged) {
  const std::vector<Waypoint<double>> w = long_path(12, 2u);
  WaypointStream<16, double> stream;
  WaypointStream<16, double> clean;
  for (int i = 0; i < 6; ++i) {
    ASSERT_TRUE(stream.append(w[std::size_t(i)]).ok());
    ASSERT_TRUE(clean.append(w[std::size_t(i)]).ok());
  }
  const double t_mid = 0.5 * (double(w[2].t) + double(w[3].t));
  (void)stream.sample(t_mid);
  (void)clean.sample(t_mid);
  Waypoint<double> bad = w[6];
  bad.q.coeffs() *= 1.01;
  EXPECT_EQ(stream.append(bad), Status(Error::NotUnitQuaternion, 6));
  bad = w[6];
  bad.t = w[5].t;  // not after the previous one: in the past of the stream
  EXPECT_EQ(stream.append(bad), Status(Error::NonIncreasingTime, 7));
  bad.t = w[2].t;
  EXPECT_EQ(stream.append(bad), Status(Error::NonIncreasingTime, 8));
  bad = w[6];
  bad.tb = 2.0 * (w[6].t - w[5].t);  // the blend cannot fit after the previous one's
  EXPECT_EQ(stream.append(bad), Status(Error::BlendOverlap, 9));
  bad = w[6];
  bad.x.y() = kNaN;
  EXPECT_EQ(stream.append(bad), Status(Error::NonFinite, 10));
  bad = w[6];
  bad.tb = 0.0;
  EXPECT_EQ(stream.append(bad), Status(Error::NonPositiveBlend, 11));
  bad = w[6];
  bad.tb = w[6].t - w[5].t;  // fits as an interior waypoint, not as the path's end ([t - tb, t])
  EXPECT_EQ(stream.append(bad, true), Status(Error::BlendOverlap, 12));
  // Through the queue: refused when taken in, counted, the last one kept.
  bad = w[6];
  bad.q = Eigen::Quaterniond(0.0, 0.0, 0.0, 0.0);
  ASSERT_TRUE(stream.push(bad).ok());
  (void)stream.sample(t_mid);
  EXPECT_EQ(stream.refused(), 8u);
  EXPECT_EQ(stream.last_refusal(), Status(Error::NotUnitQuaternion, 13));
  for (std::size_t i = 6; i < w.size(); ++i) {
    ASSERT_TRUE(stream.append(w[i], i + 1 == w.size()).ok());
    ASSERT_TRUE(clean.append(w[i], i + 1 == w.size()).ok());
  }
  for (double t = t_mid; t < double(w.back().t) + 0.1; t += 0.001) {
    const Sample<double> a = stream.sample(t);
    const Sample<double> b = clean.sample(t);
    ASSERT_EQ(difference(a, b), 0.0) << t;
    ASSERT_EQ(a.index, b.index) << t;
  }
}

TEST(WaypointStream, AFullRingOrQueueSaysWouldBlockAndLosesNothing) {
  const std::vector<Waypoint<double>> w = long_path(40, 4u);
  WaypointStream<8, double, 4> stream;
  int appended = 0;
  while (stream.append(w[std::size_t(appended)]).ok()) ++appended;
  EXPECT_EQ(stream.append(w[std::size_t(appended)]), Status(Error::WouldBlock));
  EXPECT_EQ(stream.refused(), 0u);
  EXPECT_LE(stream.knots_in_use(), 8);
  EXPECT_EQ(appended, 6);  // start from rest (2 knots), 5 more, the provisional end
  int pushed = appended;
  while (stream.push(w[std::size_t(pushed)]).ok()) ++pushed;
  EXPECT_EQ(pushed - appended, 4);
  EXPECT_EQ(stream.push(w[std::size_t(pushed)]), Status(Error::WouldBlock));
  // Sampling retires knots and takes the queued waypoints in, in order.
  static Trajectory<64, double> offline;
  ASSERT_TRUE(offline.generate(w).ok());
  for (double t = 0.0; t < double(w[std::size_t(pushed - 1)].t) - 0.5; t += 0.001) {
    ASSERT_LE(difference(stream.sample(t), offline.sample(t)), 1e-12) << t;
    while (pushed < 39 && stream.push(w[std::size_t(pushed)]).ok()) ++pushed;
  }
  EXPECT_EQ(stream.refused(), 0u);
}

TEST(WaypointStream, AFirstWaypointThatArrivesLateStartsAtRestWhenItArrives) {
  WaypointStream<8, double> stream;
  const Sample<double> empty = stream.sample(5.0);
  EXPECT_EQ(empty.region, Region::Hold);
  EXPECT_EQ(empty.index, -1);
  EXPECT_EQ(stream.state(), StreamState::Empty);
  ASSERT_TRUE(stream.push(wp(1.0, 0.4, {0.4, 0.0, 0.5}, rot(0.0, {0, 0, 1}))).ok());
  ASSERT_TRUE(stream.push(wp(2.0, 0.4, {0.4, 0.2, 0.5}, rot(0.6, {0, 0, 1})), true).ok());
  const Sample<double> s = stream.sample(6.0);
  EXPECT_EQ(s.x, Eigen::Vector3d(0.4, 0.0, 0.5));
  EXPECT_EQ(s.v.norm(), 0.0);
  EXPECT_DOUBLE_EQ(stream.time_shift(), 5.0);
  EXPECT_DOUBLE_EQ(stream.stop_time(), 7.0);
  const Sample<double> e = stream.sample(7.0);
  EXPECT_LE((e.x - Eigen::Vector3d(0.4, 0.2, 0.5)).norm(), 1e-15);
  EXPECT_EQ(e.region, Region::Blend);  // at tn still the end blend, as Trajectory's
  (void)stream.sample(7.001);
  EXPECT_EQ(stream.state(), StreamState::Finished);
}

// A new plan of 2-8 random waypoints replaces the running one at random instants (in linear
// regions, in blends, at rest, in a stop), 300 times: over every 1 ms step the pose moves by
// what the velocity explains, the velocity (linear and angular) changes by at most what the
// largest acceleration explains, and with C2 the acceleration by what the largest jerk explains.
TEST(WaypointStream, ReplacementsAtRandomInstantsKeepPoseAndTwistContinuous) {
  for (const BlendProfile profile : {BlendProfile::Parabolic, BlendProfile::C2}) {
    std::mt19937 rng(profile == BlendProfile::C2 ? 99u : 98u);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    static WaypointStream<32, double> stream;
    stream.reset(profile);
    const std::vector<Waypoint<double>> first = long_path(20, 31u);
    for (std::size_t i = 0; i < first.size(); ++i) ASSERT_TRUE(stream.append(first[i], i + 1 == first.size()).ok());
    constexpr double dt = 2.5e-4;
    Sample<double> prev = stream.sample(0.0);
    double max_a = 1e-9, max_alpha = 1e-9, max_jerk = 1e-9, max_angular_jerk = 1e-9;
    double worst_x = 0, worst_v = 0, worst_omega = 0, worst_a = 0, worst_alpha = 0, worst_q = 0;
    int replaced = 0;
    double next_replace = 1.0 + 2.0 * unit(rng);
    unsigned seed = 1000;
    const int replacements = spb::test::case_count(300);
    for (double t = dt; replaced < replacements; t += dt) {
      if (t >= next_replace) {
        const int n = 2 + int(unit(rng) * 7);
        std::vector<Waypoint<double>> plan = long_path(n, seed++);
        // The first waypoint 0.7-1.7 s ahead: the join may wait for the end of a blend (<= 0.4 s).
        const double offset = t + 0.7 + unit(rng) - plan[0].t;
        for (auto& w : plan) {
          w.t += offset;
          w.x += prev.x - plan[0].x;  // start near where the reference is
        }
        plan[0].tb = std::min(plan[0].tb, 0.05);
        const Status st = stream.replace(plan, 0.2, unit(rng) < 0.7);
        ASSERT_TRUE(st.ok()) << to_string(st.error()) << " at " << st.index() << ", t = " << t;
        ++replaced;
        next_replace = t + 0.05 + 2.0 * unit(rng);
      }
      const Sample<double> s = stream.sample(t);
      const Sample<double> mid = stream.sample(t);  // the same instant again: the same sample
      ASSERT_EQ(difference(s, mid), 0.0);
      max_a = std::max(max_a, s.a.norm());
      max_alpha = std::max(max_alpha, s.alpha.norm());
      max_jerk = std::max(max_jerk, s.jerk.norm());
      max_angular_jerk = std::max(max_angular_jerk, s.angular_jerk.norm());
      worst_x = std::max(worst_x, (s.x - prev.x - 0.5 * dt * (s.v + prev.v)).norm() / (max_a * dt * dt));
      worst_q = std::max(worst_q, quat_angle(s.q, prev.q) / (std::max(s.omega.norm(), prev.omega.norm()) * dt + 1e-12));
      worst_v = std::max(worst_v, (s.v - prev.v).norm() / (max_a * dt));
      worst_omega = std::max(worst_omega, (s.omega - prev.omega).norm() / (max_alpha * dt));
      if (profile == BlendProfile::C2) {
        worst_a = std::max(worst_a, (s.a - prev.a).norm() / (max_jerk * dt));
        worst_alpha = std::max(worst_alpha, (s.alpha - prev.alpha).norm() / (max_angular_jerk * dt));
      }
      prev = s;
    }
    // Each ratio is 1 for a change exactly as large as the largest derivative seen allows; the
    // derivative can peak between samples, hence 10 % (a jump would be orders of magnitude more:
    // 0.01 m/s in v is 15 here).
    EXPECT_LE(worst_x, 1.1);
    EXPECT_LE(worst_q, 0.5 * 1.1);  // the 4-D angle moves at |omega| / 2
    EXPECT_LE(worst_v, 1.1);
    EXPECT_LE(worst_omega, 1.1);
    EXPECT_LE(worst_a, 1.1);
    EXPECT_LE(worst_alpha, 1.1);
    std::printf("[ stream ] %s: %d replacements, jumps / allowed: x %.3f q %.3f v %.3f omega %.3f a %.3f alpha %.3f\n",
                profile == BlendProfile::C2 ? "c2" : "parabolic", replaced, worst_x, worst_q, worst_v, worst_omega,
                worst_a, worst_alpha);
  }
}

// A bad replacement plan is refused with its error and the waypoint it names; the running plan
// goes on exactly as in a stream that never saw it.
TEST(WaypointStream, ABadReplacementIsRefusedAndThePlanRunsOn) {
  const std::vector<Waypoint<double>> w = long_path(12, 2u);
  WaypointStream<16, double> stream;
  WaypointStream<16, double> clean;
  for (std::size_t i = 0; i < w.size(); ++i) {
    ASSERT_TRUE(stream.append(w[i], i + 1 == w.size()).ok());
    ASSERT_TRUE(clean.append(w[i], i + 1 == w.size()).ok());
  }
  const double now = 0.5 * (double(w[4].t) + double(w[5].t));
  (void)stream.sample(now);
  (void)clean.sample(now);
  std::vector<Waypoint<double>> plan = long_path(4, 9u);
  const double offset = now + 0.5 - plan[0].t;
  for (auto& p : plan) p.t += offset;
  std::vector<Waypoint<double>> bad = plan;
  bad[2].q.coeffs() *= 0.9;
  EXPECT_EQ(stream.replace(bad, 0.2), Status(Error::NotUnitQuaternion, 2));
  bad = plan;
  for (auto& p : bad) p.t -= 0.45;  // the first waypoint before the join knot: in the past
  EXPECT_EQ(stream.replace(bad, 0.2), Status(Error::NonIncreasingTime, 0));
  bad = plan;
  EXPECT_EQ(stream.replace(bad, 0.8), Status(Error::BlendOverlap, 0));  // the join blend cannot fit
  bad[3].tb = 10.0;
  EXPECT_EQ(stream.replace(bad, 0.2), Status(Error::BlendOverlap, 3));
  EXPECT_EQ(stream.replace(plan, 0.0), Status(Error::NonPositiveBlend, -1));
  EXPECT_EQ(stream.replace(std::span<const Waypoint<double>>(), 0.2), Status(Error::TooFewWaypoints, -1));
  const std::vector<Waypoint<double>> many = long_path(20, 9u);
  EXPECT_EQ(stream.replace(many, 0.2).error(), Error::CapacityExceeded);
  for (double t = now; t < double(w.back().t) + 0.1; t += 0.001) {
    const Sample<double> a = stream.sample(t);
    const Sample<double> b = clean.sample(t);
    ASSERT_EQ(difference(a, b), 0.0) << t;
  }
  EXPECT_EQ(stream.state(), StreamState::Finished);
}

TEST(WaypointStream, AppendingAndSamplingMakeNoAllocations) {
  const std::vector<Waypoint<double>> w = long_path(2'000, 8u);
  static WaypointStream<16, double, 16> stream;
  std::size_t pushed = 0;
  double checksum = 0;
  const AllocationCounter counter;
  Eigen::internal::set_is_malloc_allowed(false);
  for (double t = 0.0; t < double(w.back().t) + 0.1; t += 0.001) {
    while (pushed < w.size() && stream.push(w[pushed], pushed + 1 == w.size()).ok()) ++pushed;
    checksum += stream.sample(t).x.x() + stream.evaluate<Eval::Velocity>(t).v.y();
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_TRUE(std::isfinite(checksum));
  EXPECT_EQ(stream.state(), StreamState::Finished);
}

}  // namespace
}  // namespace spb::test
