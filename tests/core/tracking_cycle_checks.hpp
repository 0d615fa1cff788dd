#pragma once
// Shared by the tracking-cycle tests: random reachable waypoints for the LWA4D, and the check
// that every command keeps the joint limits.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "spb/lwa4d.hpp"
#include "spb/trajectory.hpp"

namespace spb::test {

using Lwa4dJoints = Eigen::Matrix<double, 7, 1>;

// n random reachable waypoints: flange poses of random configurations near the nominal one,
// 0.8 s to `max_spacing` apart (at least 1.6 times the blends), blends 0.2-0.6 s; `start`: the
// first configuration.
inline std::vector<Waypoint<double>> reachable_waypoints(std::mt19937& rng, int n, double max_spacing,
                                                         Lwa4dJoints& start) {
  const auto chain = lwa4d_chain<double>();
  std::uniform_real_distribution<double> joint(-0.5, 0.5);
  std::uniform_real_distribution<double> spacing(0.8, max_spacing);
  std::uniform_real_distribution<double> blend(0.2, 0.6);
  std::vector<Waypoint<double>> w;
  double t = 0.0;
  double tb_prev = 0.0;
  for (int i = 0; i < n; ++i) {
    Lwa4dJoints phi = lwa4d_nominal<double>();
    for (int j = 0; j < 7; ++j) phi(j) += joint(rng);
    if (i == 0) start = phi;
    const Pose<double> p = chain.forward_kinematics(phi);
    Waypoint<double> wp;
    wp.tb = blend(rng);
    t += i == 0 ? 0.0 : std::max(spacing(rng), 1.6 * (wp.tb + tb_prev));
    wp.t = t;
    wp.x = p.x;
    wp.q = p.q;
    w.push_back(wp);
    tb_prev = wp.tb;
  }
  return w;
}

// Every command of `run` (its `out`, cycle by cycle, `dt` s apart, and `phi`, the joint angles
// after each) within velocity, acceleration and jerk limits from the first cycle on, and every
// joint within its position limits.
template <class Run>
void expect_bounded(const Run& run, double dt = 0.001) {
  const auto limits = lwa4d_limits<double>();
  Lwa4dJoints v = Lwa4dJoints::Zero();
  Lwa4dJoints a = Lwa4dJoints::Zero();
  for (std::size_t k = 0; k < run.out.size(); ++k) {
    const auto& o = run.out[k];
    ASSERT_TRUE(o.velocity.allFinite());
    const Lwa4dJoints dv = (o.velocity - v) / dt;
    for (int i = 0; i < 7; ++i) {
      ASSERT_LE(std::abs(o.velocity(i)), limits.velocity(i) * (1 + 1e-9)) << "cycle " << k << " joint " << i + 1;
      ASSERT_LE(std::abs(dv(i)), limits.acceleration(i) * (1 + 1e-6)) << "cycle " << k << " joint " << i + 1;
      ASSERT_LE(std::abs(dv(i) - a(i)) / dt, limits.jerk(i) * (1 + 1e-6)) << "cycle " << k << " joint " << i + 1;
      ASSERT_LE(run.phi[k](i), limits.upper(i) + 1e-9) << "cycle " << k << " joint " << i + 1;
      ASSERT_GE(run.phi[k](i), limits.lower(i) - 1e-9) << "cycle " << k << " joint " << i + 1;
    }
    v = o.velocity;
    a = dv;
  }
}

}  // namespace spb::test
