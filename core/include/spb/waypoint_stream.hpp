#pragma once
// A spherical blend trajectory fed while it runs: waypoints are appended (from another thread
// through a lock-free queue, or on the sampling thread) while the reference is sampled, and the
// pieces the clock has passed are retired, so a path of any length runs through a ring of
// Capacity knots. The pieces are trajectory.hpp's (blend_piece.hpp: the same arithmetic), laid
// out on the same knots as the offline Trajectory: the stream's first waypoint is a start from
// rest (blend [t0, t0 + tb0], virtual knot at t0 + tb0/2), a waypoint pushed with `last` ends at
// rest as the offline last one does (blend [tn - tbn, tn], virtual knot at tn - tbn/2), every
// other waypoint k is a knot at t_k with the blend [t_k - tb_k/2, t_k + tb_k/2]. So a stream fed
// ahead of its clock samples to round-off what Trajectory::sample gives for the same waypoints.
//
// What appending may change. The blend around waypoint k needs its successor (its outgoing
// segment); until k + 1 arrives the stream holds a provisional end for k: the blend with a
// segment at rest, which decelerates on the line (and the great circle) from k - 1 to k, with
// constant |a| = |v_in| / tb_k for the parabolic profile (1.5 |v_in| / tb_k peak, jerk bounded,
// for C2), and comes to rest exactly on waypoint k at t_k + tb_k/2, never past it. An append
// replaces that provisional end only while the clock has not entered the blend; the past and
// the piece being sampled never change.
//
// Running dry. If the clock enters the blend of the newest waypoint before its successor has
// arrived, the provisional end is committed: the reference stops on waypoint k. Waypoints that
// arrive meanwhile wait; once at rest the stream resumes from rest at k (a start blend of tb_k)
// and shifts the times of all later waypoints by the delay, so every later segment keeps the
// duration and speed the producer gave it (time_shift() tells by how much). A waypoint after
// one pushed with `last` starts a new path from rest the same way.
//
// Replacing the plan (replace()). The reference leaves its current segment through a blend
// around a join knot on that segment's extension, then follows the new waypoints. The segment
// being sampled is re-aimed at the join knot: the same axis, rates and line, to round-off.
//
// Validation (each against the previous accepted waypoint, in the producer's times, the same
// rules as Trajectory::generate): NonFinite, NotUnitQuaternion, NonPositiveBlend,
// NonIncreasingTime (a time not after the previous one's: in the past of the stream), BlendOverlap
// (the blend cannot fit between its neighbour's and its own time). A refused waypoint is
// dropped and the stream runs on unchanged; the index of the Status is the waypoint's sequence
// number among those offered (0 for the first ever), Sample::index counts accepted ones.
//
// Threads: one producer calls push(); the sampling thread calls everything else. Time t passed
// to sample() must not decrease (an earlier t is taken as the last one). No heap, no
// exceptions; push() O(1), sample() O(1) (it takes in at most the free room of the ring), all
// real-time safe. Conventions as trajectory.hpp: Hamilton quaternions, world frame, SI units.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <type_traits>

#include "spb/blend_piece.hpp"
#include "spb/result.hpp"
#include "spb/spsc_ring.hpp"
#include "spb/trajectory.hpp"

namespace spb {

/// What the sampled reference of a stream is doing.
enum class StreamState : std::uint8_t {
  Empty,     ///< no waypoint yet: the identity at rest, Region::Hold, index -1
  Moving,    ///< on the planned path (blends and linear regions, or at rest before the start)
  Starving,  ///< the newest waypoint's successor came too late: decelerating onto it
  Resting,   ///< at rest on the last waypoint received; resumes when the next one arrives
  Finished,  ///< at rest on a waypoint pushed with `last`; a later waypoint starts anew
};

/// Short, stable name of a stream state (never null).
constexpr const char* to_string(StreamState s) noexcept {
  switch (s) {
    case StreamState::Empty: return "empty";
    case StreamState::Moving: return "moving";
    case StreamState::Starving: return "starving";
    case StreamState::Resting: return "resting";
    case StreamState::Finished: return "finished";
  }
  return "unknown";
}

/// One queued waypoint as plain data (the lock-free queue copies trivially copyable items).
template <class Scalar>
struct StreamItem {
  Scalar t;
  Scalar tb;
  Scalar x[3];
  Scalar q[4];  ///< w, x, y, z
  bool last;
};

/// A trajectory through waypoints that arrive while it is sampled (see the file comment).
/// Capacity: knots held at once (>= 8; a waypoint takes one, a start or an end from rest two);
/// QueueCapacity: waypoints the producer may be ahead of the stream (a power of two). Static
/// size about 0.4 KiB per knot in double; no heap.
template <int Capacity, class Scalar = double, std::size_t QueueCapacity = 16>
class WaypointStream {
  static_assert(Capacity >= 8, "a stream needs room for at least eight knots");
  static_assert(std::is_floating_point_v<Scalar>, "Scalar must be float or double");

