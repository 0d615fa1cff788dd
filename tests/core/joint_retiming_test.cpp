// Joint-limited retiming of the LWA4D: examples/fig5.csv and seeded random reachable waypoint
// files are retimed with the waypoints kept, and an independent 1 kHz closed loop (the
// workspace controller with the LWA4D's real velocity limits, which must never have to scale)
// keeps every joint within 100 % of its velocity and acceleration limits and reaches at least
// 90 % of one of them; bad input gets its error.

#include "spb/joint_retiming.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "spb/inverse_kinematics.hpp"
#include "spb/joint_move.hpp"
#include "spb/lwa4d.hpp"

namespace {

template <class Scalar>
using Vector7 = Eigen::Matrix<Scalar, 7, 1>;
template <class Scalar>
using Retiming = spb::JointRetiming<spb::kDefaultTrajectoryCapacity, 7, Scalar>;

// The rows of a waypoint CSV whose columns are t,tb,x,y,z,qw,qx,qy,qz in that order.
std::vector<spb::Waypoint<double>> read_fig5() {
  std::ifstream in(SPB_EXAMPLES_DIR "/fig5.csv");
  EXPECT_TRUE(in.good());
  std::vector<spb::Waypoint<double>> w;
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header) {
      EXPECT_EQ(line, "t,tb,x,y,z,qw,qx,qy,qz");
      header = false;
      continue;
    }
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream row(line);
    spb::Waypoint<double> p;
    row >> p.t >> p.tb >> p.x(0) >> p.x(1) >> p.x(2) >> p.q.w() >> p.q.x() >> p.q.y() >> p.q.z();
    w.push_back(p);
  }
  return w;
}

template <class Scalar>
std::vector<spb::Waypoint<Scalar>> cast(const std::vector<spb::Waypoint<double>>& w) {
  std::vector<spb::Waypoint<Scalar>> out(w.size());
  for (std::size_t k = 0; k < w.size(); ++k) {
    out[k].t = static_cast<Scalar>(w[k].t);
    out[k].tb = static_cast<Scalar>(w[k].tb);
    out[k].x = w[k].x.cast<Scalar>();
    out[k].q = w[k].q.cast<Scalar>();
  }
  return out;
}

// Waypoints at the flange poses of random configurations near the nominal one, 1.5 s apart
// with 0.4 s blends: reachable along the way for these spreads.
std::vector<spb::Waypoint<double>> random_file(std::mt19937_64& rng, int count) {
  const auto chain = spb::lwa4d_chain<double>();
  std::uniform_real_distribution<double> d(-0.35, 0.35);
  std::vector<spb::Waypoint<double>> w;
  for (int k = 0; k < count; ++k) {
    Vector7<double> phi = spb::lwa4d_nominal<double>();
    for (int i = 0; i < 7; ++i) phi(i) += d(rng);
    const spb::Pose<double> p = chain.forward_kinematics(phi);
    w.push_back({1.5 * k, 0.4, p.x, p.q});
  }
  return w;
}

template <class Scalar>
Vector7<Scalar> start_of(const spb::Waypoint<Scalar>& first) {
  const auto chain = spb::lwa4d_chain<Scalar>();
  spb::Pose<Scalar> target;
  target.x = first.x;
  target.q = first.q.normalized();
  spb::InverseKinematicsSolution<7, Scalar> out;
  const Vector7<Scalar> nominal = spb::lwa4d_nominal<Scalar>();
  EXPECT_TRUE(spb::inverse_kinematics(chain, target, nominal, nominal, spb::lwa4d_limits<Scalar>(), {}, out).ok());
  EXPECT_TRUE(out.converged);
  return out.phi;
}

struct Peaks {
  double velocity = 0;
  double acceleration = 0;
};

// The independent check: the workspace controller at 1 kHz with the real velocity limits and
// k_phi = 0 tracking the retimed path; it must never scale, and the peaks are returned.
template <class Scalar>
Peaks track(const std::vector<spb::Waypoint<Scalar>>& w, const Vector7<Scalar>& start) {
  const auto chain = spb::lwa4d_chain<Scalar>();
  const auto limits = spb::lwa4d_limits<Scalar>();
  const Vector7<Scalar> accel = spb::lwa4d_move_acceleration_limits<Scalar>();
  static spb::Trajectory<spb::kDefaultTrajectoryCapacity, Scalar> trajectory;
  EXPECT_TRUE(trajectory.generate(w).ok());
  spb::WorkspaceController<7, Scalar> controller(chain);
  spb::WorkspaceControllerConfig<Scalar> config;
  config.k_phi = Scalar(0);
  EXPECT_TRUE(controller.configure(config, limits, start).ok());
  typename spb::WorkspaceController<7, Scalar>::Command cmd;
  Vector7<Scalar> phi = start;
  Vector7<Scalar> previous = Vector7<Scalar>::Zero();
  spb::TrajectoryCursor cursor;
  Peaks peaks;
  const double end = static_cast<double>(trajectory.end_time());
  for (double t = static_cast<double>(trajectory.start_time()); t <= end + 1e-9; t += 1e-3) {
    EXPECT_TRUE(controller.step(trajectory.sample(static_cast<Scalar>(t), cursor), phi, cmd).ok());
    EXPECT_FALSE(cmd.velocity_scaled) << "t " << t;
    EXPECT_FALSE(cmd.position_limited) << "t " << t;
    for (int i = 0; i < 7; ++i) {
      const double v = std::abs(static_cast<double>(cmd.velocity(i))) / static_cast<double>(limits.velocity(i));
      const double a = std::abs(static_cast<double>(cmd.velocity(i) - previous(i))) / 1e-3 /
                       static_cast<double>(accel(i));
      peaks.velocity = std::max(peaks.velocity, v);
      peaks.acceleration = std::max(peaks.acceleration, a);
    }
    previous = cmd.velocity;
    phi += cmd.velocity * config.period;
  }
  return peaks;
}

