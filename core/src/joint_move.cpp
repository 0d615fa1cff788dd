// Synchronised jerk-limited joint move (see joint_move.hpp), compiled with the shipping flags
// for the LWA4D in double and float.

#include "spb/joint_move.hpp"

#include <algorithm>
#include <cmath>

namespace spb {

template <int Dofs, class Scalar>
Status JointMove<Dofs, Scalar>::plan(const JointVector& start, const JointVector& target,
                                     const JointLimits<Dofs, Scalar>& limits, const JointVector& acceleration,
                                     const JointVector& jerk) noexcept {
  using std::cbrt;
  using std::sqrt;
  *this = JointMove{};
  for (int i = 0; i < Dofs; ++i) {
    const Scalar values[] = {start(i), target(i), limits.lower(i), limits.upper(i), limits.velocity(i),
                             acceleration(i), jerk(i)};
    for (const Scalar v : values) {
      if (!std::isfinite(v)) return Status(Error::NonFinite, i);
    }
    if (!(limits.lower(i) < limits.upper(i)) || !(limits.velocity(i) > Scalar(0)) ||
        !(acceleration(i) > Scalar(0)) || !(jerk(i) > Scalar(0))) {
      return Status(Error::InfeasibleLimits, i);
    }
    if (target(i) < limits.lower(i) || target(i) > limits.upper(i)) return Status(Error::JointLimit, i);
  }
  Profile profile[static_cast<std::size_t>(Dofs)] = {};
  Scalar minimum_time[static_cast<std::size_t>(Dofs)] = {};
  Scalar duration(0);
  int slowest = -1;
  for (int i = 0; i < Dofs; ++i) {
    Profile& p = profile[i];
    const Scalar delta = target(i) - start(i);
    p.distance = std::abs(delta);
    p.sign = delta < Scalar(0) ? Scalar(-1) : Scalar(1);
    if (!(p.distance > Scalar(0))) continue;
    const Scalar v = limits.velocity(i);
    const Scalar a = acceleration(i);
    const Scalar j = jerk(i);
    if (v * j >= a * a) {
      p.tj = a / j;
      p.ta = p.tj + v / a;
    } else {
      p.tj = sqrt(v / j);
      p.ta = Scalar(2) * p.tj;
    }
    p.tv = p.distance / v - p.ta;
    if (p.tv < Scalar(0)) {
      p.tv = Scalar(0);
      if (p.distance >= Scalar(2) * a * a * a / (j * j)) {
        p.tj = a / j;
        p.ta = p.tj / Scalar(2) + sqrt(p.tj * p.tj / Scalar(4) + p.distance / a);
      } else {
        p.tj = cbrt(p.distance / (Scalar(2) * j));
        p.ta = Scalar(2) * p.tj;
      }
    }
    minimum_time[i] = Scalar(2) * p.ta + p.tv;
    if (minimum_time[i] > duration) {
      duration = minimum_time[i];
      slowest = i;
    }
  }
  for (int i = 0; i < Dofs; ++i) {
    Profile& p = profile[i];
    if (!(p.distance > Scalar(0))) continue;
    const Scalar k = i == slowest ? Scalar(1) : duration / minimum_time[i];
    p.tj *= k;
    p.ta *= k;
    p.tv = std::max(Scalar(0), duration - Scalar(2) * p.ta);
    p.jerk = p.distance / (p.tj * (p.ta - p.tj) * (p.ta + p.tv));
  }
  for (int i = 0; i < Dofs; ++i) {
    if (!std::isfinite(profile[i].jerk) || !std::isfinite(duration)) return Status(Error::NonFinite, i);
  }
  start_ = start;
  target_ = target;
  std::copy(profile, profile + Dofs, profile_);
  duration_ = duration;
  slowest_ = slowest;
  return Status();
}

template <int Dofs, class Scalar>
JointMoveSample<Dofs, Scalar> JointMove<Dofs, Scalar>::sample(Scalar t) const noexcept {
  JointMoveSample<Dofs, Scalar> out;
  if (!(t > Scalar(0))) {
    out.position = start_;
    return out;
  }
  if (t >= duration_) {
    out.position = target_;
    return out;
  }
  for (int i = 0; i < Dofs; ++i) {
    const Profile& p = profile_[i];
    if (!(p.distance > Scalar(0))) {
      out.position(i) = start_(i);
      continue;
    }
    // The first half of the profile at u; the second half is its mirror image.
    const bool second = t > duration_ / Scalar(2);
    const Scalar u = second ? duration_ - t : t;
    const Scalar peak_a = p.jerk * p.tj;
    const Scalar peak_v = peak_a * (p.ta - p.tj);
    Scalar x;
    Scalar v;
    Scalar a;
    if (u <= p.tj) {
      a = p.jerk * u;
      v = p.jerk * u * u / Scalar(2);
      x = p.jerk * u * u * u / Scalar(6);
    } else if (u <= p.ta - p.tj) {
      a = peak_a;
      v = peak_a * (u - p.tj / Scalar(2));
      x = peak_a * (u * u / Scalar(2) - p.tj * u / Scalar(2) + p.tj * p.tj / Scalar(6));
    } else if (u <= p.ta) {
      const Scalar s = p.ta - u;
      a = p.jerk * s;
      v = peak_v - p.jerk * s * s / Scalar(2);
      x = peak_v * p.ta / Scalar(2) - peak_v * s + p.jerk * s * s * s / Scalar(6);
    } else {
      a = Scalar(0);
      v = peak_v;
      x = peak_v * p.ta / Scalar(2) + peak_v * (u - p.ta);
    }
    if (second) {
      x = p.distance - x;
      a = -a;
    }
    out.position(i) = start_(i) + p.sign * x;
    out.velocity(i) = p.sign * v;
    out.acceleration(i) = p.sign * a;
  }
  return out;
}

template class JointMove<kLwa4dDofs, double>;
template class JointMove<kLwa4dDofs, float>;

}  // namespace spb
