#pragma once
// The random trajectories of the property tests (trajectory_property_test.cpp for the
// parabolic profile, trajectory_c2_property_test.cpp for the C2 one) and the loop that puts
// each through every check of trajectory_checks.hpp. Rotations between neighbours are random
// up to 180 degrees (so the 4-D angle reaches pi/2), with repeated waypoints, 1e-12 rad
// steps, exact 180 degree steps and q / -q neighbours mixed in; waypoint counts are mostly
// small with some at full capacity; blends are random within what NOTES 7 allows, up to
// 99.9 % of the room.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>
#include <vector>

#include "case_count.hpp"
#include "trajectory_checks.hpp"

namespace spb::test {

inline constexpr double kPi = 3.14159265358979323846;

template <class Scalar>
Eigen::Quaternion<Scalar> random_step(std::mt19937& rng, const Eigen::Quaterniond& from, Eigen::Quaterniond& next) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::Vector3d axis(normal(rng), normal(rng), normal(rng));
  axis.normalize();
  const double pick = unit(rng);
  double angle;
  if (pick < 0.08) {
    angle = 0.0;  // repeated orientation
  } else if (pick < 0.14) {
    angle = 1e-12;
  } else if (pick < 0.20) {
    angle = kPi;  // exactly 180 degrees: 4-D angle pi/2
  } else if (pick < 0.35) {
    angle = 1e-3 * unit(rng);
  } else {
    angle = kPi * unit(rng);
  }
  next = Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis)) * from;
  if (unit(rng) < 0.3) next.coeffs() = -next.coeffs();  // q and -q neighbours
  return next.cast<Scalar>();
}

// Half of what waypoint i's neighbours leave for its blend (NOTES 7), from the n - 1 segment
// durations d: the end waypoints' blends take room from one segment, the second and the
// second-to-last share theirs with an end blend.
inline double blend_room(const std::vector<double>& d, int i, int n) {
  const auto ui = std::size_t(i);
  if (i == 0) return d[0] / 2;
  if (i == n - 1) return d[ui - 1] / 2;
  double room = std::min(d[ui - 1], d[ui]) / 2;
  if (i == 1) room = std::min(room, d[0] / 2);
  if (i == n - 2) room = std::min(room, d[ui] / 2);
  return room;
}

template <int C, class Scalar>
std::vector<Waypoint<Scalar>> random_waypoints(std::mt19937& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  const double pick = unit(rng);
  const int n = pick < 0.01 ? C : (pick < 0.1 ? 2 : 2 + int(unit(rng) * 10));
  std::vector<double> t(static_cast<std::size_t>(n));
  std::vector<double> d(static_cast<std::size_t>(n - 1));
  t[0] = 10 * (unit(rng) - 0.5);
  for (int i = 0; i + 1 < n; ++i) {
    d[std::size_t(i)] = 0.1 + 2.0 * unit(rng);
    t[std::size_t(i + 1)] = t[std::size_t(i)] + d[std::size_t(i)];
  }
  std::vector<Waypoint<Scalar>> w(static_cast<std::size_t>(n));
  Eigen::Quaterniond q = Eigen::Quaterniond::UnitRandom();
  Eigen::Vector3d x(normal(rng), normal(rng), normal(rng));
  for (int i = 0; i < n; ++i) {
    const auto ui = std::size_t(i);
    const double room = blend_room(d, i, n);
    const double share = unit(rng) < 0.1 ? 0.999 : 0.02 + 0.97 * unit(rng);
    w[ui].t = Scalar(t[ui]);
    w[ui].tb = Scalar(share * (i == 0 || i == n - 1 ? room : 2 * room) * 0.999);
    if (i > 0 && unit(rng) > 0.1) x += Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    w[ui].x = x.cast<Scalar>();
    Eigen::Quaterniond next = q;
    w[ui].q = i == 0 ? q.cast<Scalar>() : random_step<Scalar>(rng, q, next);
    q = next;
  }
  return w;
}

template <int C, class Scalar>
void run_random_trajectories(int trajectories, unsigned seed, const char* label, BlendProfile profile = BlendProfile::Parabolic) {
  if (const int n = case_count(trajectories); n != trajectories) {
    std::printf("[%s] SPB_TEST_CASES_PERCENT: %d of the %d trajectories\n", label, n, trajectories);
    trajectories = n;
  }
  std::mt19937 rng(seed);
  TrajectoryStats stats;
  if (std::is_same_v<Scalar, float>) stats.step_label = "2.5e-4 s";
  Trajectory<C, Scalar> tr;
  Trajectory<C, Scalar> parabolic;
  for (int k = 0; k < trajectories; ++k) {
    const std::vector<Waypoint<Scalar>> w = random_waypoints<C, Scalar>(rng);
    const Status status = tr.generate(w, profile);
    ASSERT_TRUE(status.ok()) << "trajectory " << k << ": " << to_string(status.error()) << " at " << status.index();
    check_trajectory(tr, rng, stats);
    if (profile != BlendProfile::Parabolic) {
      ASSERT_TRUE(parabolic.generate(w).ok());
      check_same_linear_regions(tr, parabolic, rng, stats);
    }
    if (::testing::Test::HasFailure()) {
      std::printf("first failing trajectory: %d (seed %u)\n", k, seed);
      break;
    }
  }
  stats.print(label);
}

}  // namespace spb::test
