// Time parameterization from limits: the sampled trajectory respects every limit, the timing
// is tight (shrinking it by 2 % violates a limit), the rotational blend bound is never beaten
// by the real trajectory, errors are specific, and no heap is used. Prints the duration ratio
// against the textbook stop-at-every-waypoint trapezoid.

#include "spb/time_parameterization.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>
#include <vector>

#include "alloc_counter.hpp"
#include "case_count.hpp"
#include "spb/trajectory.hpp"

namespace spb {
namespace {

using Vec3 = Eigen::Vector3d;
using Quat = Eigen::Quaterniond;
constexpr int kCap = kDefaultTrajectoryCapacity;
using Traj = Trajectory<kCap, double>;

Quat random_rotation_step(std::mt19937& rng, double max_angle) {
  std::normal_distribution<double> g(0.0, 1.0);
  Vec3 axis(g(rng), g(rng), g(rng));
  axis.normalize();
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double pick = u(rng);
  double angle = pick < 0.1 ? 0.0 : (pick < 0.15 ? 1e-9 * u(rng) : max_angle * u(rng));
  return Quat(Eigen::AngleAxisd(angle, axis));
}

struct Problem {
  std::vector<PoseWaypoint<double>> waypoints;
  MotionLimits<double> limits{};
};

// Random waypoint sets: pure translations, pure rotations, reversals, nearly repeated
// orientations, long and very short segments, random limits over two decades.
Problem random_problem(std::mt19937& rng, int max_points) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::uniform_int_distribution<int> count(2, max_points);
  Problem p;
  auto log_uniform = [&](double lo, double hi) { return lo * std::pow(hi / lo, u(rng)); };
  p.limits = {log_uniform(0.05, 2.0), log_uniform(0.1, 10.0), log_uniform(0.1, 3.0), log_uniform(0.2, 20.0)};
  const int n = count(rng);
  Vec3 x = Vec3::Zero();
  Quat q = Quat::Identity();
  std::normal_distribution<double> g(0.0, 1.0);
  Vec3 last_step = Vec3::Zero();
  Quat last_turn = Quat::Identity();
  for (int i = 0; i < n; ++i) {
    PoseWaypoint<double> w;
    if (i > 0) {
      const double kind = u(rng);
      Vec3 step(g(rng), g(rng), g(rng));
      step *= log_uniform(1e-3, 1.0);
      if (kind < 0.15) step.setZero();                  // pure rotation
      if (kind > 0.85) step = -last_step;               // reversal
      Quat turn = random_rotation_step(rng, 2.5);
      if (kind > 0.9) turn = last_turn.conjugate();     // rotational reversal
      if (step.norm() == 0.0 && turn.angularDistance(Quat::Identity()) < 1e-6) step = Vec3(0.1, 0, 0);
      x += step;
      q = (turn * q).normalized();
      last_step = step;
      last_turn = turn;
    }
    w.x = x;
    w.q = u(rng) < 0.2 ? Quat(-q.coeffs()) : q;  // random sign: the same rotation
    p.waypoints.push_back(w);
  }
  return p;
}

struct Peaks {
  double speed = 0, accel = 0, angular_speed = 0, angular_accel = 0;
};

// Samples every blend on a grid of 65 points (sigma = k/64, both sides of the middle) and
// every linear region at 5 points; returns the largest ratio of each quantity to its limit.
Peaks sampled_peaks(const Traj& traj, const MotionLimits<double>& l) {
  Peaks p;
  auto take = [&](double t) {
    const Sample<double> s = traj.sample(t);
    p.speed = std::max(p.speed, s.v.norm() / l.max_speed);
    p.accel = std::max(p.accel, s.a.norm() / l.max_accel);
    p.angular_speed = std::max(p.angular_speed, s.omega.norm() / l.max_angular_speed);
    p.angular_accel = std::max(p.angular_accel, s.alpha.norm() / l.max_angular_accel);
  };
  const int pieces = traj.piece_count();
  for (int piece = 0; piece < pieces; ++piece) {
    const double a = traj.piece_start(piece);
    const double b = piece + 1 < pieces ? traj.piece_start(piece + 1) : traj.end_time();
    const int steps = piece % 2 == 0 ? 64 : 4;
    for (int k = 0; k <= steps; ++k) take(a + (b - a) * k / steps);
    if (piece % 2 == 0) {
      const double mid = 0.5 * (a + b);
      take(std::nextafter(mid, a));
      take(std::nextafter(mid, b));
    }
  }
  return p;
}

double trapezoid_time(double d, double v, double a) {
  if (d <= 0) return 0;
  return d >= v * v / a ? d / v + v / a : 2.0 * std::sqrt(d / a);
}

// Textbook baseline: rest-to-rest trapezoid per segment, translation and rotation synchronised.
double stop_at_every_waypoint(const Problem& p) {
  double total = 0;
  for (std::size_t k = 0; k + 1 < p.waypoints.size(); ++k) {
    const double len = (p.waypoints[k + 1].x - p.waypoints[k].x).norm();
    const double ang = p.waypoints[k].q.angularDistance(p.waypoints[k + 1].q);
    total += std::max(trapezoid_time(len, p.limits.max_speed, p.limits.max_accel),
                      trapezoid_time(ang, p.limits.max_angular_speed, p.limits.max_angular_accel));
  }
  return total;
}

constexpr double kRoundOff = 1e-9;

// Number of random cases: `base` by default (sized for a Debug + AddressSanitizer build),
// times SPB_TIMING_SCALE when that is set (e.g. SPB_TIMING_SCALE=10 in a release build), and
// the share SPB_TEST_CASES_PERCENT of that (case_count.hpp).
int cases(int base) {
  const char* scale = std::getenv("SPB_TIMING_SCALE");
  const int k = scale != nullptr ? std::atoi(scale) : 1;
  return spb::test::case_count(base * std::max(k, 1));
}

TEST(TimeParameterization, RandomSetsRespectLimitsAndAreTight) {
  std::mt19937 rng(20261214);
  TimeParameterization<kCap, double> timing;
  std::array<Waypoint<double>, kCap> timed{};
  Traj traj;
  const int kSets = cases(400);
  int tight = 0;
  double ratio_sum = 0, ratio_min = 1e9, ratio_max = 0, worst = 0;
  int passes_max = 0;
  for (int set = 0; set < kSets; ++set) {
    const Problem p = random_problem(rng, 8);
    const std::size_t n = p.waypoints.size();
    ASSERT_TRUE(timing.compute(p.waypoints, p.limits, timed).ok()) << "set " << set;
    passes_max = std::max(passes_max, timing.passes());
    const Status st = traj.generate(std::span<const Waypoint<double>>(timed.data(), n));
    ASSERT_TRUE(st.ok()) << "set " << set << ": " << to_string(st.error()) << " at " << st.index();
    const Peaks pk = sampled_peaks(traj, p.limits);
    worst = std::max({worst, pk.speed, pk.accel, pk.angular_speed, pk.angular_accel});
    ASSERT_LE(pk.speed, 1 + kRoundOff) << "set " << set;
    ASSERT_LE(pk.accel, 1 + kRoundOff) << "set " << set;
    ASSERT_LE(pk.angular_speed, 1 + kRoundOff) << "set " << set;
    ASSERT_LE(pk.angular_accel, 1 + kRoundOff) << "set " << set;

    // Uniform time scaling by 0.98: speeds grow by 1/0.98, accelerations by 1/0.98^2.
    std::array<Waypoint<double>, kCap> shrunk = timed;
    for (std::size_t i = 0; i < n; ++i) {
      shrunk[i].t *= 0.98;
      shrunk[i].tb *= 0.98;
    }
    ASSERT_TRUE(traj.generate(std::span<const Waypoint<double>>(shrunk.data(), n)).ok());
    const Peaks ps = sampled_peaks(traj, p.limits);
    if (std::max({ps.speed, ps.accel, ps.angular_speed, ps.angular_accel}) > 1 + 1e-6) ++tight;

    const double ratio = timed[n - 1].t / stop_at_every_waypoint(p);
    ratio_sum += ratio;
    ratio_min = std::min(ratio_min, ratio);
    ratio_max = std::max(ratio_max, ratio);
  }
  std::printf("[timing] %d random sets (2-8 waypoints): largest sampled value / limit = %.12f\n", kSets, worst);
  std::printf("[timing] shrinking by 2 %% violates a limit in %d of %d sets\n", tight, kSets);
  std::printf("[timing] duration / stop-at-every-waypoint trapezoid: mean %.3f, min %.3f, max %.3f\n",
              ratio_sum / kSets, ratio_min, ratio_max);
  std::printf("[timing] passes: at most %d\n", passes_max);
  EXPECT_EQ(tight, kSets);
}


// The certified blend bound against the real trajectory: build timed waypoints whose blend 1
// sees the segment rates w_in, w_out with blend time tb, sample the blend densely, and check
// that the sampled |omega| and |alpha| never exceed the bound. Reports how conservative it is.
TEST(SphericalBlendBound, NeverBeatenByTheTrajectory) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  Traj traj;
  const int kCases = cases(500);
  constexpr int kBuckets = 4;
  const double edges[kBuckets + 1] = {0.0, 0.1, 0.5, 1.0, 2.0};
  double sum_a[kBuckets] = {}, max_a[kBuckets] = {}, sum_w[kBuckets] = {};
  int count[kBuckets] = {};
  double exact_worst = 1.0;
  for (int c = 0; c < kCases; ++c) {
    const double tb = std::pow(10.0, -1.0 + 2.0 * u(rng));
    const bool end_blend = c % 10 == 0;
    // Half angles c1, c2 with c1 + c2 <= 2 and segment angles 2 c_i < pi.
    const double total = edges[kBuckets] * std::pow(u(rng), 2.0);
    const double share = u(rng);
    const double c1 = end_blend ? 0.0 : std::min(total * share, 1.5);
    const double c2 = std::min(total - c1, 1.5);
    Vec3 n1(g(rng), g(rng), g(rng));
    Vec3 n2(g(rng), g(rng), g(rng));
    n1.normalize();
    n2.normalize();
    if (u(rng) < 0.1) n2 = -n1;
    if (u(rng) < 0.1) n2 = n1;
    const Vec3 w_in = n1 * (2 * c1 / tb);
    const Vec3 w_out = n2 * (2 * c2 / tb);
    // Segments exactly one blend long (the shortest that fits).
    std::array<Waypoint<double>, 4> w{};
    const double tb_end = 1e-3 * tb;
    w[0].tb = tb_end;
    w[1].t = tb_end / 2 + tb;
    w[1].tb = tb;
    w[2].t = w[1].t + tb;
    w[2].tb = tb_end;
    w[3].t = w[2].t + 2 * tb_end;
    w[3].tb = tb_end;
    w[0].q = Quat(Eigen::AngleAxisd(u(rng) * 3, Vec3::UnitZ()));
    w[1].q = from_rotation_vector<double>(Vec3(w_in * tb)) * w[0].q;
    w[2].q = from_rotation_vector<double>(Vec3(w_out * tb)) * w[1].q;
    w[3].q = w[2].q;
    w[3].x = Vec3(1e-3, 0, 0);
    ASSERT_TRUE(traj.generate(w).ok());
    const SphericalBlendBound<double> bound = spherical_blend_bound(w_in, w_out, tb);
    ASSERT_TRUE(std::isfinite(bound.angular_accel));
    double peak_a = 0, peak_w = 0;
    const double start = traj.piece_start(2);
    for (int k = 0; k <= 128; ++k) {
      for (double t : {start + tb * k / 128.0, std::nextafter(start + tb * k / 128.0, 0.0)}) {
        if (t < start) continue;
        const Sample<double> s = traj.sample(t);
        peak_a = std::max(peak_a, s.alpha.norm());
        peak_w = std::max(peak_w, s.omega.norm());
      }
    }
    ASSERT_LE(peak_a, bound.angular_accel * (1 + kRoundOff)) << "c1 " << c1 << " c2 " << c2 << " tb " << tb;
    ASSERT_LE(peak_w, bound.angular_speed * (1 + kRoundOff)) << "c1 " << c1 << " c2 " << c2 << " tb " << tb;
    if (end_blend) {
      exact_worst = std::min(exact_worst, peak_a / bound.angular_accel);
      continue;
    }
    int b = 0;
    while (b + 1 < kBuckets && c1 + c2 >= edges[b + 1]) ++b;
    ++count[b];
    sum_a[b] += bound.angular_accel / peak_a;
    max_a[b] = std::max(max_a[b], bound.angular_accel / peak_a);
    sum_w[b] += bound.angular_speed / peak_w;
  }
  std::printf("[timing] end blends (one side at rest): sampled/bound >= %.5f\n", exact_worst);
  EXPECT_GT(exact_worst, 0.99);
  for (int b = 0; b < kBuckets; ++b) {
    if (count[b] == 0) continue;
    std::printf("[timing] interior blends, c1+c2 in [%.1f, %.1f): bound/sampled alpha mean %.3f max %.3f, omega mean %.3f (%d cases)\n",
                edges[b], edges[b + 1], sum_a[b] / count[b], max_a[b], sum_w[b] / count[b], count[b]);
  }
}