 public:
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  using Quaternion = Eigen::Quaternion<Scalar>;
  using Item = StreamItem<Scalar>;

  /// Largest accepted | |q| - 1 |, as Trajectory's (1e-6 double, 1e-5 float).
  static constexpr Scalar kUnitNormTolerance = Trajectory<2, Scalar>::kUnitNormTolerance;

  /// An empty stream whose blends have `profile`.
  explicit WaypointStream(BlendProfile profile = BlendProfile::Parabolic) noexcept : profile_(profile) {}

  /// Empties the stream (and its queue) and sets the profile. Not concurrent with push().
  void reset(BlendProfile profile = BlendProfile::Parabolic) noexcept;

  /// Producer thread: queues a waypoint (t, tb in s; x in m; q unit; `last`: the path ends at
  /// rest on it). WouldBlock when the queue is full (nothing queued; try again). The waypoint is
  /// validated when the stream takes it in (refused(), last_refusal()). Lock-free, O(1),
  /// real-time safe.
  Status push(const Waypoint<Scalar>& w, bool last = false) noexcept;

  /// Sampling thread: validates and takes in a waypoint now (no queue). Errors: those of the
  /// file comment, with the stream unchanged; WouldBlock when the ring has no room or a waypoint
  /// already waits for the stream to come to rest (try again after the next sample()). Ok also
  /// when the waypoint waits for a stop in progress (taken in at rest). Do not mix with push()
  /// while the queue holds items. O(1), real-time safe.
  Status append(const Waypoint<Scalar>& w, bool last = false) noexcept;

  /// Sampling thread: replaces the plan by `plan` (times on the stream's clock, the clock of
  /// sample(); later pushes continue it on that clock: time_shift() becomes 0), joining it from
  /// the reference's current state: from the last sampled instant in a linear region, from the
  /// end of the blend being sampled otherwise (at rest: from rest). The join is a blend of
  /// `join_blend` s around a knot on the current segment's extension, so pose and twist (and,
  /// C2, acceleration) stay continuous, as at any blend. `last`: the plan ends at rest on its
  /// last waypoint. Waypoints queued or waiting are dropped. Errors, with the stream unchanged
  /// (index: the plan's waypoint): TooFewWaypoints (empty plan, or nothing sampled yet),
  /// CapacityExceeded (the plan does not fit in the ring beside the knots in use),
  /// NonPositiveBlend (join_blend, index -1), NonIncreasingTime (plan[0].t not after the join
  /// knot: in the past), the checks of the file comment. O(plan size), real-time safe.
  Status replace(std::span<const Waypoint<Scalar>> plan, Scalar join_blend, bool last = true) noexcept;

  /// Sampling thread: takes in queued waypoints, advances to t (s, non-decreasing), retires the
  /// pieces before it and evaluates the reference at t: every field (Eval::Jerk), derivatives
  /// with respect to t. O(1), real-time safe.
  Sample<Scalar> sample(Scalar t) noexcept { return evaluate<Eval::Jerk>(t); }
  /// sample() restricted to a level of derivatives (fields beyond it zero). Real-time safe.
  template <Eval kLevel>
  Sample<Scalar> evaluate(Scalar t) noexcept;

  /// Sampling thread: takes in queued waypoints now, as sample() does first, without advancing
  /// the clock (a first waypoint starts at its own time). O(1), real-time safe.
  void take_in() noexcept { take_in(t_last_); }

  /// The reference at t (s; an earlier t than the last sample() is taken as it) from what the
  /// stream holds now, without taking in, committing or retiring anything: the known pieces,
  /// and beyond them the provisional end at rest on the newest waypoint (sample() gives the
  /// same at t if nothing arrives meanwhile). For looking ahead; fields beyond kLevel zero.
  /// O(pieces between the last sample and t), at most O(Capacity); real-time safe.
  template <Eval kLevel>
  [[nodiscard]] Sample<Scalar> peek(Scalar t) const noexcept;

