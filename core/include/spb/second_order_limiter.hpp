#pragma once
// One step of a second-order tracker: a value follows a target with its rate of change inside
// [rate_lo, rate_hi] and the rate's own change bounded by max_change per second. The law is the
// time-optimal one of a double integrator in discrete time: the largest rate r from which
// braking at max_change (c) per step still stops within a distance d,
//   r(d) = sqrt((c dt / 2)^2 + 2 c d) - c dt / 2,
// toward the target (capped so that one step never jumps past it) and toward the value's bounds
// (so they are not overshot), plus the target's own rate as feed-forward, so a smoothly moving
// target is followed without a steady lag. The tracking cycle uses it twice:
// the speed factor sigma (rate d(sigma)/dt, change d2(sigma)/dt2) in trajectory_clock.hpp, and
// each joint's velocity command (rate = acceleration, change = jerk) in joint_motion_filter.hpp.

#include <algorithm>
#include <cmath>

namespace spb {

/// The largest rate from which braking at `max_change` per second, one step of `dt` at a time,
/// still stops within `distance` (0 for distance <= 0; see the file comment).
template <class Scalar>
[[nodiscard]] Scalar braking_rate(Scalar distance, Scalar max_change, Scalar dt) noexcept {
  if (!(distance > Scalar(0))) return Scalar(0);
  const Scalar h = Scalar(0.5) * max_change * dt;
  return std::sqrt(h * h + Scalar(2) * max_change * distance) - h;
}

/// Advances `value` and `rate` by one step of `dt` s toward `target` (moving at `target_rate`)
/// kept inside [value_lo, value_hi]: the rate is also held to what can still stop at those
/// bounds (braking_rate()), so the value does not overshoot them beyond round-off while the
/// bounds hold still. The new rate is in [rate_lo, rate_hi] when the old one was, and
/// |new rate - old rate| <= max_change * dt always. Preconditions: value_lo <= value_hi,
/// rate_lo <= 0 <= rate_hi, max_change > 0, dt > 0, all finite. Real-time safe.
/// `next_dt` (default: dt) is the step expected next: after a longer step (a host that skipped
/// releases: dt > next_dt) the rate is also held to what still brakes before the bounds in
/// steps of next_dt from where this step ends, r <= braking_rate(d - r dt, max_change, next_dt),
/// so the steps that follow need not overshoot them.
template <class Scalar>
void second_order_step(Scalar& value, Scalar& rate, Scalar target, Scalar target_rate, Scalar value_lo,
                       Scalar value_hi, Scalar rate_lo, Scalar rate_hi, Scalar max_change, Scalar dt,
                       Scalar next_dt = Scalar(0)) noexcept {
  using std::abs;
  const Scalar error = std::clamp(target, value_lo, value_hi) - value;
  const Scalar magnitude = abs(error);
  const Scalar pull = std::min(braking_rate(magnitude, max_change, dt), magnitude / dt);
  // One step of slack (max_change dt^2) keeps round-off and the discrete braking inside.
  const Scalar slack = max_change * dt * dt;
  Scalar up = std::min(rate_hi, braking_rate(value_hi - value - slack, max_change, dt));
  Scalar down = std::max(rate_lo, -braking_rate(value - value_lo - slack, max_change, dt));
  if (next_dt > Scalar(0) && next_dt < dt) {
    // The root of r^2 + 2 b r - 2 c d = 0, b = c (next_dt / 2 + dt): braking_rate() from the
    // step's end.
    const Scalar b = max_change * (Scalar(0.5) * next_dt + dt);
    const auto after = [&](Scalar d) {
      return d > Scalar(0) ? std::sqrt(b * b + Scalar(2) * max_change * d) - b : Scalar(0);
    };
    up = std::min(up, after(value_hi - value - slack));
    down = std::max(down, -after(value - value_lo - slack));
  }
  const Scalar desired = std::clamp(target_rate + (error < Scalar(0) ? -pull : pull), std::min(down, Scalar(0)),
                                    std::max(up, Scalar(0)));
  const Scalar step = max_change * dt;
  rate += std::clamp(desired - rate, -step, step);
  value += rate * dt;
}

}  // namespace spb