struct JerkPeaks {
  double speed = 0, accel = 0, jerk = 0, angular_speed = 0, angular_accel = 0, angular_jerk = 0;
  double max() const { return std::max({speed, accel, jerk, angular_speed, angular_accel, angular_jerk}); }
};

// Ratios to the limits over [a, b] at `steps` + 1 instants (the last just inside b).
JerkPeaks c2_peaks(const Traj& traj, const MotionLimits<double>& l, double a, double b, int steps) {
  JerkPeaks p;
  for (int k = 0; k <= steps; ++k) {
    const double t = k == steps ? std::nextafter(b, a) : a + (b - a) * k / steps;
    const Sample<double> s = traj.sample(t);
    p.speed = std::max(p.speed, s.v.norm() / l.max_speed);
    p.accel = std::max(p.accel, s.a.norm() / l.max_accel);
    p.jerk = std::max(p.jerk, s.jerk.norm() / l.max_jerk);
    p.angular_speed = std::max(p.angular_speed, s.omega.norm() / l.max_angular_speed);
    p.angular_accel = std::max(p.angular_accel, s.alpha.norm() / l.max_angular_accel);
    p.angular_jerk = std::max(p.angular_jerk, s.angular_jerk.norm() / l.max_angular_jerk);
  }
  return p;
}

