// spb waypoint stream rows: the per-cycle sample of a WaypointStream<16> marching at 1 kHz
// through an endless streamed path (the intake of its waypoints amortised in), next to the
// offline Trajectory<64> marching at 1 kHz through the same waypoints (its peer: the issue's
// "per-cycle sample cost unchanged"), and the cost of appending one waypoint and of replacing
// the plan.
#include <array>
#include <memory>
#include <utility>
#include <string>
#include <vector>

#include "harness.hpp"
#include "scenario.hpp"
#include "spb/trajectory.hpp"
#include "spb/waypoint_stream.hpp"

namespace spb::bench {
namespace {

constexpr double kStep = 0.001;  // 1 kHz

// Waypoint k of the endless path: random_path(64) repeated, 1 s apart, 0.3 s blends.
Waypoint<double> endless(const std::vector<Waypoint<double>>& pattern, long k) {
  Waypoint<double> w = pattern[static_cast<std::size_t>(k % static_cast<long>(pattern.size()))];
  w.t = static_cast<double>(k);
  return w;
}

std::unique_ptr<Runner> make_offline_march() {
  struct State {
    Trajectory<kCapacity, double> path;
    TrajectoryCursor cursor;
    double t = 0.0;
  };
  auto s = std::make_shared<State>();
  (void)s->path.generate(waypoints_of<double>(random_path(kCapacity)));
  auto eval = [s] {
    s->t += kStep;
    if (s->t > s->path.end_time()) s->t = s->path.start_time();
    return s->path.template evaluate<Eval::Acceleration>(s->t, s->cursor);
  };
  auto verify = [s](const Sample<double>& r) {
    if (s->path.size() != kCapacity) return std::string("generation failed");
    return (r.x - s->path.sample(s->t).x).norm() < 1e-12 ? std::string() : std::string("differs from sample()");
  };
  return make_runner(eval, verify);
}

struct Feed {
  WaypointStream<16, double> stream;
  std::vector<Waypoint<double>> pattern;
  long next = 0;  // next waypoint to append
  double t = 0.0;
};

std::unique_ptr<Runner> make_stream_march() {
  auto s = std::make_shared<Feed>();
  s->pattern = waypoints_of<double>(random_path(kCapacity));
  auto eval = [s] {
    // The producer's part, on this thread: keep 8 waypoints (8 s) ahead.
    if (static_cast<double>(s->next) < s->t + 8.0 && s->stream.append(endless(s->pattern, s->next)).ok()) ++s->next;
    s->t += kStep;
    return s->stream.template evaluate<Eval::Acceleration>(s->t);
  };
  auto verify = [s](const Sample<double>& r) {
    if (s->stream.refused() != 0 || s->stream.state() != spb::StreamState::Moving) return std::string("stream not moving");
    return r.x.allFinite() && r.region != Region::Hold ? std::string() : std::string("bad sample");
  };
  return make_runner(eval, verify);
}

std::unique_ptr<Runner> make_stream_append() {
  auto s = std::make_shared<Feed>();
  s->pattern = waypoints_of<double>(random_path(kCapacity));
  for (; s->next < 8; ++s->next) (void)s->stream.append(endless(s->pattern, s->next));
  auto eval = [s] {
    // One waypoint in, and one sample a second on, which retires one waypoint's pieces.
    const bool ok = s->stream.append(endless(s->pattern, s->next)).ok();
    ++s->next;
    s->t += 1.0;
    return std::pair<bool, Sample<double>>(ok, s->stream.template evaluate<Eval::Acceleration>(s->t));
  };
  auto verify = [s](const std::pair<bool, Sample<double>>& r) {
    return r.first && s->stream.refused() == 0 && r.second.x.allFinite() ? std::string()
                                                                          : std::string("append refused");
  };
  return make_runner(eval, verify);
}

std::unique_ptr<Runner> make_stream_replace() {
  auto s = std::make_shared<Feed>();
  s->pattern = waypoints_of<double>(random_path(kCapacity));
  for (; s->next < 8; ++s->next) (void)s->stream.append(endless(s->pattern, s->next));
  auto eval = [s] {
    // A plan of 4 waypoints 0.5 s apart from 0.6 s on replaces the running one, joined by a
    // 0.2 s blend; then one sample 1 s on.
    std::array<Waypoint<double>, 4> plan{};
    for (std::size_t i = 0; i < plan.size(); ++i) {
      plan[i] = endless(s->pattern, s->next + static_cast<long>(i));
      plan[i].t = s->t + 0.6 + 0.5 * static_cast<double>(i);
      plan[i].tb = 0.2;
    }
    s->next += 1;
    const bool ok = s->stream.replace(plan, 0.2, false).ok();
    s->t += 1.0;
    return std::pair<bool, Sample<double>>(ok, s->stream.template evaluate<Eval::Acceleration>(s->t));
  };
  auto verify = [](const std::pair<bool, Sample<double>>& r) {
    return r.first && r.second.x.allFinite() ? std::string() : std::string("replace refused");
  };
  return make_runner(eval, verify);
}

}  // namespace

void add_spb_stream_cases(std::vector<Case>& cases) {
  const auto row = [&](std::string id, std::string label, std::string peer, auto make) {
    cases.push_back({std::move(id), Section::Evaluation, std::move(label), std::move(peer), true, kPeriod, "", 0,
                     make});
  };
  row("spb.march.pva.d", "spb Trajectory<64> pose+vel+acc, marching at 1 kHz through the whole path, double", "",
      make_offline_march);
  row("spb.stream.pva.d",
      "spb WaypointStream<16> pose+vel+acc, marching at 1 kHz through an endless streamed path (intake included), "
      "double",
      "spb.march.pva.d", make_stream_march);
  row("spb.stream.append.d", "spb WaypointStream<16> append one waypoint + one sample 1 s on, double",
      "spb.stream.pva.d", make_stream_append);
  row("spb.stream.replace.d", "spb WaypointStream<16> replace the plan by 4 waypoints + one sample 1 s on, double",
      "spb.stream.append.d", make_stream_replace);
}

}  // namespace spb::bench
