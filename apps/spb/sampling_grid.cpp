#include "spb/sampling_grid.hpp"

#include <cmath>
#include <cstdio>
#include <limits>

namespace spb::app {

bool make_sampling_grid(double t0, double tn, double rate, std::int64_t max_samples, SamplingGrid& out,
                        std::string& problem) {
  char text[200];
  if (!std::isfinite(t0) || !std::isfinite(tn) || !(tn >= t0) || !std::isfinite(rate) || !(rate > 0.0)) {
    std::snprintf(text, sizeof text, "cannot sample t = %g .. %g s at %g Hz", t0, tn, rate);
    problem = text;
    return false;
  }
  const double spacing = std::nextafter(std::max(std::abs(t0), std::abs(tn)), std::numeric_limits<double>::max()) -
                         std::max(std::abs(t0), std::abs(tn));
  if (spacing > 1e-6 / rate) {
    std::snprintf(text, sizeof text,
                  "times up to %g s are too large to sample at %g Hz (a double resolves only %g s there); "
                  "make the times start near 0",
                  std::max(std::abs(t0), std::abs(tn)), rate, spacing);
    problem = text;
    return false;
  }
  const double steps = std::floor((tn - t0) * rate + 1e-9);
  if (!(steps + 2.0 <= static_cast<double>(max_samples))) {
    std::snprintf(text, sizeof text, "%g s at %g Hz is %.3g samples, more than the %lld this program takes",
                  tn - t0, rate, steps + 1.0, static_cast<long long>(max_samples));
    problem = text;
    return false;
  }
  out.t0 = t0;
  out.tn = tn;
  out.rate = rate;
  out.steps = static_cast<std::int64_t>(steps);
  out.end_off_grid = out.time(out.steps) < tn - 1e-12;
  return true;
}

}  // namespace spb::app