  /// Trajectory time (s) of the last sample(), or of the first waypoint before one (0 empty).
  [[nodiscard]] Scalar start_time() const noexcept;
  /// Time (s) at which the path received so far ends at rest on a waypoint pushed with `last`;
  /// +infinity while more may come (the newest waypoint was not `last`, none yet, or one waits).
  [[nodiscard]] Scalar end_time() const noexcept;

  /// State of the reference at the last sample().
  [[nodiscard]] StreamState state() const noexcept;
  /// Blend profile.
  [[nodiscard]] BlendProfile profile() const noexcept { return profile_; }
  /// Time (s) at which the reference comes to rest if no further waypoint arrives (the end of
  /// the newest waypoint's provisional or final blend); 0 when empty.
  [[nodiscard]] Scalar stop_time() const noexcept;
  /// Added to the producer's waypoint times by the stops so far (s, >= 0 after a start on time).
  [[nodiscard]] Scalar time_shift() const noexcept { return shift_; }
  /// Waypoints offered (pushed and taken in, or appended), accepted and refused so far.
  [[nodiscard]] std::uint64_t offered() const noexcept { return offered_; }
  [[nodiscard]] std::uint64_t refused() const noexcept { return refused_; }
  /// The most recent refusal (ok when none).
  [[nodiscard]] Status last_refusal() const noexcept { return last_refusal_; }
  /// Knots in the ring now (retired ones excluded), at most Capacity.
  [[nodiscard]] int knots_in_use() const noexcept {
    return static_cast<int>(head_ - tail_) + (open_ ? 1 : 0);
  }
  /// Producer-side queue (for its counters: pushed(), dropped(), size()).
  [[nodiscard]] const SpscRing<Item, QueueCapacity>& queue() const noexcept { return queue_; }

 private:
  using Segment = detail::BlendSegment<Scalar>;
  using Blend = detail::BlendWindow<Scalar>;
  static constexpr std::uint64_t kCapacity = static_cast<std::uint64_t>(Capacity);

  struct Knot {
    Quaternion q = Quaternion::Identity();
    Vector3 x = Vector3::Zero();
    Segment segment{};  // to the next knot
    Blend blend{};      // around this knot (blend knots only)
    Scalar t{};
    std::int32_t index = -1;  // user waypoint whose pose this is
    bool has_blend = false;
  };
  // The last accepted waypoint, normalised and sign-aligned, in the producer's time.
  struct Accepted {
    Waypoint<Scalar> w{};
    std::int32_t index = -1;
    bool last = false;
  };
  enum class Phase : std::uint8_t { Empty, Rest, Blend, Linear };

  [[nodiscard]] Knot& knot(std::uint64_t seq) noexcept { return ring_[static_cast<std::size_t>(seq % kCapacity)]; }
  [[nodiscard]] const Knot& knot(std::uint64_t seq) const noexcept {
    return ring_[static_cast<std::size_t>(seq % kCapacity)];
  }
  [[nodiscard]] Status validate(const Waypoint<Scalar>& w, bool last, std::int32_t index) const noexcept;
  Status offer(const Waypoint<Scalar>& w, bool last) noexcept;
  // Takes the pending waypoint into the ring if it can now: false when it must wait.
  bool commit_pending(Scalar now) noexcept;
  bool append_to_open(const Accepted& a) noexcept;
  bool open_from_rest(std::uint64_t rest, Scalar start, Scalar tb, std::int32_t index) noexcept;
  [[gnu::always_inline]] inline void take_in(Scalar t) noexcept;
  // Moves (phase, cur) forward to the piece that holds t; touches nothing else.
  [[gnu::always_inline]] inline void locate(Scalar t, Phase& phase, std::uint64_t& cur) const noexcept;
  void advance(Scalar t) noexcept;
  template <Eval kLevel>
  [[gnu::always_inline]] inline Sample<Scalar> evaluate_at(Scalar t, Phase phase, std::uint64_t cur) const noexcept;

