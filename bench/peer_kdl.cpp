// Orocos KDL peers (Debian liborocos-kdl-dev): the rounded-composite Cartesian trajectory
// (Path_RoundedComposite + RotationalInterpolation_SingleAxis + VelocityProfile_Trap) on the
// evaluation path, its generation on the random paths, and FK, Jacobian and pinv_nso on the
// same standard-DH LWA4 chain. Built only when KDL is found.
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolvervel_pinv_nso.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/path_roundedcomposite.hpp>
#include <kdl/rotational_interpolation_sa.hpp>
#include <kdl/trajectory_segment.hpp>
#include <kdl/velocityprofile_trap.hpp>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "harness.hpp"
#include "scenario.hpp"

namespace spb::bench {
namespace {

constexpr double kRadius = 0.02;    ///< corner rounding radius (m)
constexpr double kEqRadius = 0.1;   ///< metres per radian of rotation in the path length
constexpr double kMaxVel = 0.1;     ///< trapezoidal profile, path units per second
constexpr double kMaxAcc = 0.5;     ///< path units per second squared

KDL::Frame to_frame(const PoseWaypoint& w) {
  return KDL::Frame(KDL::Rotation::Quaternion(w.q.x(), w.q.y(), w.q.z(), w.q.w()),
                    KDL::Vector(w.x.x(), w.x.y(), w.x.z()));
}

/// Builds the rounded composite trajectory through the waypoints' poses (KDL times its own
/// motion with the trapezoidal profile; the waypoint times are not used).
std::unique_ptr<KDL::Trajectory_Segment> build(const std::vector<PoseWaypoint>& w) {
  auto* path = new KDL::Path_RoundedComposite(kRadius, kEqRadius,
                                              new KDL::RotationalInterpolation_SingleAxis());
  for (const PoseWaypoint& p : w) path->Add(to_frame(p));
  path->Finish();
  auto* profile = new KDL::VelocityProfile_Trap(kMaxVel, kMaxAcc);
  profile->SetProfile(0.0, path->PathLength());
  return std::make_unique<KDL::Trajectory_Segment>(path, profile);
}

bool finite(const KDL::Twist& t) {
  for (int i = 0; i < 6; ++i)
    if (!std::isfinite(t[i])) return false;
  return true;
}

bool valid(const KDL::Frame& f) {
  double x, y, z, w;
  f.M.GetQuaternion(x, y, z, w);
  return std::isfinite(f.p.x() + f.p.y() + f.p.z()) &&
         std::abs(x * x + y * y + z * z + w * w - 1.0) < 1e-9;
}

/// Time interval of the middle segment of the given kind (line or circle) of the trajectory.
std::pair<double, double> segment_times(KDL::Trajectory_Segment& traj, KDL::Path::IdentifierType kind) {
  auto* path = static_cast<KDL::Path_RoundedComposite*>(traj.GetPath());
  std::vector<std::pair<double, double>> found;
  for (int i = 0; i < path->GetNrOfSegments(); ++i) {
    if (path->GetSegment(i)->getIdentifier() != kind) continue;
    found.emplace_back(i == 0 ? 0.0 : path->GetLengthToEndOfSegment(i - 1),
                       path->GetLengthToEndOfSegment(i));
  }
  const auto [s0, s1] = found[found.size() / 2];
  KDL::VelocityProfile* profile = traj.GetProfile();
  auto time_at = [&](double s) {
    double lo = 0.0, hi = traj.Duration();
    for (int k = 0; k < 100; ++k) {
      const double mid = 0.5 * (lo + hi);
      (profile->Pos(mid) < s ? lo : hi) = mid;
    }
    return 0.5 * (lo + hi);
  };
  return {time_at(s0), time_at(s1)};
}

struct PvaResult {
  KDL::Frame pose;
  KDL::Twist vel;
  KDL::Twist acc;
};

/// Evaluation rows: marching through the middle segment of `kind`, or (random) seeded
/// random times over the whole trajectory.
template <bool kAcc>
std::unique_ptr<Runner> make_eval(KDL::Path::IdentifierType kind, bool random = false) {
  struct State {
    std::unique_ptr<KDL::Trajectory_Segment> traj;
    std::vector<double> t;
    std::size_t i = 0;
  };
  auto s = std::make_shared<State>();
  s->traj = build(evaluation_path());
  if (random) {
    s->t = scattered(0.0, s->traj->Duration());
  } else {
    const auto [t0, t1] = segment_times(*s->traj, kind);
    s->t = spread(t0, t1);
  }
  auto eval = [s] {
    const double t = s->t[s->i];
    s->i = s->i + 1 == s->t.size() ? 0 : s->i + 1;
    PvaResult r{s->traj->Pos(t), s->traj->Vel(t), KDL::Twist::Zero()};
    if constexpr (kAcc) r.acc = s->traj->Acc(t);
    return r;
  };
  auto verify = [](const PvaResult& r) {
    return valid(r.pose) && finite(r.vel) && finite(r.acc) ? std::string()
                                                           : std::string("non-finite KDL sample");
  };
  return make_runner(eval, verify);
}

std::unique_ptr<Runner> make_generation(int n) {
  struct State {
    std::vector<KDL::Frame> frames;
  };
  auto s = std::make_shared<State>();
  for (const PoseWaypoint& p : random_path(n)) s->frames.push_back(to_frame(p));
  auto eval = [s] {
    auto* path = new KDL::Path_RoundedComposite(kRadius, kEqRadius,
                                                new KDL::RotationalInterpolation_SingleAxis());
    for (const KDL::Frame& f : s->frames) path->Add(f);
    path->Finish();
    auto* profile = new KDL::VelocityProfile_Trap(kMaxVel, kMaxAcc);
    profile->SetProfile(0.0, path->PathLength());
    const KDL::Trajectory_Segment traj(path, profile);
    return traj.Duration();
  };
  auto verify = [](double duration) {
    return std::isfinite(duration) && duration > 0 ? std::string()
                                                   : std::string("bad KDL trajectory duration");
  };
  return make_runner(eval, verify);
}

KDL::Chain lwa4_chain() {
  KDL::Chain chain;
  for (std::size_t i = 0; i < 7; ++i)
    chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ),
                                  KDL::Frame::DH(0.0, kLwa4Alpha[i], kLwa4D[i], 0.0)));
  return chain;
}

