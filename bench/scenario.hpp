#pragma once
// The inputs every benchmark row shares, so that spb and its peers see comparable work: the
// waypoint sets (one fixed path for per-cycle evaluation, seeded random paths for generation),
// the time points, the LWA4 chain's DH parameters and seeded joint configurations.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <random>
#include <vector>

#include "spb/trajectory.hpp"

namespace spb::bench {

/// Inputs per case: the calls cycle through this many time points or configurations.
inline constexpr std::size_t kPeriod = 1000;
/// Seed of every random input of the bench.
inline constexpr unsigned kSeed = 20260101U;
/// Largest waypoint count of the generation rows (the capacity of Trajectory<64>).
inline constexpr int kCapacity = 64;
/// Waypoint counts of the generation rows.
inline constexpr std::array<int, 5> kGenerationSizes{2, 8, 16, 32, kCapacity};

/// A pose waypoint in double precision, the common form of spb's and KDL's inputs.
struct PoseWaypoint {
  double t;   ///< time (s)
  double tb;  ///< blend time (s)
  Eigen::Vector3d x;
  Eigen::Quaterniond q;
};

/// The evaluation path: 6 waypoints 2.5 s apart with 1 s blends in the LWA4's workspace, each
/// turning 0.5-0.8 rad about a different axis. Linear pieces last 1.5 s, blends 1 s.
inline std::vector<PoseWaypoint> evaluation_path() {
  using Eigen::AngleAxisd;
  using Eigen::Vector3d;
  const std::array<Vector3d, 6> x{Vector3d(0.45, -0.20, 0.55), Vector3d(0.50, -0.05, 0.60),
                                  Vector3d(0.40, 0.10, 0.65), Vector3d(0.55, 0.20, 0.50),
                                  Vector3d(0.45, 0.05, 0.40), Vector3d(0.50, -0.10, 0.50)};
  const std::array<AngleAxisd, 5> turn{
      AngleAxisd(0.6, Vector3d(0, 0, 1)), AngleAxisd(0.7, Vector3d(1, 1, 0).normalized()),
      AngleAxisd(-0.5, Vector3d(0, 1, 0)), AngleAxisd(0.8, Vector3d(1, -1, 1).normalized()),
      AngleAxisd(0.55, Vector3d(1, 0, 0))};
  std::vector<PoseWaypoint> w;
  Eigen::Quaterniond q(AngleAxisd(std::numbers::pi, Vector3d::UnitY()));
  for (std::size_t i = 0; i < x.size(); ++i) {
    w.push_back({2.5 * static_cast<double>(i), 1.0, x[i], q});
    if (i < turn.size()) q = (Eigen::Quaterniond(turn[i]) * q).normalized();
  }
  return w;
}

/// The path as spb waypoints in Scalar precision.
template <class Scalar>
std::vector<Waypoint<Scalar>> waypoints_of(const std::vector<PoseWaypoint>& path) {
  std::vector<Waypoint<Scalar>> w;
  for (const PoseWaypoint& p : path)
    w.push_back({static_cast<Scalar>(p.t), static_cast<Scalar>(p.tb), p.x.cast<Scalar>(),
                 p.q.cast<Scalar>()});
  return w;
}

/// A seeded random path of n waypoints for the generation rows: steps of 5-15 cm in random
/// directions (each within 70 degrees of the previous one, so KDL can round every corner),
/// turns of 0.2-0.8 rad about random axes, 1 s apart with 0.3 s blends.
inline std::vector<PoseWaypoint> random_path(int n, unsigned seed = kSeed) {
  std::mt19937 rng(seed + static_cast<unsigned>(n));
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_real_distribution<double> step(0.05, 0.15);
  std::uniform_real_distribution<double> angle(0.2, 0.8);
  auto direction = [&] {
    Eigen::Vector3d d;
    do d = Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
    while (d.norm() < 0.1 || d.norm() > 1.0);
    return Eigen::Vector3d(d.normalized());
  };
  std::vector<PoseWaypoint> w;
  Eigen::Vector3d x(0.45, 0.0, 0.55);
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  Eigen::Vector3d heading = direction();
  for (int i = 0; i < n; ++i) {
    w.push_back({1.0 * i, 0.3, x, q});
    Eigen::Vector3d d;
    do d = direction();
    while (d.dot(heading) < 0.35);
    heading = d;
    x += step(rng) * heading;
    q = (Eigen::Quaterniond(Eigen::AngleAxisd(angle(rng), direction())) * q).normalized();
  }
  return w;
}

/// kPeriod time points spread evenly over the open interval (a, b), in increasing order.
inline std::vector<double> spread(double a, double b, std::size_t count = kPeriod) {
  std::vector<double> t(count);
  for (std::size_t i = 0; i < count; ++i)
    t[i] = a + (b - a) * (static_cast<double>(i) + 0.5) / static_cast<double>(count);
  return t;
}

/// kPeriod seeded random time points in [a, b] (random access).
inline std::vector<double> scattered(double a, double b, std::size_t count = kPeriod) {
  std::mt19937 rng(kSeed);
  std::uniform_real_distribution<double> u(a, b);
  std::vector<double> t(count);
  for (double& v : t) v = u(rng);
  return t;
}

/// Standard DH parameters of the Schunk LWA4 (7 revolute joints, a = 0).
inline constexpr std::array<double, 7> kLwa4D{0.38, 0.0, 0.328, 0.0, 0.323, 0.0, 0.0824};
inline constexpr std::array<double, 7> kLwa4Alpha{
    -std::numbers::pi / 2, std::numbers::pi / 2, -std::numbers::pi / 2, std::numbers::pi / 2,
    -std::numbers::pi / 2, std::numbers::pi / 2, 0.0};

/// Damping threshold s_min of eq. 32 in every pseudo-inverse row (the paper's LWA4 value).
inline constexpr double kSMin = 0.01;

/// Joint configuration, desired twist (v, omega in world) and null-space goal for one
/// control step.
struct ControlInput {
  Eigen::Matrix<double, 7, 1> q;
  Eigen::Matrix<double, 6, 1> twist;
  Eigen::Matrix<double, 7, 1> q_rest;
};

/// kPeriod seeded control inputs: joints uniform in +-2 rad with |q4| >= 0.3 rad (the elbow
/// away from its singularity), twists up to 0.2 m/s and 0.5 rad/s per axis.
inline std::vector<ControlInput> control_inputs(std::size_t count = kPeriod) {
  std::mt19937 rng(kSeed);
  std::uniform_real_distribution<double> joint(-2.0, 2.0);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<ControlInput> in(count);
  for (ControlInput& c : in) {
    for (int j = 0; j < 7; ++j) c.q[j] = joint(rng);
    if (std::abs(c.q[3]) < 0.3) c.q[3] = c.q[3] < 0 ? -0.3 - c.q[3] : 0.3 + c.q[3];
    for (int j = 0; j < 3; ++j) c.twist[j] = 0.2 * unit(rng);
    for (int j = 3; j < 6; ++j) c.twist[j] = 0.5 * unit(rng);
    c.q_rest.setZero();
    c.q_rest[3] = 1.2;
  }
  return in;
}

/// Frames 0..7 of the standard-DH LWA4 at q (frame 0 = world, frame 7 = tool flange): the
/// reference the spb and KDL rows are checked against (prepared once, never measured).
inline std::array<Eigen::Isometry3d, 8> lwa4_frames(const Eigen::Matrix<double, 7, 1>& q) {
  std::array<Eigen::Isometry3d, 8> frame;
  frame[0] = Eigen::Isometry3d::Identity();
  for (std::size_t i = 0; i < 7; ++i)
    frame[i + 1] = frame[i] * Eigen::AngleAxisd(q[static_cast<Eigen::Index>(i)], Eigen::Vector3d::UnitZ()) *
                   Eigen::Translation3d(0, 0, kLwa4D[i]) *
                   Eigen::AngleAxisd(kLwa4Alpha[i], Eigen::Vector3d::UnitX());
  return frame;
}

/// Geometric Jacobian (rows v then omega, world frame) of the LWA4 tool flange at q.
inline Eigen::Matrix<double, 6, 7> lwa4_jacobian(const Eigen::Matrix<double, 7, 1>& q) {
  const std::array<Eigen::Isometry3d, 8> frame = lwa4_frames(q);
  Eigen::Matrix<double, 6, 7> J;
  for (std::size_t i = 0; i < 7; ++i) {
    const Eigen::Vector3d z = frame[i].linear().col(2);
    J.col(static_cast<Eigen::Index>(i)) << z.cross(frame[7].translation() - frame[i].translation()), z;
  }
  return J;
}

}  // namespace spb::bench