template <class Scalar>
Peaks retime_and_check(const std::vector<spb::Waypoint<Scalar>>& in, const char* name) {
  static Retiming<Scalar> retiming;
  const Vector7<Scalar> start = start_of(in.front());
  std::vector<spb::Waypoint<Scalar>> out(in.size());
  const spb::Status s = retiming.retime(spb::lwa4d_chain<Scalar>(), in, start, spb::lwa4d_limits<Scalar>(),
                                        spb::lwa4d_move_acceleration_limits<Scalar>(), {}, out);
  EXPECT_TRUE(s.ok()) << name << ": " << spb::to_string(s.error()) << " at " << s.index();
  if (!s.ok()) return {};
  for (std::size_t k = 0; k < in.size(); ++k) {
    EXPECT_EQ(out[k].x, in[k].x) << "a waypoint moved";
    EXPECT_EQ(out[k].q.coeffs(), in[k].q.coeffs()) << "a waypoint turned";
    EXPECT_GT(out[k].tb, Scalar(0));
  }
  EXPECT_EQ(out.front().t, in.front().t);
  const Peaks peaks = track(out, start);
  EXPECT_LE(peaks.velocity, 1.0 + 1e-6) << name;
  EXPECT_LE(peaks.acceleration, 1.0 + 1e-6) << name;
  EXPECT_GE(std::max(peaks.velocity, peaks.acceleration), 0.9) << name;
  const auto& r = retiming.report();
  std::printf("%s: %.3f s -> %.3f s (one factor: %.3f s), velocity %.1f %% (joint %d at %.2f s), acceleration %.1f %% (joint %d), "
              "%d simulations; check: velocity %.1f %%, acceleration %.1f %%\n",
              name, static_cast<double>(in.back().t - in.front().t), static_cast<double>(r.duration),
              static_cast<double>(r.uniform_duration),
              100 * static_cast<double>(r.velocity_share), r.velocity_joint + 1, static_cast<double>(r.velocity_time),
              100 * static_cast<double>(r.acceleration_share), r.acceleration_joint + 1, r.iterations,
              100 * peaks.velocity, 100 * peaks.acceleration);
  return peaks;
}

TEST(JointRetiming, Fig5IsRetimedWithinTheLimitsDouble) { retime_and_check(read_fig5(), "fig5 double"); }

TEST(JointRetiming, Fig5IsRetimedWithinTheLimitsFloat) { retime_and_check(cast<float>(read_fig5()), "fig5 float"); }

TEST(JointRetiming, RandomReachableFilesAreRetimedWithinTheLimits) {
  std::mt19937_64 rng(1515);
  for (int n = 0; n < 4; ++n) {
    const std::string name = "random " + std::to_string(n);
    retime_and_check(random_file(rng, 3 + n), name.c_str());
  }
}

TEST(JointRetiming, ASlowFileIsSpedUp) {
  std::vector<spb::Waypoint<double>> w = read_fig5();
  for (auto& p : w) {
    p.t *= 10.0;
    p.tb *= 10.0;
  }
  const Peaks before = track(w, start_of(w.front()));
  EXPECT_LT(std::max(before.velocity, before.acceleration), 0.5);
  retime_and_check(w, "fig5 ten times slower");
}

TEST(JointRetiming, BadInputGetsItsError) {
  static Retiming<double> retiming;
  const auto chain = spb::lwa4d_chain<double>();
  const auto limits = spb::lwa4d_limits<double>();
  const Vector7<double> accel = spb::lwa4d_move_acceleration_limits<double>();
  std::vector<spb::Waypoint<double>> w = read_fig5();
  const Vector7<double> start = start_of(w.front());
  std::vector<spb::Waypoint<double>> out(w.size());
  EXPECT_EQ(retiming.retime(chain, w, start, limits, accel, {}, std::span(out).first(3)),
            spb::Status(spb::Error::CapacityExceeded, 3));
  Vector7<double> bad = accel;
  bad(2) = 0.0;
  EXPECT_EQ(retiming.retime(chain, w, start, limits, bad, {}, out), spb::Status(spb::Error::InfeasibleLimits, 2));
  bad = start;
  bad(0) = std::nan("");
  EXPECT_EQ(retiming.retime(chain, w, bad, limits, accel, {}, out), spb::Status(spb::Error::NonFinite));
  spb::JointRetimingConfig<double> config;
  config.target = 1.5;
  EXPECT_EQ(retiming.retime(chain, w, start, limits, accel, config, out), spb::Status(spb::Error::InvalidArgument));
  auto late = w;
  late[2].t = late[1].t;
  EXPECT_EQ(retiming.retime(chain, late, start, limits, accel, {}, out), spb::Status(spb::Error::NonIncreasingTime, 2));
  // A path through a joint limit: joint 4 (index 3) is narrowed so that fig5 needs it beyond.
  auto narrow = limits;
  narrow.upper(3) = start(3) + 0.01;
  narrow.lower(3) = start(3) - 0.01;
  EXPECT_EQ(retiming.retime(chain, w, start, narrow, accel, {}, out).error(), spb::Error::JointLimit);
}

}  // namespace