// C2 timing with jerk limits: every limit holds on the sampled trajectory (257 instants per
// blend, 5 per linear region), and the timing is tight segment by segment: on each stretch
// from one blend centre to the next (its linear region and both blends) some limit is
// reached to >= 0.95.
TEST(TimeParameterization, C2WithJerkLimitsRespectsLimitsAndIsTightPerSegment) {
  std::mt19937 rng(20261216);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  TimeParameterization<kCap, double> timing;
  std::array<Waypoint<double>, kCap> timed{};
  Traj traj;
  const int kSets = cases(60);
  double worst = 0, least_segment = 1e9;
  int segments = 0, tight_segments = 0;
  for (int set = 0; set < kSets; ++set) {
    Problem p = random_problem(rng, 6);
    auto log_uniform = [&](double lo, double hi) { return lo * std::pow(hi / lo, u(rng)); };
    p.limits.max_jerk = log_uniform(0.5, 50.0);
    p.limits.max_angular_jerk = log_uniform(1.0, 100.0);
    const std::size_t n = p.waypoints.size();
    ASSERT_TRUE(timing.compute(p.waypoints, p.limits, timed, BlendProfile::C2).ok()) << "set " << set;
    ASSERT_TRUE(traj.generate(std::span<const Waypoint<double>>(timed.data(), n), BlendProfile::C2).ok());
    const int pieces = traj.piece_count();
    std::vector<JerkPeaks> piece_peaks;
    for (int piece = 0; piece < pieces; ++piece) {
      const double a = traj.piece_start(piece);
      const double b = piece + 1 < pieces ? traj.piece_start(piece + 1) : traj.end_time();
      piece_peaks.push_back(b > a ? c2_peaks(traj, p.limits, a, b, piece % 2 == 0 ? 256 : 4) : JerkPeaks{});
      worst = std::max(worst, piece_peaks.back().max());
      ASSERT_LE(piece_peaks.back().max(), 1 + kRoundOff) << "set " << set << " piece " << piece;
    }
    for (int seg = 1; seg < pieces; seg += 2) {
      const double reached = std::max({piece_peaks[std::size_t(seg - 1)].max(), piece_peaks[std::size_t(seg)].max(),
                                       piece_peaks[std::size_t(seg + 1)].max()});
      ++segments;
      if (reached >= 0.95) ++tight_segments;
      least_segment = std::min(least_segment, reached);
    }
  }
  std::printf("[timing C2] %d random sets with jerk limits: largest sampled value / limit = %.9f\n", kSets, worst);
  std::printf("[timing C2] segments with some limit reached to >= 0.95: %d of %d (least %.3f)\n", tight_segments,
              segments, least_segment);
  EXPECT_EQ(tight_segments, segments);
}