  BlendProfile profile_;
  std::array<Knot, static_cast<std::size_t>(Capacity)> ring_{};
  SpscRing<Item, QueueCapacity> queue_{};
  std::uint64_t head_ = 0;  // one past the newest knot (the open knot's provisional end excluded)
  std::uint64_t tail_ = 0;  // oldest knot still needed
  std::uint64_t open_knot_ = 0;  // the newest blend knot, whose successor is not known (when open_)
  bool open_ = false;
  std::uint64_t cur_ = 0;   // Rest: the rest knot; Blend: the blend knot; Linear: the segment's first knot
  Phase phase_ = Phase::Empty;
  Scalar t_last_ = -std::numeric_limits<Scalar>::infinity();
  Scalar shift_ = Scalar(0);
  Accepted anchor_{};   // the last waypoint in the ring
  Accepted checked_{};  // the last waypoint validated (anchor_ or pending_)
  Accepted pending_{};
  bool has_pending_ = false;
  bool started_ = false;  // a first waypoint has been accepted
  std::uint64_t offered_ = 0;
  std::uint64_t refused_ = 0;
  Status last_refusal_{};
};

template <int Capacity, class Scalar, std::size_t QueueCapacity>
void WaypointStream<Capacity, Scalar, QueueCapacity>::reset(BlendProfile profile) noexcept {
  Item item{};
  while (queue_.try_pop(item)) {
  }
  profile_ = profile;
  head_ = tail_ = open_knot_ = cur_ = 0;
  open_ = has_pending_ = started_ = false;
  phase_ = Phase::Empty;
  t_last_ = -std::numeric_limits<Scalar>::infinity();
  shift_ = Scalar(0);
  anchor_ = checked_ = pending_ = Accepted{};
  offered_ = refused_ = 0;
  last_refusal_ = Status();
}

template <int Capacity, class Scalar, std::size_t QueueCapacity>
Status WaypointStream<Capacity, Scalar, QueueCapacity>::push(const Waypoint<Scalar>& w, bool last) noexcept {
  Item item{w.t, w.tb, {w.x.x(), w.x.y(), w.x.z()}, {w.q.w(), w.q.x(), w.q.y(), w.q.z()}, last};
  return queue_.try_push(item) ? Status() : Status(Error::WouldBlock);
}

template <int Capacity, class Scalar, std::size_t QueueCapacity>
Status WaypointStream<Capacity, Scalar, QueueCapacity>::validate(const Waypoint<Scalar>& w, bool last,
                                                                  std::int32_t index) const noexcept {
  if (!detail::all_finite(w)) return Status(Error::NonFinite, index);
  if (!(std::abs(w.q.norm() - Scalar(1)) <= kUnitNormTolerance)) return Status(Error::NotUnitQuaternion, index);
  if (!(w.tb > Scalar(0))) return Status(Error::NonPositiveBlend, index);
  if (!started_) return Status();
  const Waypoint<Scalar>& p = checked_.w;
  if (!(w.t > p.t)) return Status(Error::NonIncreasingTime, index);
  // The previous blend ends at t + tb after a start from rest (the first waypoint, or one after
  // an end), at t + tb/2 otherwise; this one begins at t - tb when it ends the path.
  const bool from_rest = checked_.index == 0 || checked_.last;
  const Scalar previous_end = p.t + (from_rest ? p.tb : Scalar(0.5) * p.tb);
  const Scalar begin = w.t - (last ? w.tb : Scalar(0.5) * w.tb);
  if (!(previous_end <= begin)) return Status(Error::BlendOverlap, index);
  // Within the range the stream's times are computed (shift, knot times, segment durations).
  if (!detail::all_finite<Scalar>(w.t + shift_, previous_end - begin)) return Status(Error::NonFinite, index);
  return Status();
}

template <int Capacity, class Scalar, std::size_t QueueCapacity>
Status WaypointStream<Capacity, Scalar, QueueCapacity>::offer(const Waypoint<Scalar>& w, bool last) noexcept {
  const auto clamp_index = [](std::uint64_t n) {
    return static_cast<std::int32_t>(std::min<std::uint64_t>(n, std::numeric_limits<std::int32_t>::max()));
  };
  const std::int32_t index = clamp_index(offered_);
  ++offered_;
  const Status s = validate(w, last, index);
  if (!s.ok()) {
    ++refused_;
    last_refusal_ = s;
    return s;
  }
  Accepted a{w, clamp_index(offered_ - refused_ - 1), last};
  a.w.q.coeffs() /= a.w.q.norm();
  if (started_ && a.w.q.coeffs().dot(checked_.w.q.coeffs()) < Scalar(0)) a.w.q.coeffs() = -a.w.q.coeffs();
  checked_ = a;
  started_ = true;
  pending_ = a;
  has_pending_ = true;
  return Status();
}

template <int Capacity, class Scalar, std::size_t QueueCapacity>
Status WaypointStream<Capacity, Scalar, QueueCapacity>::append(const Waypoint<Scalar>& w, bool last) noexcept {
  if (has_pending_) return Status(Error::WouldBlock);
  // Room: one knot after the open one, three for a start or resume from rest (the virtual
  // knot, the waypoint's and its provisional end).
  const bool after_open = open_ && !(phase_ == Phase::Blend && cur_ == open_knot_);
  if (knots_in_use() + (after_open ? 1 : 3) > Capacity) return Status(Error::WouldBlock);
  const Status s = offer(w, last);
  if (!s.ok()) return s;
  commit_pending(t_last_);
  return Status();
}

// A blend knot `rest + 1` with the pose of the rest knot `rest`: the start blend [start,
// start + tb] from rest (its incoming segment at rest), virtual knot at start + tb/2, open: its
// provisional end is a rest knot at start + tb.
template <int Capacity, class Scalar, std::size_t QueueCapacity>
bool WaypointStream<Capacity, Scalar, QueueCapacity>::open_from_rest(std::uint64_t rest, Scalar start, Scalar tb,
                                                                     std::int32_t index) noexcept {
  Knot& r = knot(rest);
  Knot& k = knot(rest + 1);
  Knot& end = knot(rest + 2);
  k.q = end.q = r.q;
  k.x = end.x = r.x;
  k.t = start + Scalar(0.5) * tb;
  end.t = start + tb;
  k.index = end.index = index;
  k.has_blend = true;
  end.has_blend = false;
  if (!detail::make_segment(r.q, r.q, r.x, r.x, k.t - r.t, r.segment) ||
      !detail::make_segment(k.q, k.q, k.x, k.x, end.t - k.t, k.segment) ||
      !detail::make_blend(k.x, r.segment, k.segment, k.t - r.t, end.t - k.t, tb, start, end.t, k.blend)) {
    return false;
  }
  head_ = rest + 2;
  open_knot_ = rest + 1;
  open_ = true;
  return true;
}

// The waypoint a (producer time) as the successor of the open knot: the open knot's blend is
// completed, a's knot (and, when it ends the path, its virtual knot and rest knot) follow.
template <int Capacity, class Scalar, std::size_t QueueCapacity>
bool WaypointStream<Capacity, Scalar, QueueCapacity>::append_to_open(const Accepted& a) noexcept {
  const std::uint64_t o = open_knot_;
  const Knot& open = knot(o);
  const Knot& before = knot(o - 1);
  const Scalar t = a.w.t + shift_;
  const Scalar half = Scalar(0.5);
  // Everything is computed aside first: on a non-finite value the ring is left as it was.
  const Scalar next_t = a.last ? t - half * a.w.tb : t;  // a's knot (ending: its virtual copy)
  const Scalar end_t = a.last ? t : next_t + half * a.w.tb;  // its end (final, or provisional) at rest
  const Scalar t_in = open.t - before.t;
  const Scalar t_out = next_t - open.t;
  Segment out;
  Blend blend;
  Segment next_segment;
  Blend next_blend;
  if (!detail::make_segment(open.q, a.w.q, open.x, a.w.x, t_out, out) ||
      !detail::make_blend(open.x, before.segment, out, t_in, t_out, open.blend.tb, open.blend.start, open.blend.end,
                          blend) ||
      !detail::make_segment(a.w.q, a.w.q, a.w.x, a.w.x, end_t - next_t, next_segment) ||
      !detail::make_blend(a.w.x, out, next_segment, t_out, end_t - next_t, a.w.tb,
                          a.last ? t - a.w.tb : t - half * a.w.tb, end_t, next_blend)) {
    return false;
  }
  Knot& o_knot = knot(o);
  o_knot.segment = out;
  o_knot.blend = blend;
  Knot& next = knot(o + 1);
  next.q = a.w.q;
  next.x = a.w.x;
  next.t = next_t;
  next.index = a.index;
  next.has_blend = true;
  next.segment = next_segment;
  next.blend = next_blend;
  Knot& end = knot(o + 2);
  end.q = a.w.q;
  end.x = a.w.x;
  end.t = end_t;
  end.index = a.index;
  end.has_blend = false;
  if (a.last) {
    head_ = o + 3;
    open_ = false;
  } else {
    head_ = o + 2;
    open_knot_ = o + 1;
  }
  anchor_ = a;
  return true;
}

template <int Capacity, class Scalar, std::size_t QueueCapacity>
Status WaypointStream<Capacity, Scalar, QueueCapacity>::replace(std::span<const Waypoint<Scalar>> plan,
                                                                Scalar join_blend, bool last) noexcept {
  if (plan.empty() || phase_ == Phase::Empty) return Status(Error::TooFewWaypoints);
  if (!(join_blend > Scalar(0)) || !detail::all_finite<Scalar>(join_blend)) return Status(Error::NonPositiveBlend);
  const Scalar half = Scalar(0.5);
  // Where the join blend starts and the knot m whose outgoing segment it extends.
  std::uint64_t m = cur_;
  Scalar start = t_last_;
  if (phase_ == Phase::Blend) start = knot(cur_).blend.end;
  if (phase_ == Phase::Rest) start = std::max(t_last_, knot(cur_).t);
  const Scalar t_join = start + half * join_blend;
  // Room: the knots kept (up to m), the join knot, the plan's, its end.
  const std::uint64_t kept = m + 1 - tail_;
  if (kept + 1 + plan.size() + 1 + (phase_ == Phase::Rest ? 1 : 0) > kCapacity) {
    return Status(Error::CapacityExceeded, static_cast<std::int32_t>(plan.size()));
  }
  // Every waypoint checked first, against the join knot and then its predecessor.
  for (std::size_t i = 0; i < plan.size(); ++i) {
    const Waypoint<Scalar>& w = plan[i];
    const auto index = static_cast<std::int32_t>(i);
    const bool ends = last && i + 1 == plan.size();
    if (!detail::all_finite(w)) return Status(Error::NonFinite, index);
    if (!(std::abs(w.q.norm() - Scalar(1)) <= kUnitNormTolerance)) return Status(Error::NotUnitQuaternion, index);
    if (!(w.tb > Scalar(0))) return Status(Error::NonPositiveBlend, index);
    const Scalar previous_t = i == 0 ? t_join : plan[i - 1].t;
    const Scalar previous_end = i == 0 ? start + join_blend : plan[i - 1].t + half * plan[i - 1].tb;
    if (!(w.t > previous_t)) return Status(Error::NonIncreasingTime, index);
    if (!(previous_end <= w.t - (ends ? w.tb : half * w.tb))) return Status(Error::BlendOverlap, index);
  }
  // Drop what was to come: queued and waiting waypoints, the knots after m.
  Item item{};
  while (queue_.try_pop(item)) {
  }
  has_pending_ = false;
  const std::int32_t join_index = knot(cur_).index;
  if (phase_ == Phase::Rest) {
    if (!open_from_rest(cur_, start, join_blend, join_index)) return Status(Error::NonFinite, -1);
  } else {
    // The join knot on the extension of segment m at t_join; segment m re-aimed at it (the
    // same axis and rates, to round-off), and blend m with it when it is being sampled.
    Knot& from = knot(m);
    const Scalar tau = t_join - from.t;
    const SinCos<Scalar> phi = sin_cos(tau * from.segment.theta_rate);
    Quaternion q;
    q.coeffs() = phi.cos * from.q.coeffs() + phi.sin * from.segment.turn_start;
    q.coeffs() /= q.norm();
    const Vector3 x = from.x + tau * from.segment.velocity;
    Segment segment;
    Blend blend = from.blend;
    if (!detail::make_segment(from.q, q, from.x, x, tau, segment)) return Status(Error::NonFinite, -1);
    if (phase_ == Phase::Blend &&
        !detail::make_blend(from.x, knot(m - 1).segment, segment, from.t - knot(m - 1).t, tau, from.blend.tb,
                            from.blend.start, from.blend.end, blend)) {
      return Status(Error::NonFinite, -1);
    }
    from.segment = segment;
    from.blend = blend;
    Knot& join = knot(m + 1);
    join.q = q;
    join.x = x;
    join.t = t_join;
    join.index = join_index;
    join.has_blend = true;
    join.blend.tb = join_blend;
    join.blend.start = start;
    join.blend.end = start + join_blend;
    head_ = m + 2;
    open_knot_ = m + 1;
    open_ = true;
  }
  shift_ = Scalar(0);
  for (std::size_t i = 0; i < plan.size(); ++i) {
    Accepted a{plan[i], static_cast<std::int32_t>(std::min<std::uint64_t>(offered_ - refused_,
                                                                        std::numeric_limits<std::int32_t>::max())),
               last && i + 1 == plan.size()};
    ++offered_;
    a.w.q.coeffs() /= a.w.q.norm();
    const Quaternion& previous = i == 0 ? knot(open_knot_).q : checked_.w.q;
    if (a.w.q.coeffs().dot(previous.coeffs()) < Scalar(0)) a.w.q.coeffs() = -a.w.q.coeffs();
    checked_ = a;
    if (!append_to_open(a)) return Status(Error::NonFinite, static_cast<std::int32_t>(i));
  }
  return Status();
}

template <int Capacity, class Scalar, std::size_t QueueCapacity>
bool WaypointStream<Capacity, Scalar, QueueCapacity>::commit_pending(Scalar now) noexcept {
  if (!has_pending_) return true;
  const Accepted& a = pending_;
  if (phase_ == Phase::Empty) {
    // The first waypoint: a rest knot at its time (not before the stream's clock), then the
    // start blend's virtual knot.
    if (knots_in_use() + 3 > Capacity) return false;
    const Scalar start = std::max(a.w.t, now);
    shift_ = start - a.w.t;
    Knot& r = knot(0);
    r.q = a.w.q;
    r.x = a.w.x;
    r.t = start;
    r.index = a.index;
    r.has_blend = false;
    tail_ = cur_ = 0;
    if (!open_from_rest(0, start, a.w.tb, a.index)) return false;
    anchor_ = a;
    phase_ = Phase::Rest;
    has_pending_ = false;
    return true;
  }
  if (open_ && !(phase_ == Phase::Blend && cur_ == open_knot_)) {
    if (knots_in_use() + 1 > Capacity) return false;
    if (!append_to_open(a)) {
      checked_ = anchor_;
      ++refused_;
      last_refusal_ = Status(Error::NonFinite, a.index);
      has_pending_ = false;
      return true;
    }
    has_pending_ = false;
    return true;
  }
  if (phase_ != Phase::Rest) return false;  // a stop in progress: wait for rest
  // At rest after a stop or an end: resume from rest at the anchor, not before the clock.
  if (knots_in_use() + 3 > Capacity) return false;
  const std::uint64_t rest = cur_;
  const Scalar start = std::max(knot(rest).t, now);
  const Scalar old_shift = shift_;
  // After an end the anchor begins a new path (its time at the start, as a first waypoint);
  // after a stop it is an interior waypoint (its time at the virtual knot).
  shift_ = start + (anchor_.last ? Scalar(0) : Scalar(0.5) * anchor_.w.tb) - anchor_.w.t;
  if (!open_from_rest(rest, start, anchor_.w.tb, anchor_.index) || !append_to_open(a)) {
    shift_ = old_shift;
    head_ = rest + 1;
    open_ = false;
    checked_ = anchor_;
    ++refused_;
    last_refusal_ = Status(Error::NonFinite, a.index);
    has_pending_ = false;
    return true;
  }
  has_pending_ = false;
  return true;
}

template <int Capacity, class Scalar, std::size_t QueueCapacity>
void WaypointStream<Capacity, Scalar, QueueCapacity>::locate(Scalar t, Phase& phase, std::uint64_t& cur) const noexcept {
  // Each step passes one piece; a clock that jumps far passes at most every knot in the ring.
  for (int steps = 0; steps < 2 * Capacity + 2; ++steps) {
    if (phase == Phase::Rest) {
      if (cur + 1 < head_ && knot(cur + 1).has_blend && t >= knot(cur + 1).blend.start) {
        cur += 1;
        phase = Phase::Blend;
        continue;
      }
      return;
    }
    if (phase == Phase::Blend) {
      const Knot& k = knot(cur);
      const bool to_rest = (open_ && cur == open_knot_) || !knot(cur + 1).has_blend;
      if (to_rest) {
        if (!(t > k.blend.end)) return;
        cur += 1;
        phase = Phase::Rest;
        continue;
      }
      if (!(t >= k.blend.end)) return;
      phase = Phase::Linear;
      continue;
    }
    if (phase == Phase::Linear) {
      if (!(t >= knot(cur + 1).blend.start)) return;
      cur += 1;
      phase = Phase::Blend;
      continue;
    }
    return;
  }
}

template <int Capacity, class Scalar, std::size_t QueueCapacity>
void WaypointStream<Capacity, Scalar, QueueCapacity>::advance(Scalar t) noexcept {
  locate(t, phase_, cur_);
  // Past the newest waypoint's blend: its provisional end (the rest knot after it) is committed.
  if (open_ && cur_ > open_knot_) {
    open_ = false;
    head_ = open_knot_ + 2;
  }
}

template <int Capacity, class Scalar, std::size_t QueueCapacity>
void WaypointStream<Capacity, Scalar, QueueCapacity>::take_in(Scalar t) noexcept {
  // Take in what fits: at most the ring's room per call.
  for (int taken = 0; taken < Capacity; ++taken) {
    if (!has_pending_) {
      Item item{};
      if (!queue_.try_pop(item)) break;
      Waypoint<Scalar> w;
      w.t = item.t;
      w.tb = item.tb;
      w.x = Vector3(item.x[0], item.x[1], item.x[2]);
      w.q = Quaternion(item.q[0], item.q[1], item.q[2], item.q[3]);
      if (!offer(w, item.last).ok()) continue;
    }
    // A first waypoint starts at rest not before t; a resume not before the last sample (at rest).
    if (!commit_pending(phase_ == Phase::Empty ? t : t_last_)) break;
  }
}

template <int Capacity, class Scalar, std::size_t QueueCapacity>
template <Eval kLevel>
Sample<Scalar> WaypointStream<Capacity, Scalar, QueueCapacity>::evaluate(Scalar t) noexcept {
  if (!(t >= t_last_)) t = t_last_;
  take_in(t);
  advance(t);
  if (phase_ == Phase::Blend) {
    tail_ = std::max(tail_, cur_ - 1);
  } else if (phase_ != Phase::Empty) {
    tail_ = std::max(tail_, cur_);
  }
  t_last_ = t;
  return evaluate_at<kLevel>(t, phase_, cur_);
}

template <int Capacity, class Scalar, std::size_t QueueCapacity>
template <Eval kLevel>
Sample<Scalar> WaypointStream<Capacity, Scalar, QueueCapacity>::peek(Scalar t) const noexcept {
  if (!(t >= t_last_)) t = t_last_;
  Phase phase = phase_;
  std::uint64_t cur = cur_;
  locate(t, phase, cur);
  return evaluate_at<kLevel>(t, phase, cur);
}

template <int Capacity, class Scalar, std::size_t QueueCapacity>
template <Eval kLevel>
Sample<Scalar> WaypointStream<Capacity, Scalar, QueueCapacity>::evaluate_at(Scalar t, Phase phase,
                                                                            std::uint64_t cur) const noexcept {
  Sample<Scalar> s = detail::rest_sample(Vector3::Zero().eval(), Quaternion::Identity(), Region::Hold, -1);
  if (phase == Phase::Empty) return s;
  const Knot& k = knot(cur);
  s.index = k.index;
  if (phase == Phase::Rest) {
    s.x = k.x;
    s.q = k.q;
    return s;
  }
  if (phase == Phase::Blend) {
    s.region = Region::Blend;
    detail::evaluate_blend<kLevel>(t, profile_, k.q, k.blend, knot(cur - 1).segment, k.segment, s);
  } else {
    s.region = Region::Linear;
    detail::evaluate_linear<kLevel>(t, k.t, k.q, k.x, k.segment, s);
  }
  return s;
}

template <int Capacity, class Scalar, std::size_t QueueCapacity>
Scalar WaypointStream<Capacity, Scalar, QueueCapacity>::start_time() const noexcept {
  if (phase_ == Phase::Empty) return Scalar(0);
  return t_last_ > -std::numeric_limits<Scalar>::infinity() ? t_last_ : knot(tail_).t;
}

template <int Capacity, class Scalar, std::size_t QueueCapacity>
Scalar WaypointStream<Capacity, Scalar, QueueCapacity>::end_time() const noexcept {
  if (phase_ == Phase::Empty || open_ || has_pending_ || !anchor_.last) return std::numeric_limits<Scalar>::infinity();
  return knot(head_ - 1).t;
}

template <int Capacity, class Scalar, std::size_t QueueCapacity>
StreamState WaypointStream<Capacity, Scalar, QueueCapacity>::state() const noexcept {
  switch (phase_) {
    case Phase::Empty: return StreamState::Empty;
    case Phase::Blend: return open_ && cur_ == open_knot_ ? StreamState::Starving : StreamState::Moving;
    case Phase::Linear: return StreamState::Moving;
    case Phase::Rest:
      if (open_ || cur_ + 1 < head_) return StreamState::Moving;  // before a start
      return anchor_.last ? StreamState::Finished : StreamState::Resting;
  }
  return StreamState::Empty;
}

template <int Capacity, class Scalar, std::size_t QueueCapacity>
Scalar WaypointStream<Capacity, Scalar, QueueCapacity>::stop_time() const noexcept {
  if (phase_ == Phase::Empty) return Scalar(0);
  if (open_) return knot(open_knot_).blend.end;
  return knot(head_ - 1).t;
}

}  // namespace spb
