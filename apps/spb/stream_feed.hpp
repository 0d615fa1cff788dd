#pragma once
// Streamed waypoints for spb sim and spb run: the stream and tracking-cycle types they use,
// the scripted arrival schedule of `spb sim --stream FILE --arrivals SPEC`, and the record of
// a stream's starvation events.
//
// Arrival schedule: "ahead" (every waypoint available from the start), or a comma-separated
// list "K@T,..." (K a 1-based waypoint number from 2, T simulated seconds from the start):
// waypoint K and those after it arrive at T at the earliest; a waypoint not named arrives with
// its predecessor; the first is there at the start (the run starts on it). So "5@12" feeds waypoints 1-4 ahead and 5 on at 12 s; "3@4,6@20" holds 3-5
// until 4 s and 6 on until 20 s.

#include <cstdint>
#include <string>
#include <vector>

#include "spb/lwa4d.hpp"
#include "spb/tracking_cycle.hpp"
#include "spb/waypoint_stream.hpp"

namespace spb::app {

/// Knots the stream of spb sim and spb run holds at once (a path of any length runs through it).
inline constexpr int kStreamKnots = 16;
/// The waypoint stream of spb sim and spb run.
using AppStream = WaypointStream<kStreamKnots, double, 16>;
/// The tracking cycle on it.
using StreamCycle = TrackingCycle<kLwa4dDofs, double, AppStream>;

/// Parses an arrival schedule (see the file comment) for `count` waypoints into one arrival
/// time per waypoint (s, non-decreasing). False with `bad` set to the offending item.
bool parse_arrivals(const std::string& spec, std::size_t count, std::vector<double>& times, std::string& bad);

/// Starvation events of a stream, watched cycle by cycle.
struct StreamWatch {
  long starved = 0;             ///< times the stream ran dry (entered Starving while moving)
  double first_starved_at = -1.0;  ///< time of the first (s, the caller's clock), -1 none
  std::int32_t first_starved_waypoint = -1;  ///< the waypoint it stopped on (0-based)
  double resting = 0.0;         ///< time spent at rest waiting for waypoints (s)
  StreamState last = StreamState::Empty;

  /// Records the stream's state after a cycle at time t (s) of length dt (s) that sampled
  /// `reference`: running dry counts when the reference was moving (not while it waits at
  /// rest for the second waypoint). Real-time safe.
  void observe(const AppStream& stream, const Sample<double>& reference, double t, double dt) noexcept;
  /// One summary line, e.g. "starved 2 times, first at t = 3.100 s on waypoint 4; 1.250 s at rest".
  [[nodiscard]] std::string describe() const;
};

}  // namespace spb::app