// The dense-sample C2 bound against 513 samples of the real blend.
TEST(C2BlendBound, NeverBeatenByTheTrajectory) {
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  const int kCases = cases(100);
  double least = 1e9, most = 0;
  for (int c = 0; c < kCases; ++c) {
    const double tb = std::pow(10.0, -1.0 + 2.0 * u(rng));
    const double total = 2.0 * std::pow(u(rng), 2.0);
    const double c1 = c % 10 == 0 ? 0.0 : std::min(total * u(rng), 1.5);
    const double c2 = std::min(total - c1, 1.5);
    Vec3 n1(g(rng), g(rng), g(rng)), n2(g(rng), g(rng), g(rng));
    n1.normalize();
    n2.normalize();
    const Vec3 w_in = n1 * (2 * c1 / tb), w_out = n2 * (2 * c2 / tb);
    const SphericalBlendBound<double> bound = c2_blend_bound(w_in, w_out, tb);
    ASSERT_TRUE(std::isfinite(bound.angular_jerk));
    // The same blend, sampled 8 times as densely.
    const double e = 1e-3 * tb, d = tb / 2 + e;
    std::array<Waypoint<double>, 3> w{};
    w[0].tb = e;
    w[1].t = e / 2 + d;
    w[1].tb = tb;
    w[1].q = from_rotation_vector<double>(Vec3(w_in * d));
    w[2].t = w[1].t + d + e / 2;
    w[2].tb = e;
    w[2].q = from_rotation_vector<double>(Vec3(w_out * d)) * w[1].q;
    Traj traj;
    ASSERT_TRUE(traj.generate(w, BlendProfile::C2).ok());
    const MotionLimits<double> unit{1, 1, bound.angular_speed, bound.angular_accel, 1, bound.angular_jerk};
    const JerkPeaks pk = c2_peaks(traj, unit, traj.piece_start(2), traj.piece_start(3), 512);
    for (const double r : {pk.angular_speed, pk.angular_accel, pk.angular_jerk}) {
      ASSERT_LE(r, 1 + kRoundOff) << "c1 " << c1 << " c2 " << c2 << " tb " << tb;
      least = std::min(least, r);
      most = std::max(most, r);
    }
  }
  std::printf("[timing C2] bound vs 513 samples: sampled / bound in [%.5f, %.9f]\n", least, most);
  EXPECT_GT(least, 0.97);
}

