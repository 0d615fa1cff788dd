// Arrival schedules and starvation records of streamed runs (see stream_feed.hpp).

#include "spb/stream_feed.hpp"

#include <algorithm>
#include <cstdio>

#include "spb/strict_number.hpp"

namespace spb::app {

bool parse_arrivals(const std::string& spec, std::size_t count, std::vector<double>& times, std::string& bad) {
  times.assign(count, 0.0);
  bad = spec;
  if (spec == "ahead") return true;
  if (spec.empty()) return false;
  std::vector<double> from(count, -1.0);
  std::size_t begin = 0;
  while (begin <= spec.size()) {
    const std::size_t comma = std::min(spec.find(',', begin), spec.size());
    bad = spec.substr(begin, comma - begin);
    const std::size_t at = bad.find('@');
    std::int64_t k = 0;
    double t = 0.0;
    if (at == std::string::npos || !parse_integer(bad.substr(0, at), 2, static_cast<std::int64_t>(count), k) ||
        !parse_decimal_in(bad.substr(at + 1), 0.0, 1e9, t)) {
      return false;
    }
    double& slot = from[static_cast<std::size_t>(k - 1)];
    if (slot >= 0.0) return false;  // named twice
    slot = t;
    begin = comma + 1;
  }
  double earliest = 0.0;
  for (std::size_t i = 0; i < count; ++i) {
    earliest = std::max(earliest, from[i]);
    times[i] = earliest;
  }
  bad.clear();
  return true;
}

void StreamWatch::observe(const AppStream& stream, const Sample<double>& reference, double t, double dt) noexcept {
  const StreamState s = stream.state();
  const bool moving = reference.v.squaredNorm() > 0.0 || reference.omega.squaredNorm() > 0.0;
  if (s == StreamState::Starving && last != StreamState::Starving && moving) {
    ++starved;
    if (first_starved_at < 0.0) {
      first_starved_at = t;
      first_starved_waypoint = reference.index;
    }
  }
  if (s == StreamState::Resting) resting += dt;
  last = s;
}

std::string StreamWatch::describe() const {
  if (starved == 0) return "never starved";
  char text[160];
  std::snprintf(text, sizeof text, "starved %ld time%s, first at t = %.3f s on waypoint %d; %.3f s at rest", starved,
                starved == 1 ? "" : "s", first_starved_at, first_starved_waypoint + 1, resting);
  return text;
}

}  // namespace spb::app
