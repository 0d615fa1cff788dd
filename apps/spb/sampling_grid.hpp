#pragma once
// The sample times of a trajectory at a fixed rate, t0 + k / rate for k = 0..steps, then the
// end time when it falls between two samples: checked to be countable and resolvable in
// double precision before anything is sampled.

#include <cstdint>
#include <string>

namespace spb::app {

/// Sample times over [t0, tn] (s), see the file comment.
struct SamplingGrid {
  double t0 = 0.0;
  double tn = 0.0;
  double rate = 0.0;           ///< samples per second (Hz)
  std::int64_t steps = 0;      ///< index of the last sample on the grid
  bool end_off_grid = false;   ///< tn is sampled after the last grid sample
  /// Number of samples.
  [[nodiscard]] std::int64_t samples() const { return steps + 1 + (end_off_grid ? 1 : 0); }
  /// Time of grid sample k (s).
  [[nodiscard]] double time(std::int64_t k) const { return t0 + static_cast<double>(k) * (1.0 / rate); }
};

/// Builds the grid of [t0, tn] at `rate` Hz. False with `problem` (one line) when the times
/// are not finite or tn < t0, when there would be more than `max_samples` samples, or when
/// the times are too large for a sample period to be resolved (a double's spacing at
/// max(|t0|, |tn|) over a millionth of the period).
bool make_sampling_grid(double t0, double tn, double rate, std::int64_t max_samples, SamplingGrid& out,
                        std::string& problem);

}  // namespace spb::app