TEST(TimeParameterization, JerkLimitsNeedTheC2Profile) {
  std::vector<PoseWaypoint<double>> w(2);
  w[1].x = Vec3(0.1, 0, 0);
  TimeParameterization<4, double> timing;
  std::array<Waypoint<double>, 4> out{};
  MotionLimits<double> l{0.5, 1.0, 1.0, 2.0};
  EXPECT_TRUE(timing.compute(w, l, out).ok());
  l.max_jerk = 5.0;
  EXPECT_EQ(timing.compute(w, l, out), Status(Error::InvalidArgument, -1));
  EXPECT_TRUE(timing.compute(w, l, out, BlendProfile::C2).ok());
  l.max_angular_jerk = -1.0;
  EXPECT_EQ(timing.compute(w, l, out, BlendProfile::C2), Status(Error::InfeasibleLimits, -1));
  l.max_angular_jerk = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(timing.compute(w, l, out, BlendProfile::C2), Status(Error::NonFinite, -1));
}

std::vector<PoseWaypoint<double>> square_path() {
  std::vector<PoseWaypoint<double>> w(5);
  const Vec3 corners[5] = {{0, 0, 0}, {0.3, 0, 0}, {0.3, 0.3, 0}, {0, 0.3, 0.1}, {0, 0, 0}};
  for (int i = 0; i < 5; ++i) {
    w[static_cast<std::size_t>(i)].x = corners[i];
    w[static_cast<std::size_t>(i)].q = Quat(Eigen::AngleAxisd(0.4 * i, Vec3(1, 1, 0).normalized()));
  }
  return w;
}

const MotionLimits<double> kLimits{0.5, 1.0, 1.0, 2.0};

