// spb control rows for the LWA4: forward kinematics, Jacobian, the damped pseudo-inverse of
// eq. 32 and the full control step (trajectory sample + WorkspaceController::step: FK,
// Jacobian, pseudo-inverse, null-space term, velocity and position limits), and the whole
// tracking cycle (TrackingCycle::update against an ideal arm), double and float.
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "harness.hpp"
#include "scenario.hpp"
#include "spb/damped_pseudo_inverse.hpp"
#include "spb/lwa4d.hpp"
#include "spb/tracking_cycle.hpp"
#include "spb/trajectory.hpp"
#include "spb/workspace_controller.hpp"

namespace spb::bench {
namespace {

template <class Scalar>
using Joints = Eigen::Matrix<Scalar, kLwa4dDofs, 1>;

template <class Scalar>
std::vector<Joints<Scalar>> joint_inputs() {
  std::vector<Joints<Scalar>> q;
  for (const ControlInput& c : control_inputs()) q.push_back(c.q.cast<Scalar>());
  return q;
}

/// Cycles through a row's n prepared inputs: next(n) is the index of this call's input.
struct InputCycle {
  std::size_t i = 0;     ///< index of the next call's input
  std::size_t last = 0;  ///< index of the last call's input
  std::size_t next(std::size_t n) {
    last = i;
    i = i + 1 == n ? 0 : i + 1;
    return last;
  }
};

/// The LWA4 chain and the shared joint configurations of the FK and Jacobian rows.
template <class Scalar>
struct ChainInputs {
  Chain<kLwa4dDofs, Scalar> chain = lwa4d_chain<Scalar>();
  std::vector<ControlInput> in = control_inputs();
  std::vector<Joints<Scalar>> q = joint_inputs<Scalar>();
  InputCycle cycle;
  /// This call's configuration; advances the cycle.
  const Joints<Scalar>& next() { return q[cycle.next(q.size())]; }
  /// The last call's configuration in double, the input of the DH reference.
  const Eigen::Matrix<double, 7, 1>& last_input() const { return in[cycle.last].q; }
};

/// Empty when `error` from the DH reference is within the Scalar's tolerance, else what differs.
template <class Scalar>
std::string dh_reference_check(const char* what, double error) {
  return error < (sizeof(Scalar) == 4 ? 1e-5 : 1e-12)
             ? std::string()
             : std::string(what) + " differs from the DH reference by " + std::to_string(error);
}

template <class Scalar>
std::unique_ptr<Runner> make_fk() {
  auto s = std::make_shared<ChainInputs<Scalar>>();
  auto eval = [s] { return s->chain.forward_kinematics(s->next()); };
  auto verify = [s](const Pose<Scalar>& p) {
    const Eigen::Isometry3d tool = lwa4_frames(s->last_input())[7];
    return dh_reference_check<Scalar>(
        "FK", (p.x.template cast<double>() - tool.translation()).norm() +
                  p.q.template cast<double>().angularDistance(Eigen::Quaterniond(tool.linear())));
  };
  return make_runner(eval, verify);
}

template <class Scalar>
std::unique_ptr<Runner> make_jacobian() {
  auto s = std::make_shared<ChainInputs<Scalar>>();
  auto eval = [s] { return s->chain.jacobian(s->next()); };
  auto verify = [s](const Eigen::Matrix<Scalar, 6, kLwa4dDofs>& j) {
    return dh_reference_check<Scalar>(
        "Jacobian", (j.template cast<double>() - lwa4_jacobian(s->last_input())).norm());
  };
  return make_runner(eval, verify);
}

template <class Scalar>
std::unique_ptr<Runner> make_pinv() {
  struct State {
    std::vector<Eigen::Matrix<Scalar, 6, kLwa4dDofs>> j;
    DampedPseudoInverse<kLwa4dDofs, Scalar> pinv;
    InputCycle cycle;
  };
  auto s = std::make_shared<State>();
  for (const ControlInput& c : control_inputs()) s->j.push_back(lwa4_jacobian(c.q).cast<Scalar>());
  auto eval = [s] {
    return s->pinv.compute(s->j[s->cycle.next(s->j.size())], static_cast<Scalar>(kSMin)).ok();
  };
  auto verify = [s](bool ok) {
    if (!ok) return std::string("DampedPseudoInverse::compute failed");
    const Eigen::Matrix<Scalar, 6, kLwa4dDofs>& j = s->j[s->cycle.last];
    const Eigen::Matrix<Scalar, kLwa4dDofs, 6>& p = s->pinv.matrix();
    const Scalar tolerance = sizeof(Scalar) == 4 ? Scalar(1e-3) : Scalar(1e-9);
    if (!s->pinv.damped() && (j * p * j - j).norm() > tolerance * (Scalar(1) + j.norm()))
      return std::string("undamped pseudo-inverse fails J J+ J = J");
    if (!p.allFinite() || (p * j * p - p).norm() > tolerance * (Scalar(1) + p.norm()))
      return std::string("pseudo-inverse fails J+ J J+ = J+");
    return std::string();
  };
  return make_runner(eval, verify);
}

template <class Scalar>
std::unique_ptr<Runner> make_step() {
  using Controller = WorkspaceController<kLwa4dDofs, Scalar>;
  struct State {
    Chain<kLwa4dDofs, Scalar> chain = lwa4d_chain<Scalar>();
    Controller controller{chain};
    Trajectory<kDefaultTrajectoryCapacity, Scalar> trajectory;
    TrajectoryCursor cursor;
    std::vector<Joints<Scalar>> q = joint_inputs<Scalar>();
    std::vector<Scalar> t;
    typename Controller::Command command;
    InputCycle cycle;
  };
  auto s = std::make_shared<State>();
  (void)s->trajectory.generate(waypoints_of<Scalar>(evaluation_path()));
  (void)s->controller.configure(typename Controller::Config{}, lwa4d_limits<Scalar>(),
                                lwa4d_nominal<Scalar>());
  for (double t : spread(s->trajectory.start_time(), s->trajectory.end_time()))
    s->t.push_back(static_cast<Scalar>(t));
  auto eval = [s] {
    const std::size_t i = s->cycle.next(s->t.size());
    if (i == 0) s->cursor = TrajectoryCursor{};
    const Sample<Scalar> ref = s->trajectory.template evaluate<Eval::Velocity>(s->t[i], s->cursor);
    return s->controller.step(ref, s->q[i], s->command).ok();
  };
  auto verify = [s](bool ok) {
    if (s->trajectory.size() == 0) return std::string("trajectory generation failed");
    if (!ok) return std::string("WorkspaceController::step failed");
    return s->command.velocity.allFinite() ? std::string() : std::string("non-finite command");
  };
  return make_runner(eval, verify);
}

// One TrackingCycle::update per call while an ideal arm (phi += v dt) follows the evaluation
// path; the run restarts from its first waypoint when it has stopped.
template <class Scalar>
std::unique_ptr<Runner> make_cycle() {
  using Cycle = TrackingCycle<kLwa4dDofs, Scalar>;
  struct State {
    Chain<kLwa4dDofs, Scalar> chain = lwa4d_chain<Scalar>();
    Cycle cycle{chain};
    Trajectory<kDefaultTrajectoryCapacity, Scalar> trajectory;
    Joints<Scalar> start = lwa4d_nominal<Scalar>();
    Joints<Scalar> phi = lwa4d_nominal<Scalar>();
    typename Cycle::Input in;
    typename Cycle::Output out;
    Status started = Error::InvalidArgument;
    std::uint64_t k = 0;
    std::uint64_t runs = 0;
    void restart() {
      started = cycle.start(trajectory);
      phi = start;
      out = typename Cycle::Output{};
      ++runs;
    }
  };
  auto s = std::make_shared<State>();
  (void)s->trajectory.generate(waypoints_of<Scalar>(evaluation_path()));
  (void)s->cycle.configure({}, {}, lwa4d_limits<Scalar>(), lwa4d_nominal<Scalar>());
  if (s->trajectory.size() > 0) {
    // Start on the path: joint angles whose flange pose is the first waypoint.
    WorkspaceController<kLwa4dDofs, Scalar> ik(s->chain);
    (void)ik.configure({}, lwa4d_limits<Scalar>(), lwa4d_nominal<Scalar>());
    typename WorkspaceController<kLwa4dDofs, Scalar>::Command c;
    const Pose<Scalar> first{s->trajectory.waypoint(0).x, s->trajectory.waypoint(0).q};
    for (int i = 0; i < 20000 && ik.step(hold_reference(first), s->start, c).ok(); ++i) {
      s->start += c.velocity * Scalar(0.001);
    }
  }
  s->restart();
  auto eval = [s] {
    if (s->out.disable) s->restart();
    if (s->out.finished) s->cycle.request_stop(StopReason::Completed);
    s->in.position = s->phi;
    s->in.valid = true;
    s->in.stamp = std::chrono::milliseconds(s->k);
    s->in.cycle = s->k++;
    s->cycle.update(s->in, s->out);
    s->phi += s->out.velocity * Scalar(0.001);
    return s->out.state;
  };
  auto verify = [s](TrackingState) {
    if (s->trajectory.size() == 0) return std::string("trajectory generation failed");
    if (!s->started.ok()) return std::string("TrackingCycle::start failed");
    if (!s->out.velocity.allFinite()) return std::string("non-finite command");
    if (s->runs == 1 && s->out.reason != StopReason::None && s->out.reason != StopReason::Completed)
      return std::string("the tracking cycle stopped: ") + to_string(s->out.reason);
    return std::string();
  };
  return make_runner(eval, verify);
}

}  // namespace

void add_spb_control_cases(std::vector<Case>& cases) {
  const auto row = [&](std::string id, std::string label, std::string peer, auto make) {
    cases.push_back({std::move(id), Section::Control, std::move(label), std::move(peer), true,
                     kPeriod, "", 0, make});
  };
  row("spb.fk.d", "spb forward kinematics, double", "kdl.fk", make_fk<double>);
  row("spb.jacobian.d", "spb Jacobian, double", "kdl.jacobian", make_jacobian<double>);
  row("spb.pinv.d", "spb damped pseudo-inverse (eq. 32), double", "eigen.svd_pinv", make_pinv<double>);
  row("spb.pinv.f", "spb damped pseudo-inverse (eq. 32), float", "spb.pinv.d", make_pinv<float>);
  row("spb.step.d", "spb full control step (sample + FK + J + J+ + null space + limits), double",
      "kdl.step", make_step<double>);
  row("spb.step.f", "spb full control step, float", "spb.step.d", make_step<float>);
  row("spb.cycle.d", "spb tracking cycle (clock + sample + control step + governor + filter + stops), double",
      "spb.step.d", make_cycle<double>);
  row("spb.cycle.f", "spb tracking cycle, float", "spb.cycle.d", make_cycle<float>);
}

}  // namespace spb::bench
