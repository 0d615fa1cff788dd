// Joint-limited retiming of waypoint paths (see joint_retiming.hpp), compiled with the shipping
// flags for the default trajectory capacity and the LWA4D in double and float.

#include "spb/joint_retiming.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace spb {

template <int Capacity, int Dofs, class Scalar>
void JointRetiming<Capacity, Dofs, Scalar>::apply(std::span<const Waypoint<Scalar>> waypoints, int n) noexcept {
  // Shrinks every blend by a few ulps so that windows that touched still fit after rounding.
  constexpr Scalar kShrink = Scalar(1) - Scalar(16) * std::numeric_limits<Scalar>::epsilon();
  for (int j = 0; j < n; ++j) {
    const Waypoint<Scalar>& w = waypoints[static_cast<std::size_t>(j)];
    Waypoint<Scalar>& o = work_[j];
    o.x = w.x;
    o.q = w.q;
    if (j == 0) {
      o.t = w.t;
    } else {
      o.t = work_[j - 1].t + factor_[j - 1] * (w.t - waypoints[static_cast<std::size_t>(j - 1)].t);
    }
    const Scalar f = j == 0 ? factor_[0] : j == n - 1 ? factor_[n - 2] : std::min(factor_[j - 1], factor_[j]);
    o.tb = w.tb * f * kShrink;
  }
}

template <int Capacity, int Dofs, class Scalar>
Status JointRetiming<Capacity, Dofs, Scalar>::simulate(const Chain<Dofs, Scalar>& chain, const JointVector& start,
                                                       const JointLimits<Dofs, Scalar>& limits,
                                                       const JointVector& acceleration,
                                                       const JointRetimingConfig<Scalar>& config) noexcept {
  using std::abs;
  using std::sqrt;
  WorkspaceController<Dofs, Scalar> controller(chain);
  WorkspaceControllerConfig<Scalar> gains = config.controller;
  gains.k_phi = Scalar(0);
  JointLimits<Dofs, Scalar> unbounded = limits;
  unbounded.velocity.setConstant(std::numeric_limits<Scalar>::max());
  if (const Status s = controller.configure(gains, unbounded, start); !s.ok()) return s;
  const int n = count_;
  for (int k = 0; k < n; ++k) need_[k] = Scalar(0);
  const int iterations = report_.iterations + 1;
  report_ = JointRetimingReport<Scalar>{};
  report_.iterations = iterations;
  const Scalar t0 = trajectory_.start_time();
  const Scalar length = trajectory_.end_time() - t0;
  report_.duration = length;
  const Scalar period = gains.period;
  const auto steps = static_cast<long>(std::ceil(length / period));
  JointVector phi = start;
  JointVector previous = JointVector::Zero();
  TrajectoryCursor cursor;
  typename WorkspaceController<Dofs, Scalar>::Command cmd;
  for (long s = 0; s <= steps; ++s) {
    const Scalar t = t0 + std::min(static_cast<Scalar>(s) * period, length);
    const Sample<Scalar> ref = trajectory_.sample(t, cursor);
    if (const Status st = controller.step(ref, phi, cmd); !st.ok()) return st;
    if (cmd.position_limited) return Status(Error::JointLimit, ref.index);
    Scalar need(0);
    for (int i = 0; i < Dofs; ++i) {
      const Scalar v = abs(cmd.velocity(i)) / limits.velocity(i);
      const Scalar a = abs(cmd.velocity(i) - previous(i)) / (period * acceleration(i));
      if (v > report_.velocity_share) {
        report_.velocity_share = v;
        report_.velocity_joint = i;
        report_.velocity_time = t;
      }
      if (a > report_.acceleration_share) {
        report_.acceleration_share = a;
        report_.acceleration_joint = i;
        report_.acceleration_time = t;
      }
      need = std::max({need, v, sqrt(a)});
    }
    if (!std::isfinite(need)) return Status(Error::NonFinite);
    report_.max_position_error = std::max(report_.max_position_error, cmd.position_error);
    const int j = ref.index;
    const bool blend = ref.region == Region::Blend;
    const int first = blend ? j - 1 : (ref.region == Region::Hold && j > 0 ? j - 1 : j);
    const int last = blend ? j : first;
    for (int k = std::max(first, 0); k <= std::min(last, n - 2); ++k) need_[k] = std::max(need_[k], need);
    previous = cmd.velocity;
    phi += cmd.velocity * period;
  }
  return Status();
}