TEST(TimeParameterization, ErrorsNameTheOffendingWaypoint) {
  TimeParameterization<8, double> timing;
  std::array<Waypoint<double>, 8> out{};
  auto w = square_path();
  auto status = [&](const std::vector<PoseWaypoint<double>>& in, const MotionLimits<double>& l) {
    return timing.compute(in, l, out);
  };
  EXPECT_EQ(status({w[0]}, kLimits), Status(Error::TooFewWaypoints, -1));
  std::vector<PoseWaypoint<double>> many(9, w[0]);
  for (std::size_t i = 0; i < many.size(); ++i) many[i].x.x() = static_cast<double>(i);
  EXPECT_EQ(status(many, kLimits), Status(Error::CapacityExceeded, 8));
  EXPECT_EQ(timing.compute(w, kLimits, std::span<Waypoint<double>>(out.data(), 4)),
            Status(Error::CapacityExceeded, 4));
  auto bad = w;
  bad[2].x.y() = std::nan("");
  EXPECT_EQ(status(bad, kLimits), Status(Error::NonFinite, 2));
  bad = w;
  bad[3].q.coeffs() *= 1.01;
  EXPECT_EQ(status(bad, kLimits), Status(Error::NotUnitQuaternion, 3));
  bad = w;
  bad[1].blend_time = -0.1;
  EXPECT_EQ(status(bad, kLimits), Status(Error::NonPositiveBlend, 1));
  bad = w;
  bad[1].max_deviation = 0;
  EXPECT_EQ(status(bad, kLimits), Status(Error::InfeasibleLimits, 1));
  bad = w;
  bad[3] = bad[2];
  EXPECT_EQ(status(bad, kLimits), Status(Error::ZeroLengthSegment, 3));
  for (int field = 0; field < 4; ++field) {
    MotionLimits<double> l = kLimits;
    double* values[4] = {&l.max_speed, &l.max_accel, &l.max_angular_speed, &l.max_angular_accel};
    *values[field] = 0;
    EXPECT_EQ(status(w, l), Status(Error::InfeasibleLimits, -1)) << field;
    *values[field] = -1;
    EXPECT_EQ(status(w, l), Status(Error::InfeasibleLimits, -1)) << field;
    *values[field] = std::numeric_limits<double>::infinity();
    EXPECT_EQ(status(w, l), Status(Error::NonFinite, -1)) << field;
  }
  std::vector<MotionLimits<double>> per(w.size(), kLimits);
  per[4].max_angular_accel = 0;
  EXPECT_EQ(timing.compute(w, per, out), Status(Error::InfeasibleLimits, 4));
  per.pop_back();
  EXPECT_EQ(timing.compute(w, per, out), Status(Error::InvalidArgument, -1));
}

TEST(TimeParameterization, FixedBlendTimesAndDeviationsAreHonoured) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  TimeParameterization<kCap, double> timing;
  std::array<Waypoint<double>, kCap> out{};
  Traj traj;
  for (int set = 0; set < cases(60); ++set) {
    Problem p = random_problem(rng, 7);
    const std::size_t n = p.waypoints.size();
    std::vector<double> fixed(n, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      if (u(rng) < 0.3) p.waypoints[i].blend_time = fixed[i] = 0.05 + u(rng);
      if (u(rng) < 0.5) p.waypoints[i].max_deviation = 1e-3 + 0.05 * u(rng);
      if (u(rng) < 0.5) p.waypoints[i].max_angular_deviation = 1e-3 + 0.2 * u(rng);
    }
    ASSERT_TRUE(timing.compute(p.waypoints, p.limits, out).ok()) << set;
    ASSERT_TRUE(traj.generate(std::span<const Waypoint<double>>(out.data(), n)).ok()) << set;
    const Peaks pk = sampled_peaks(traj, p.limits);
    ASSERT_LE(std::max({pk.speed, pk.accel, pk.angular_speed, pk.angular_accel}), 1 + kRoundOff) << set;
    for (std::size_t i = 0; i < n; ++i) {
      if (fixed[i] > 0) {
        EXPECT_EQ(out[i].tb, fixed[i]) << set;
      }
      if (i == 0 || i + 1 == n) continue;
      const Sample<double> s = traj.sample(out[i].t);
      EXPECT_LE((s.x - p.waypoints[i].x).norm(), p.waypoints[i].max_deviation * (1 + 1e-9) + 1e-12) << set;
      EXPECT_LE(s.q.angularDistance(traj.waypoint(static_cast<int>(i)).q),
                p.waypoints[i].max_angular_deviation * (1 + 1e-9) + 1e-9) << set;
    }
  }
}

