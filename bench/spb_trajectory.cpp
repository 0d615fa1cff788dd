// spb trajectory rows: per-cycle evaluation of Trajectory<64> (pose, pose + velocity, pose +
// velocity + acceleration; in a linear region and in a blend, marching at 1 kHz with a cursor,
// and random access) and generation against the number of waypoints, double and float; the
// C2 profile's rows next to the parabolic ones (their peer), and its jerk level.
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "harness.hpp"
#include "scenario.hpp"
#include "spb/trajectory.hpp"

namespace spb::bench {
namespace {

template <class Scalar>
using Path = Trajectory<kDefaultTrajectoryCapacity, Scalar>;

/// Where the time points of an evaluation row lie.
enum class Where { Linear, Blend, Random };

/// Piece of the evaluation path the marching rows stay in: the linear region from waypoint 2
/// to 3 (piece 5) or the blend around waypoint 3 (piece 6); 1 ms apart, 1000 points, 1 s.
constexpr int kLinearPiece = 5;
constexpr int kBlendPiece = 6;

template <class Scalar, Eval kLevel, Where kWhere, BlendProfile kProfile = BlendProfile::Parabolic>
std::unique_ptr<Runner> make_eval() {
  struct State {
    Path<Scalar> path;
    std::vector<Scalar> t;
    TrajectoryCursor cursor;
    TrajectoryCursor first;
    std::size_t i = 0;
    std::size_t last = 0;
  };
  auto s = std::make_shared<State>();
  (void)s->path.generate(waypoints_of<Scalar>(evaluation_path()), kProfile);
  std::vector<double> t;
  if constexpr (kWhere == Where::Random) {
    t = scattered(s->path.start_time(), s->path.end_time());
  } else {
    const int p = kWhere == Where::Linear ? kLinearPiece : kBlendPiece;
    const double t0 = s->path.piece_start(p), t1 = s->path.piece_start(p + 1);
    t = spread(t0, t0 + std::min(t1 - t0, 1.0));
  }
  for (double v : t) s->t.push_back(static_cast<Scalar>(v));
  (void)s->path.template evaluate<kLevel>(s->t[0], s->first);
  auto eval = [s] {
    s->last = s->i;
    s->i = s->i + 1 == s->t.size() ? 0 : s->i + 1;
    if constexpr (kWhere == Where::Random) {
      TrajectoryCursor fresh{-1};  // no piece remembered: the binary search of sample(t)
      return s->path.template evaluate<kLevel>(s->t[s->last], fresh);
    } else {
      if (s->last == 0) s->cursor = s->first;
      return s->path.template evaluate<kLevel>(s->t[s->last], s->cursor);
    }
  };
  auto verify = [s](const Sample<Scalar>& r) {
    if (s->path.size() == 0) return std::string("generation failed");
    const Sample<Scalar> full = s->path.sample(s->t[s->last]);
    const Scalar tol = sizeof(Scalar) == 4 ? Scalar(1e-5) : Scalar(1e-12);
    const Region expected = kWhere == Where::Linear  ? Region::Linear
                            : kWhere == Where::Blend ? Region::Blend
                                                     : full.region;
    if (r.region != expected)
      return "sample at t = " + std::to_string(s->t[s->last]) + " in region " +
             std::to_string(static_cast<int>(r.region)) + ", expected " +
             std::to_string(static_cast<int>(expected));
    if (!r.x.allFinite() || std::abs(r.q.norm() - Scalar(1)) > tol)
      return std::string("non-finite position or non-unit quaternion");
    if ((r.x - full.x).norm() > tol || r.q.angularDistance(full.q) > Scalar(10) * tol)
      return std::string("pose differs from sample()");
    if (kLevel != Eval::Pose && ((r.v - full.v).norm() > tol || (r.omega - full.omega).norm() > tol))
      return std::string("velocity differs from sample()");
    if ((kLevel == Eval::Acceleration || kLevel == Eval::Jerk) &&
        ((r.a - full.a).norm() > tol || (r.alpha - full.alpha).norm() > tol))
      return std::string("acceleration differs from sample()");
    if (kLevel == Eval::Jerk && ((r.jerk - full.jerk).norm() > tol || (r.angular_jerk - full.angular_jerk).norm() > tol))
      return std::string("jerk differs from sample()");
    return std::string();
  };
  return make_runner(eval, verify);
}

template <class Scalar>
std::unique_ptr<Runner> make_generation(int n) {
  struct State {
    Path<Scalar> path;
    std::vector<Waypoint<Scalar>> w;
  };
  auto s = std::make_shared<State>();
  s->w = waypoints_of<Scalar>(random_path(n));
  auto eval = [s] { return s->path.generate(s->w).ok(); };
  auto verify = [s, n](bool ok) {
    return ok && s->path.size() == n ? std::string() : std::string("generation failed");
  };
  return make_runner(eval, verify);
}

}  // namespace

void add_spb_trajectory_cases(std::vector<Case>& cases) {
  const auto row = [&](std::string id, std::string label, std::string peer, auto make) {
    cases.push_back({std::move(id), Section::Evaluation, std::move(label), std::move(peer), true,
                     kPeriod, "", 0, make});
  };
  using enum Eval;
  using enum Where;
  row("spb.pv.linear.d", "spb pose+vel, linear region, double (Table I: 0.39 us)", "kdl.pv.linear",
      make_eval<double, Velocity, Linear>);
  row("spb.pv.blend.d", "spb pose+vel, blend region, double (Table I: 1.3 us)", "kdl.pv.blend",
      make_eval<double, Velocity, Blend>);
  row("spb.pose.linear.d", "spb pose only, linear region, double", "eigen.slerp",
      make_eval<double, Pose, Linear>);
  row("spb.pose.blend.d", "spb pose only, blend region, double", "", make_eval<double, Pose, Blend>);
  row("spb.pva.linear.d", "spb pose+vel+acc, linear region, double", "kdl.pva.linear",
      make_eval<double, Acceleration, Linear>);
  row("spb.pva.blend.d", "spb pose+vel+acc, blend region, double", "kdl.pva.blend",
      make_eval<double, Acceleration, Blend>);
  row("spb.pva.random.d", "spb pose+vel+acc, random access (binary search), whole path, double",
      "kdl.pva.random", make_eval<double, Acceleration, Random>);
  constexpr BlendProfile kC2 = BlendProfile::C2;
  row("spb.c2.pv.linear.d", "spb C2 profile pose+vel, linear region, double", "spb.pv.linear.d",
      make_eval<double, Velocity, Linear, kC2>);
  row("spb.c2.pv.blend.d", "spb C2 profile pose+vel, blend region, double", "spb.pv.blend.d",
      make_eval<double, Velocity, Blend, kC2>);
  row("spb.c2.pva.linear.d", "spb C2 profile pose+vel+acc, linear region, double", "spb.pva.linear.d",
      make_eval<double, Acceleration, Linear, kC2>);
  row("spb.c2.pva.blend.d", "spb C2 profile pose+vel+acc, blend region, double", "spb.pva.blend.d",
      make_eval<double, Acceleration, Blend, kC2>);
  row("spb.pvaj.blend.d", "spb pose+vel+acc+jerk, blend region, double", "spb.pva.blend.d",
      make_eval<double, Jerk, Blend>);
  row("spb.c2.pvaj.blend.d", "spb C2 profile pose+vel+acc+jerk, blend region, double", "spb.pvaj.blend.d",
      make_eval<double, Jerk, Blend, kC2>);
  row("spb.c2.pva.blend.f", "spb C2 profile pose+vel+acc, blend region, float", "spb.c2.pva.blend.d",
      make_eval<float, Acceleration, Blend, kC2>);
  row("spb.pv.linear.f", "spb pose+vel, linear region, float", "spb.pv.linear.d",
      make_eval<float, Velocity, Linear>);
  row("spb.pv.blend.f", "spb pose+vel, blend region, float", "spb.pv.blend.d",
      make_eval<float, Velocity, Blend>);
  row("spb.pva.random.f", "spb pose+vel+acc, random access, float", "spb.pva.random.d",
      make_eval<float, Acceleration, Random>);
  for (int n : kGenerationSizes)
    cases.push_back({"spb.gen." + std::to_string(n) + ".d", Section::Generation,
                     "spb generate, double, n = " + std::to_string(n), "kdl.gen." + std::to_string(n),
                     true, 1, "spb", n, [n] { return make_generation<double>(n); }});
  cases.push_back({"spb.gen.64.f", Section::Generation, "spb generate, float, n = 64 (no slope)",
                   "spb.gen.64.d", true, 1, "", kCapacity,
                   [] { return make_generation<float>(kCapacity); }});
}

}  // namespace spb::bench