template <int Capacity, int Dofs, class Scalar>
Status JointRetiming<Capacity, Dofs, Scalar>::retime(const Chain<Dofs, Scalar>& chain,
                                                     std::span<const Waypoint<Scalar>> waypoints,
                                                     const JointVector& start, const JointLimits<Dofs, Scalar>& limits,
                                                     const JointVector& acceleration,
                                                     const JointRetimingConfig<Scalar>& config,
                                                     std::span<Waypoint<Scalar>> out) noexcept {
  report_ = JointRetimingReport<Scalar>{};
  count_ = 0;
  if (!start.allFinite() || !limits.velocity.allFinite() || !acceleration.allFinite() ||
      !std::isfinite(config.target)) {
    return Status(Error::NonFinite);
  }
  if (!(config.target > Scalar(0)) || config.target > Scalar(1) || config.max_iterations < 1) {
    return Status(Error::InvalidArgument);
  }
  for (int i = 0; i < Dofs; ++i) {
    if (!(limits.velocity(i) > Scalar(0)) || !(acceleration(i) > Scalar(0))) return Status(Error::InfeasibleLimits, i);
  }
  if (const Status s = trajectory_.generate(waypoints); !s.ok()) return s;
  const int n = trajectory_.size();
  if (out.size() < waypoints.size()) return Status(Error::CapacityExceeded, static_cast<std::int32_t>(out.size()));
  count_ = n;
  for (int k = 0; k < n; ++k) factor_[k] = Scalar(1);
  auto evaluate = [&]() -> Status {
    apply(waypoints, n);
    if (const Status s = trajectory_.generate(std::span<const Waypoint<Scalar>>(work_, static_cast<std::size_t>(n)));
        !s.ok()) {
      return Status(Error::InfeasibleLimits);
    }
    return simulate(chain, start, limits, acceleration, config);
  };
  auto largest_need = [&]() {
    Scalar m(0);
    for (int k = 0; k + 1 < n; ++k) m = std::max(m, need_[k]);
    return m;
  };
  bool done = false;
  Scalar uniform(0);
  for (int it = 0; it < config.max_iterations && !done; ++it) {
    if (const Status s = evaluate(); !s.ok()) return s;
    if (it == 0) uniform = largest_need() / config.target * report_.duration;
    done = largest_need() <= Scalar(1);
    for (int k = 0; k + 1 < n; ++k) {
      if (need_[k] > Scalar(0) && need_[k] < kTightShare * config.target) done = false;
    }
    if (done) break;
    for (int k = 0; k + 1 < n; ++k) {
      if (!(need_[k] > Scalar(0))) continue;
      factor_[k] *= std::clamp(need_[k] / config.target, Scalar(0.25), Scalar(4));
    }
  }
  // Out of iterations: slow the whole path down until it holds (the need falls as 1/f).
  for (int it = 0; it < 20 && !done; ++it) {
    if (const Status s = evaluate(); !s.ok()) return s;
    const Scalar m = largest_need();
    done = m <= Scalar(1);
    if (!done) {
      for (int k = 0; k + 1 < n; ++k) factor_[k] *= m / config.target;
    }
  }
  if (!done) return Status(Error::InfeasibleLimits);
  report_.uniform_duration = uniform;
  std::copy(work_, work_ + n, out.begin());
  return Status();
}

template class JointRetiming<kDefaultTrajectoryCapacity, kLwa4dDofs, double>;
template class JointRetiming<kDefaultTrajectoryCapacity, kLwa4dDofs, float>;

}  // namespace spb