TEST(TimeParameterization, PerWaypointLimitsHoldOnTheirBlendsAndSegments) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.3, 1.0);
  TimeParameterization<kCap, double> timing;
  std::array<Waypoint<double>, kCap> out{};
  Traj traj;
  for (int set = 0; set < cases(60); ++set) {
    const Problem p = random_problem(rng, 7);
    const std::size_t n = p.waypoints.size();
    std::vector<MotionLimits<double>> per(n);
    for (auto& l : per) {
      l = {p.limits.max_speed * u(rng), p.limits.max_accel * u(rng), p.limits.max_angular_speed * u(rng),
           p.limits.max_angular_accel * u(rng)};
    }
    ASSERT_TRUE(timing.compute(p.waypoints, per, out).ok()) << set;
    ASSERT_TRUE(traj.generate(std::span<const Waypoint<double>>(out.data(), n)).ok()) << set;
    const int pieces = traj.piece_count();
    for (int piece = 0; piece < pieces; ++piece) {
      const double a = traj.piece_start(piece);
      const double b = piece + 1 < pieces ? traj.piece_start(piece + 1) : traj.end_time();
      const auto i = static_cast<std::size_t>(piece / 2);
      MotionLimits<double> l = per[i];
      if (piece % 2 == 1) {
        l.max_speed = std::min(l.max_speed, per[i + 1].max_speed);
        l.max_angular_speed = std::min(l.max_angular_speed, per[i + 1].max_angular_speed);
      }
      for (int k = 0; k <= 64; ++k) {
        const Sample<double> s = traj.sample(a + (b - a) * k / 64.0);
        ASSERT_LE(s.v.norm(), l.max_speed * (1 + kRoundOff)) << set << " piece " << piece;
        ASSERT_LE(s.omega.norm(), l.max_angular_speed * (1 + kRoundOff)) << set << " piece " << piece;
        if (piece % 2 == 1) continue;
        ASSERT_LE(s.a.norm(), l.max_accel * (1 + kRoundOff)) << set << " piece " << piece;
        ASSERT_LE(s.alpha.norm(), l.max_angular_accel * (1 + kRoundOff)) << set << " piece " << piece;
      }
    }
  }
}

TEST(TimeParameterization, FloatTimingRespectsLimits) {
  std::mt19937 rng(3);
  TimeParameterization<kCap, float> timing;
  std::array<Waypoint<float>, kCap> out{};
  Trajectory<kCap, float> traj;
  for (int set = 0; set < cases(60); ++set) {
    const Problem p = random_problem(rng, 6);
    const std::size_t n = p.waypoints.size();
    std::vector<PoseWaypoint<float>> w(n);
    for (std::size_t i = 0; i < n; ++i) {
      w[i].x = p.waypoints[i].x.cast<float>();
      w[i].q = p.waypoints[i].q.cast<float>();
    }
    const MotionLimits<float> l{static_cast<float>(p.limits.max_speed), static_cast<float>(p.limits.max_accel),
                                static_cast<float>(p.limits.max_angular_speed),
                                static_cast<float>(p.limits.max_angular_accel)};
    const Status st = timing.compute(w, l, out);
    if (st.error() == Error::ZeroLengthSegment) continue;  // steps of 1e-9 rad vanish in float
    ASSERT_TRUE(st.ok()) << set << " " << to_string(st.error());
    ASSERT_TRUE(traj.generate(std::span<const Waypoint<float>>(out.data(), n)).ok()) << set;
    const int pieces = traj.piece_count();
    for (int piece = 0; piece < pieces; ++piece) {
      const float a = traj.piece_start(piece);
      const float b = piece + 1 < pieces ? traj.piece_start(piece + 1) : traj.end_time();
      for (int k = 0; k <= 32; ++k) {
        const Sample<float> s = traj.sample(a + (b - a) * static_cast<float>(k) / 32.0f);
        // float round-off in the sampled derivatives, relative to the limits.
        ASSERT_LE(s.v.norm(), l.max_speed * 1.001f) << set;
        ASSERT_LE(s.a.norm(), l.max_accel * 1.001f) << set;
        ASSERT_LE(s.omega.norm(), l.max_angular_speed * 1.001f) << set;
        ASSERT_LE(s.alpha.norm(), l.max_angular_accel * 1.01f) << set;
      }
    }
  }
}

TEST(TimeParameterization, UsesNoHeap) {
  static TimeParameterization<kCap, double> timing;
  std::array<Waypoint<double>, kCap> out{};
  const auto w = square_path();
  spb::test::AllocationCounter counter;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(timing.compute(w, kLimits, out).ok());
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(counter.count(), 0U);
}

}  // namespace
}  // namespace spb
