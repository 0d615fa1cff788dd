// The time parameterization (time_parameterization.hpp; the derivation and the search in
// docs/time-parameterization.md), compiled once for double and once for float with the
// shipping flags (no exceptions, no RTTI, no Eigen heap): BasicTimeParameterization works on
// its owner's arrays, so every TimeParameterization<Capacity, Scalar> runs this code.

#include "spb/time_parameterization.hpp"

namespace spb {

template <class Scalar>
bool BasicTimeParameterization<Scalar>::finite_limits(const MotionLimits<Scalar>& l) noexcept {
  return std::isfinite(l.max_speed) && std::isfinite(l.max_accel) && std::isfinite(l.max_angular_speed) &&
         std::isfinite(l.max_angular_accel) && !std::isnan(l.max_jerk) && !std::isnan(l.max_angular_jerk);
}
template <class Scalar>
bool BasicTimeParameterization<Scalar>::positive_limits(const MotionLimits<Scalar>& l) noexcept {
  return l.max_speed > 0 && l.max_accel > 0 && l.max_angular_speed > 0 && l.max_angular_accel > 0 &&
         l.max_jerk > 0 && l.max_angular_jerk > 0;
}

template <class Scalar>
SphericalBlendBound<Scalar> BasicTimeParameterization<Scalar>::rotation_bound(const Vec3& w1, const Vec3& w2,
                                                                           Scalar tb) const noexcept {
  return c2() ? c2_blend_bound(w1, w2, tb) : spherical_blend_bound(w1, w2, tb);
}

template <class Scalar>
Status BasicTimeParameterization<Scalar>::compute(std::span<const PoseWaypoint<Scalar>> waypoints,
                                                  const MotionLimits<Scalar>& limits, std::span<Waypoint<Scalar>> out,
                                                  BlendProfile profile) noexcept {
  profile_ = profile;
  return run(waypoints, &limits, 0, out);
}

template <class Scalar>
Status BasicTimeParameterization<Scalar>::compute(std::span<const PoseWaypoint<Scalar>> waypoints,
                                                  std::span<const MotionLimits<Scalar>> limits,
                                                  std::span<Waypoint<Scalar>> out, BlendProfile profile) noexcept {
  if (limits.size() != waypoints.size()) return {Error::InvalidArgument, -1};
  profile_ = profile;
  return run(waypoints, limits.data(), 1, out);
}

// Smallest feasible blend for waypoint j with the current segment durations, or the factors
// by which its adjacent segments must slow down before one exists.
template <class Scalar>
typename BasicTimeParameterization<Scalar>::BlendOutcome BasicTimeParameterization<Scalar>::size_blend(
    int j, int n, const PoseWaypoint<Scalar>& wp, const MotionLimits<Scalar>& l) const noexcept {
  constexpr Scalar kInf = std::numeric_limits<Scalar>::infinity();
  const Scalar min_grow = Scalar(1) + Scalar(64) * kEps;
  const Vec3 zero = Vec3::Zero();
  const Vec3 v1 = j > 0 ? Vec3(dx_[j - 1] / d_[j - 1]) : zero;
  const Vec3 v2 = j < n - 1 ? Vec3(dx_[j] / d_[j]) : zero;
  const Vec3 w1 = j > 0 ? Vec3(rv_[j - 1] / d_[j - 1]) : zero;
  const Vec3 w2 = j < n - 1 ? Vec3(rv_[j] / d_[j]) : zero;
  const bool interior = j > 0 && j < n - 1;
  const Scalar dv = (v2 - v1).norm();
  const Scalar ws = w1.norm() + w2.norm();
  BlendOutcome o;
  // Upper limits on tb: the deviations (interior waypoints) and the half-angle cap.
  Scalar hi_dev = kInf;
  // Deviation and peaks per unit |v2 - v1| (translation) and ws tb (rotation) by profile.
  const Scalar dev_trans = c2() ? Scalar(32) / Scalar(3) : Scalar(8);
  const Scalar dev_rot = c2() ? Scalar(64) / Scalar(3) : Scalar(16);
  if (interior && std::isfinite(wp.max_deviation) && dv > 0) hi_dev = dev_trans * wp.max_deviation / dv;
  if (interior && std::isfinite(wp.max_angular_deviation) && ws > 0)
    hi_dev = std::min(hi_dev, dev_rot * wp.max_angular_deviation / ws);
  const Scalar hi_cap = ws > 0 ? Scalar(2) * kMaxBlendHalfAngle<Scalar> / ws * (Scalar(1) - Scalar(64) * kEps) : kInf;
  const Scalar lo_trans = c2() ? std::max(Scalar(1.5) * dv / l.max_accel, std::sqrt(Scalar(6) * dv / l.max_jerk))
                               : dv / l.max_accel;
  auto slow_both = [&](Scalar g) {
    o.grow_in = o.grow_out = std::max(g, min_grow);
    return o;
  };
  // Rotation-only trouble: slow the side(s) rotating at least half as fast as the faster.
  auto slow_rotation = [&](Scalar g) {
    g = std::min(std::max(g, Scalar(1.001)), Scalar(2));
    const Scalar top = std::max(w1.norm(), w2.norm());
    if (w1.norm() >= top / Scalar(2)) o.grow_in = g;
    if (w2.norm() >= top / Scalar(2)) o.grow_out = g;
    return o;
  };
  auto ratio = [&](const SphericalBlendBound<Scalar>& b) {
    return std::max({b.angular_accel / l.max_angular_accel, b.angular_speed / l.max_angular_speed,
                     b.angular_jerk / l.max_angular_jerk});
  };
  // Every rotational limit holds on the blend.
  auto meets = [&](const SphericalBlendBound<Scalar>& b) {
    return b.angular_accel <= l.max_angular_accel && b.angular_speed <= l.max_angular_speed &&
           b.angular_jerk <= l.max_angular_jerk;
  };
  if (wp.blend_time > 0) {
    // Fixed tb: with tb fixed, slowing both sides by g divides every rate by at least g.
    o.tb = wp.blend_time;
    Scalar g = std::max({Scalar(1), lo_trans / o.tb, o.tb / hi_dev, o.tb / hi_cap});
    if (c2() && dv > 0) g = std::max(g, Scalar(6) * dv / (o.tb * o.tb * l.max_jerk));
    if (ws > 0 && o.tb <= hi_cap) g = std::max(g, ratio(rotation_bound(w1, w2, o.tb)));
    return g > 1 ? slow_both(g) : o;
  }
  const Scalar floor_tb =
      kMinBlendFraction * std::min(j > 0 ? d_[j - 1] : d_[j], j < n - 1 ? d_[j] : d_[j - 1]);
  Scalar tb = std::max(lo_trans, floor_tb);
  if (ws > 0) {
    // The linear part of the bound is exactly K1/tb for the acceleration and constant for
    // the speed: evaluated at a tiny tb it gives a lower limit on tb and the speed overshoot.
    const Scalar ref_tb = Scalar(1e-3) * hi_cap;
    const SphericalBlendBound<Scalar> ref = rotation_bound(w1, w2, ref_tb);
    if (ref.angular_speed > l.max_angular_speed) {
      o.tb = std::min(tb, hi_cap);
      return slow_both(ref.angular_speed / l.max_angular_speed * (Scalar(1) + Scalar(1e-9)));
    }
    tb = std::max({tb, ref.angular_accel * ref_tb / l.max_angular_accel,
                   std::sqrt(ref.angular_jerk / l.max_angular_jerk) * ref_tb});
    // Fixed point tb <- tb * alpha_bound(tb) / alpha_max (exact for bounds K1/tb + K2),
    // forced upward by a step that doubles after a few iterations so that it ends.
    Scalar step = std::max(Scalar(1e-7), Scalar(64) * kEps);
    bool found = false;
    Scalar last = tb;
    for (int it = 0; it < kMaxBlendIterations && tb <= hi_cap; ++it) {
      const SphericalBlendBound<Scalar> b = rotation_bound(w1, w2, tb);
      last = tb;
      if (meets(b)) {
        found = true;
        break;
      }
      if (b.angular_speed > l.max_angular_speed) break;  // grows with tb: no larger tb helps
      tb = std::max({tb * b.angular_accel / l.max_angular_accel,
                     tb * std::sqrt(b.angular_jerk / l.max_angular_jerk), tb * (Scalar(1) + step)});
      if (it >= 8) step *= Scalar(2);
    }
    if (!found) {
      // Slowing both sides and the blend by g keeps c1, c2 and divides alpha by g^2.
      o.tb = std::min(last, hi_cap);
      const Scalar r = ratio(rotation_bound(w1, w2, o.tb));
      return slow_rotation(std::isfinite(r) ? std::sqrt(r) : Scalar(1.1));
    }
  }
  if (tb > hi_dev) {
    // Slowing both sides by g divides the needed tb by g and multiplies hi_dev by g.
    o.tb = hi_dev;
    return slow_both(std::max(std::sqrt(tb / hi_dev), Scalar(1.001)));
  }
  o.tb = tb;
  return o;
}

// Writes t and tb. Rounding in t_(k+1) = t_k + duration can make touching blend windows
// overlap by an ulp in the trajectory's own check, so t_(k+1) is nudged up until it passes.
template <class Scalar>
Status BasicTimeParameterization<Scalar>::write_times(std::span<const PoseWaypoint<Scalar>> wps, int n,
                                                      std::span<Waypoint<Scalar>> out) noexcept {
  const int m = n - 1;
  const Scalar half = Scalar(0.5);
  Scalar t = 0;
  for (int j = 0; j < n; ++j) {
    Waypoint<Scalar>& o = out[static_cast<std::size_t>(j)];
    o.tb = tb_[j];
    o.x = wps[static_cast<std::size_t>(j)].x;
    o.q = q_[j];
    if (j > 0) {
      const Waypoint<Scalar>& p = out[static_cast<std::size_t>(j - 1)];
      const Scalar end_prev = j - 1 == 0 ? p.t + p.tb : p.t + half * p.tb;
      for (int ulp = 0; ulp < 64; ++ulp) {
        const Scalar begin = j == m ? t - o.tb : t - half * o.tb;
        if (end_prev <= begin && t > p.t) break;
        t = std::nextafter(t, std::numeric_limits<Scalar>::infinity());
      }
    }
    o.t = t;
    if (!std::isfinite(o.t) || !std::isfinite(o.tb) || !(o.tb > 0)) return {Error::InfeasibleLimits, j};
    if (j < m) {
      Scalar seg = d_[j];
      if (j == 0) seg += tb_[0] * half;
      if (j == m - 1) seg += tb_[n - 1] * half;
      t += seg;
    }
  }
  return {};
}

template <class Scalar>
Status BasicTimeParameterization<Scalar>::run(std::span<const PoseWaypoint<Scalar>> wps,
                                              const MotionLimits<Scalar>* limits, int stride,
                                              std::span<Waypoint<Scalar>> out) noexcept {
  const std::size_t count = wps.size();
  if (count < 2) return {Error::TooFewWaypoints, -1};
  if (count > static_cast<std::size_t>(capacity_)) return {Error::CapacityExceeded, capacity_};
  if (out.size() < count) return {Error::CapacityExceeded, static_cast<std::int32_t>(out.size())};
  const int n = static_cast<int>(count);
  auto lim = [&](int j) -> const MotionLimits<Scalar>& { return limits[j * stride]; };
  for (int j = 0; j < n; ++j) {
    const PoseWaypoint<Scalar>& w = wps[static_cast<std::size_t>(j)];
    const MotionLimits<Scalar>& l = lim(j);
    if (!w.x.allFinite() || !w.q.coeffs().allFinite() || std::isnan(w.blend_time) ||
        std::isnan(w.max_deviation) || std::isnan(w.max_angular_deviation) || !std::isfinite(w.blend_time)) {
      return {Error::NonFinite, j};
    }
    if (!finite_limits(l)) return {Error::NonFinite, stride ? j : -1};
    if (!positive_limits(l)) return {Error::InfeasibleLimits, stride ? j : -1};
    if (!c2() && (std::isfinite(l.max_jerk) || std::isfinite(l.max_angular_jerk))) {
      return {Error::InvalidArgument, stride ? j : -1};
    }
    if (std::abs(w.q.norm() - Scalar(1)) > kUnitTolerance) return {Error::NotUnitQuaternion, j};
    if (w.blend_time < 0) return {Error::NonPositiveBlend, j};
    if (!(w.max_deviation > 0) || !(w.max_angular_deviation > 0)) return {Error::InfeasibleLimits, j};
    q_[j] = w.q.normalized();
    if (j > 0 && q_[j - 1].dot(q_[j]) < 0) q_[j].coeffs() = -q_[j].coeffs();
  }
  for (int k = 0; k + 1 < n; ++k) {
    const auto& a = wps[static_cast<std::size_t>(k)];
    const auto& b = wps[static_cast<std::size_t>(k + 1)];
    dx_[k] = b.x - a.x;
    rv_[k] = rotation_vector(Eigen::Quaternion<Scalar>(q_[k + 1] * q_[k].conjugate()));
    const Scalar len = dx_[k].norm();
    const Scalar ang = rv_[k].norm();
    const Scalar scale = Scalar(1) + std::max(a.x.norm(), b.x.norm());
    if (len <= Scalar(16) * kEps * scale && ang <= Scalar(16) * kEps) {
      return {Error::ZeroLengthSegment, k + 1};
    }
    if (len <= Scalar(16) * kEps * scale) dx_[k].setZero();
    if (ang <= Scalar(16) * kEps) rv_[k].setZero();
    const MotionLimits<Scalar>& la = lim(k);
    const MotionLimits<Scalar>& lb = lim(k + 1);
    d_[k] = std::max(dx_[k].norm() / std::min(la.max_speed, lb.max_speed),
                     rv_[k].norm() / std::min(la.max_angular_speed, lb.max_angular_speed));
    if (!(d_[k] > 0) || !std::isfinite(d_[k])) return {Error::InfeasibleLimits, k + 1};
  }
  const int m = n - 1;
  for (int pass = 0; pass < kMaxPasses; ++pass) {
    for (int k = 0; k < m; ++k) grow_[k] = 1;
    for (int j = 0; j < n; ++j) {
      const BlendOutcome o = size_blend(j, n, wps[static_cast<std::size_t>(j)], lim(j));
      tb_[j] = o.tb;
      if (j > 0) grow_[j - 1] = std::max(grow_[j - 1], o.grow_in);
      if (j < m) grow_[j] = std::max(grow_[j], o.grow_out);
    }
    bool done = true;
    for (int k = 0; k < m; ++k) {
      const Scalar ratio = (tb_[k] + tb_[k + 1]) / (Scalar(2) * d_[k]);
      if (ratio > Scalar(1) - Scalar(16) * kEps) {
        grow_[k] = std::max(grow_[k], std::max(std::sqrt(ratio), Scalar(1)) * (Scalar(1) + Scalar(1e-6)));
      }
      if (grow_[k] > 1) done = false;
    }
    if (done) {
      passes_ = pass + 1;
      return write_times(wps, n, out);
    }
    for (int k = 0; k < m; ++k) {
      d_[k] *= grow_[k];
      if (!std::isfinite(d_[k])) return {Error::InfeasibleLimits, k + 1};
    }
  }
  return {Error::InfeasibleLimits, -1};
}

template SphericalBlendBound<double> spherical_blend_bound<double>(const Eigen::Matrix<double, 3, 1>&,
                                                                   const Eigen::Matrix<double, 3, 1>&,
                                                                   double) noexcept;
template SphericalBlendBound<float> spherical_blend_bound<float>(const Eigen::Matrix<float, 3, 1>&,
                                                                 const Eigen::Matrix<float, 3, 1>&,
                                                                 float) noexcept;
template class BasicTimeParameterization<double>;
template class BasicTimeParameterization<float>;

}  // namespace spb