/// Which part of KDL's control pipeline a row runs.
enum class Stage { Fk, Jacobian, PinvNso, Step };

struct KinResult {
  KDL::Frame pose;
  double qdot_norm;
};

std::unique_ptr<Runner> make_kinematics(Stage stage) {
  struct State {
    KDL::Chain chain = lwa4_chain();
    std::vector<ControlInput> in = control_inputs();
    std::vector<KDL::JntArray> q;
    std::vector<KDL::Twist> twist;
    KDL::JntArray weights{7};
    KDL::JntArray opt{7};
    std::unique_ptr<KDL::ChainFkSolverPos_recursive> fk;
    std::unique_ptr<KDL::ChainJntToJacSolver> jac;
    std::unique_ptr<KDL::ChainIkSolverVel_pinv_nso> ik;
    KDL::Jacobian J{7};
    KDL::JntArray qdot{7};
    std::size_t i = 0;
    std::size_t last = 0;
  };
  auto s = std::make_shared<State>();
  for (const ControlInput& c : s->in) {
    KDL::JntArray q(7);
    for (unsigned j = 0; j < 7; ++j) q(j) = c.q[j];
    s->q.push_back(q);
    s->twist.emplace_back(KDL::Vector(c.twist[0], c.twist[1], c.twist[2]),
                          KDL::Vector(c.twist[3], c.twist[4], c.twist[5]));
  }
  for (unsigned j = 0; j < 7; ++j) {
    s->weights(j) = 1.0;
    s->opt(j) = s->in[0].q_rest[j];
  }
  s->fk = std::make_unique<KDL::ChainFkSolverPos_recursive>(s->chain);
  s->jac = std::make_unique<KDL::ChainJntToJacSolver>(s->chain);
  s->ik = std::make_unique<KDL::ChainIkSolverVel_pinv_nso>(s->chain, s->opt, s->weights);
  auto eval = [s, stage] {
    const std::size_t i = s->i;
    s->last = i;
    s->i = s->i + 1 == s->q.size() ? 0 : s->i + 1;
    KinResult r{KDL::Frame::Identity(), 0.0};
    if (stage == Stage::Fk || stage == Stage::Step) s->fk->JntToCart(s->q[i], r.pose);
    if (stage == Stage::Jacobian || stage == Stage::Step) s->jac->JntToJac(s->q[i], s->J);
    if (stage == Stage::PinvNso || stage == Stage::Step) {
      s->ik->CartToJnt(s->q[i], s->twist[i], s->qdot);
      r.qdot_norm = s->qdot.data.norm();
    }
    return r;
  };
  auto verify = [s, stage](const KinResult& r) {
    if (!valid(r.pose) || !std::isfinite(r.qdot_norm)) return std::string("non-finite KDL result");
    if (stage == Stage::Jacobian &&
        (s->J.data - lwa4_jacobian(s->in[s->last].q)).norm() > 1e-9)
      return std::string("KDL chain's Jacobian differs from the DH reference");
    return std::string();
  };
  return make_runner(eval, verify);
}

}  // namespace

