// The trajectory algorithm (trajectory.hpp), compiled once for double and once for float:
// BasicTrajectory works on its owner's buffers, so every Trajectory<Capacity, Scalar> runs
// this code and no user of the header recompiles it.
#include "spb/trajectory.hpp"

namespace spb {


template <class Scalar>
Status BasicTrajectory<Scalar>::generate(std::span<const Waypoint<Scalar>> input,
                                              BlendProfile profile) noexcept {
  clear();
  // A local copy of the buffer pointers: the calls below cannot change them, so they stay in
  // registers instead of being reloaded from *this after every store and call.
  const Buffers buf = buffers_;
  if (input.size() < 2) return Status(Error::TooFewWaypoints, -1);
  if (input.size() > static_cast<std::size_t>(capacity_)) return Status(Error::CapacityExceeded, capacity_);
  const int n = static_cast<int>(input.size());
  const Scalar half = Scalar(0.5);
  // Blend windows: [t0, t0 + tb0] first, [tn - tbn, tn] last, [t - tb/2, t + tb/2] otherwise.
  const auto blend_begin = [&](int i) {
    const Waypoint<Scalar>& w = input[index(i)];
    if (i == 0) return w.t;
    return i == n - 1 ? w.t - w.tb : w.t - half * w.tb;
  };
  const auto blend_end = [&](int i) {
    const Waypoint<Scalar>& w = input[index(i)];
    if (i == n - 1) return w.t;
    return i == 0 ? w.t + w.tb : w.t + half * w.tb;
  };
  for (int i = 0; i < n; ++i) {
    const Waypoint<Scalar>& w = input[index(i)];
    if (!detail::all_finite(w)) return Status(Error::NonFinite, i);
    const Scalar norm = w.q.norm();
    if (!(std::abs(norm - Scalar(1)) <= kUnitNormTolerance)) return Status(Error::NotUnitQuaternion, i);
    if (!(w.tb > Scalar(0))) return Status(Error::NonPositiveBlend, i);
    if (i > 0 && !(w.t > input[index(i - 1)].t)) return Status(Error::NonIncreasingTime, i);
    if (i > 0 && !(blend_end(i - 1) <= blend_begin(i))) return Status(Error::BlendOverlap, i);
  }

  for (int i = 0; i < n; ++i) {
    Waypoint<Scalar> w = input[index(i)];
    w.q.coeffs() /= w.q.norm();
    if (i > 0 && w.q.coeffs().dot(buf.waypoints[index(i - 1)].q.coeffs()) < Scalar(0)) {
      w.q.coeffs() = -w.q.coeffs();
    }
    buf.waypoints[index(i)] = w;
  }

  // Knots: user waypoint 0, virtual copy of it, user waypoints 1..n-2, virtual copy of n-1,
  // user waypoint n-1. Knot j (1 <= j <= n) carries the blend of user waypoint j-1.
  const int knots = n + 2;
  for (int j = 0; j < knots; ++j) {
    const int user = std::clamp(j - 1, 0, n - 1);
    const Waypoint<Scalar>& w = buf.waypoints[index(user)];
    buf.knot_q[index(j)] = w.q;
    buf.knot_x[index(j)] = w.x;
    buf.knot_time[index(j)] = w.t;
  }
  buf.knot_time[1] = buf.waypoints[0].t + half * buf.waypoints[0].tb;
  buf.knot_time[index(n)] = buf.waypoints[index(n - 1)].t - half * buf.waypoints[index(n - 1)].tb;

  for (int j = 0; j + 1 < knots; ++j) {
    Segment& s = buf.segments[index(j)];
    const Quaternion& qa = buf.knot_q[index(j)];
    const Quaternion& qb = buf.knot_q[index(j + 1)];
    const Scalar dt = buf.knot_time[index(j + 1)] - buf.knot_time[index(j)];
    const bool finite = detail::make_segment(qa, qb, buf.knot_x[index(j)], buf.knot_x[index(j + 1)], dt, s);
    if (!finite) {
      clear();
      return Status(Error::NonFinite, std::clamp(j, 0, n - 1));
    }
  }

  for (int j = 1; j <= n; ++j) {
    Blend& b = buf.blends[index(j - 1)];
    const Waypoint<Scalar>& w = buf.waypoints[index(j - 1)];
    const Segment& in = buf.segments[index(j - 1)];
    const Segment& out = buf.segments[index(j)];
    const Scalar t_in = buf.knot_time[index(j)] - buf.knot_time[index(j - 1)];
    const Scalar t_out = buf.knot_time[index(j + 1)] - buf.knot_time[index(j)];
    const bool finite = detail::make_blend(buf.knot_x[index(j)], in, out, t_in, t_out, w.tb, blend_begin(j - 1),
                                           blend_end(j - 1), b);
    if (!finite) {
      clear();
      return Status(Error::NonFinite, j - 1);
    }
    buf.piece_start[index(2 * (j - 1))] = b.start;
    if (j < n) buf.piece_start[index(2 * j - 1)] = b.end;
  }
  count_ = n;
  profile_ = profile;
  return Status();
}

template <class Scalar>
int BasicTrajectory<Scalar>::find_piece(Scalar t) const noexcept {
  const int pieces = piece_count();
  const Scalar* begin = buffers_.piece_start;
  const Scalar* found = std::upper_bound(begin, begin + pieces, t);
  return std::clamp(static_cast<int>(found - begin) - 1, 0, pieces - 1);
}

template <class Scalar>
Sample<Scalar> BasicTrajectory<Scalar>::hold(std::size_t i) const noexcept {
  const Waypoint<Scalar>& w = buffers_.waypoints[i];
  return detail::rest_sample(w.x, w.q, Region::Hold, static_cast<std::int32_t>(i));
}

template <class Scalar>
Sample<Scalar> BasicTrajectory<Scalar>::sample(Scalar t) const noexcept {
  if (count_ < 2) return detail::rest_sample(Vector3::Zero().eval(), Quaternion::Identity(), Region::Hold, -1);
  if (!(t >= start_time())) return hold(0);
  if (t > end_time()) return hold(last());
  return evaluate_piece<Eval::Jerk>(t, find_piece(t));
}

template <class Scalar>
Sample<Scalar> BasicTrajectory<Scalar>::sample(Scalar t, TrajectoryCursor& cursor) const noexcept {
  return evaluate<Eval::Jerk>(t, cursor);
}

template <class Scalar>
template <Eval kLevel>
Sample<Scalar> BasicTrajectory<Scalar>::evaluate(Scalar t, TrajectoryCursor& cursor) const noexcept {
  if (count_ < 2) return detail::rest_sample(Vector3::Zero().eval(), Quaternion::Identity(), Region::Hold, -1);
  const int pieces = piece_count();
  if (!(t >= start_time())) {
    cursor.piece = 0;
    return hold(0);
  }
  if (t > end_time()) {
    cursor.piece = pieces - 1;
    return hold(last());
  }
  int p = cursor.piece;
  if (p < 0 || p >= pieces || t < buffers_.piece_start[index(p)]) {
    p = find_piece(t);
  } else {
    for (int steps = 0; p + 1 < pieces && t >= buffers_.piece_start[index(p + 1)]; ++steps) {
      if (steps == 2) {
        p = find_piece(t);
        break;
      }
      ++p;
    }
  }
  cursor.piece = p;
  return evaluate_piece<kLevel>(t, p);
}

template <class Scalar>
template <Eval kLevel>
Sample<Scalar> BasicTrajectory<Scalar>::evaluate_piece(Scalar t, int piece) const noexcept {
  Sample<Scalar> s = detail::rest_sample(Vector3::Zero().eval(), Quaternion::Identity(), Region::Blend, 0);
  if (piece % 2 == 0) {
    s.index = piece / 2;
    evaluate_blend<kLevel>(t, piece / 2 + 1, s);
  } else {
    s.region = Region::Linear;
    s.index = (piece - 1) / 2;
    evaluate_linear<kLevel>(t, (piece + 1) / 2, s);
  }
  return s;
}

template <class Scalar>
template <Eval kLevel>
void BasicTrajectory<Scalar>::evaluate_linear(Scalar t, int segment, Sample<Scalar>& s) const noexcept {
  const std::size_t k = index(segment);
  const Buffers& b = buffers_;
  detail::evaluate_linear<kLevel>(t, b.knot_time[k], b.knot_q[k], b.knot_x[k], b.segments[k], s);
}

template <class Scalar>
template <Eval kLevel>
void BasicTrajectory<Scalar>::evaluate_blend(Scalar t, int knot, Sample<Scalar>& s) const noexcept {
  detail::evaluate_blend<kLevel>(t, profile_, buffers_.knot_q[index(knot)], buffers_.blends[index(knot - 1)],
                                 buffers_.segments[index(knot - 1)], buffers_.segments[index(knot)], s);
}

template class BasicTrajectory<double>;
template class BasicTrajectory<float>;
template Sample<double> BasicTrajectory<double>::evaluate<Eval::Pose>(double, TrajectoryCursor&) const noexcept;
template Sample<double> BasicTrajectory<double>::evaluate<Eval::Velocity>(double, TrajectoryCursor&) const noexcept;
template Sample<double> BasicTrajectory<double>::evaluate<Eval::Acceleration>(double, TrajectoryCursor&) const noexcept;
template Sample<double> BasicTrajectory<double>::evaluate<Eval::Jerk>(double, TrajectoryCursor&) const noexcept;
template Sample<float> BasicTrajectory<float>::evaluate<Eval::Pose>(float, TrajectoryCursor&) const noexcept;
template Sample<float> BasicTrajectory<float>::evaluate<Eval::Velocity>(float, TrajectoryCursor&) const noexcept;
template Sample<float> BasicTrajectory<float>::evaluate<Eval::Acceleration>(float, TrajectoryCursor&) const noexcept;
template Sample<float> BasicTrajectory<float>::evaluate<Eval::Jerk>(float, TrajectoryCursor&) const noexcept;

}  // namespace spb
