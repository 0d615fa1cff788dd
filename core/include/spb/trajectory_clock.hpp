#pragma once
// The trajectory clock of the tracking cycle: reference time tau advances by the speed factor
// sigma in [0, 1] per cycle, tau_(k+1) = tau_k + (sigma_k + sigma_(k+1)) / 2 * dt, so the
// reference slows down, pauses and stops on the path instead of leaving it. sigma follows its
// target (operator speed, pause, stop, joint limits) through a second-order limiter
// (second_order_limiter.hpp): d(sigma)/dt stays inside the bounds the caller gives each cycle
// and d2(sigma)/dt2 within max_rate_change, so the reference stays continuous in velocity.
// The reference time advances only when advance() is called, once per executed cycle: a late
// or skipped release never makes it jump.
//
// A reference sampled at tau with the path's derivatives x' = dx/dtau, x'' = d2x/dtau2 has,
// in real time t (chain rule, exact):
//   v = sigma x',   a = sigma^2 x'' + (d sigma/dt) x'     (and the same for omega, alpha).

#include <algorithm>
#include <cmath>

#include "spb/second_order_limiter.hpp"
#include "spb/trajectory.hpp"

namespace spb {

/// Reference time tau (s) and speed factor sigma of a trajectory run. Real-time safe, no heap.
template <class Scalar>
class TrajectoryClock {
 public:
  /// Starts at clock time `tau` with sigma = 0 at rest (d(sigma)/dt = 0).
  void reset(Scalar tau) noexcept {
    tau_ = tau;
    sigma_ = Scalar(0);
    rate_ = Scalar(0);
  }

  /// One cycle of `dt` s: sigma moves toward `target` (clamped to [0, 1]) with d(sigma)/dt in
  /// [rate_lo, rate_hi] (rate_lo <= 0 <= rate_hi) and |d2(sigma)/dt2| <= max_rate_change; tau
  /// advances by the mean sigma of the cycle times dt. Real-time safe.
  void advance(Scalar target, Scalar rate_lo, Scalar rate_hi, Scalar max_rate_change, Scalar dt) noexcept {
    const Scalar before = sigma_;
    second_order_step(sigma_, rate_, target, Scalar(0), Scalar(0), Scalar(1), rate_lo, rate_hi, max_rate_change, dt);
    // The limiter stops one step of slack short of its bounds; within it, land on 0 or 1 (a
    // change of the rate within max_rate_change * dt, of sigma within max_rate_change * dt^2).
    const Scalar slack = max_rate_change * dt * dt;
    const bool still = std::abs(rate_) <= max_rate_change * dt;
    if (sigma_ <= Scalar(0) || (still && target <= Scalar(0) && sigma_ <= slack)) {
      sigma_ = Scalar(0);
      rate_ = Scalar(0);
    } else if (sigma_ >= Scalar(1) || (still && target >= Scalar(1) && sigma_ >= Scalar(1) - slack)) {
      sigma_ = Scalar(1);
      rate_ = Scalar(0);
    }
    tau_ += (before + sigma_) * Scalar(0.5) * dt;
  }

  /// Clock time tau (s): where on the trajectory the reference is.
  [[nodiscard]] Scalar time() const noexcept { return tau_; }
  /// Speed factor sigma = d(tau)/dt in [0, 1].
  [[nodiscard]] Scalar sigma() const noexcept { return sigma_; }
  /// d(sigma)/dt (1/s).
  [[nodiscard]] Scalar rate() const noexcept { return rate_; }

  /// `path` (the trajectory's sample at time(), derivatives with respect to tau) in real time:
  /// velocities times sigma, accelerations sigma^2 x'' + (d sigma/dt) x' (see the file
  /// comment). Real-time safe.
  [[nodiscard]] Sample<Scalar> in_real_time(const Sample<Scalar>& path) const noexcept {
    Sample<Scalar> s = path;
    const Scalar s2 = sigma_ * sigma_;
    s.v = sigma_ * path.v;
    s.omega = sigma_ * path.omega;
    s.a = s2 * path.a + rate_ * path.v;
    s.alpha = s2 * path.alpha + rate_ * path.omega;
    return s;
  }

 private:
  Scalar tau_ = Scalar(0);
  Scalar sigma_ = Scalar(0);
  Scalar rate_ = Scalar(0);
};

}  // namespace spb