void add_peer_kdl_cases(std::vector<Case>& cases) {
  using KDL::Path;
  cases.push_back({"kdl.pv.linear", Section::Evaluation,
                   "peer: KDL rounded composite, pose+vel, line segment", "", false, kPeriod, "",
                   0, [] { return make_eval<false>(Path::ID_LINE); }});
  cases.push_back({"kdl.pv.blend", Section::Evaluation,
                   "peer: KDL rounded composite, pose+vel, rounded corner", "", false, kPeriod,
                   "", 0, [] { return make_eval<false>(Path::ID_CIRCLE); }});
  cases.push_back({"kdl.pva.linear", Section::Evaluation,
                   "peer: KDL rounded composite, pose+vel+acc, line segment", "", false, kPeriod,
                   "", 0, [] { return make_eval<true>(Path::ID_LINE); }});
  cases.push_back({"kdl.pva.blend", Section::Evaluation,
                   "peer: KDL rounded composite, pose+vel+acc, rounded corner", "", false,
                   kPeriod, "", 0, [] { return make_eval<true>(Path::ID_CIRCLE); }});
  cases.push_back({"kdl.pva.random", Section::Evaluation,
                   "peer: KDL rounded composite, pose+vel+acc, random access, whole path", "",
                   false, kPeriod, "", 0, [] { return make_eval<true>(Path::ID_LINE, true); }});
  for (int n : kGenerationSizes)
    cases.push_back({"kdl.gen." + std::to_string(n), Section::Generation,
                     "peer: KDL rounded composite + trap profile, n = " + std::to_string(n), "",
                     false, 1, "kdl", n, [n] { return make_generation(n); }});
  cases.push_back({"kdl.fk", Section::Control, "peer: KDL ChainFkSolverPos_recursive", "", false,
                   kPeriod, "", 0, [] { return make_kinematics(Stage::Fk); }});
  cases.push_back({"kdl.jacobian", Section::Control, "peer: KDL ChainJntToJacSolver", "", false,
                   kPeriod, "", 0, [] { return make_kinematics(Stage::Jacobian); }});
  cases.push_back({"kdl.pinv_nso", Section::Control, "peer: KDL ChainIkSolverVel_pinv_nso", "",
                   false, kPeriod, "", 0, [] { return make_kinematics(Stage::PinvNso); }});
  cases.push_back({"kdl.step", Section::Control, "peer: KDL FK + Jacobian + pinv_nso", "", false,
                   kPeriod, "", 0, [] { return make_kinematics(Stage::Step); }});
}

}  // namespace spb::bench
