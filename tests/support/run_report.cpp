#include "run_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <vector>

#include "run_command.hpp"

namespace spb::test {

namespace {

double number_after(const std::string& text, const std::string& key) {
  const auto at = text.find(key);
  return at == std::string::npos ? std::nan("") : std::strtod(text.c_str() + at + key.size(), nullptr);
}

// Columns of the spb run --log header: cycle first, the seven commands from column 12.
constexpr std::size_t kCycle = 0;
constexpr std::size_t kCommand = 12;

}  // namespace

MoveReport move_report(const std::string& out) {
  MoveReport r;
  // The last "move to start:" (or, spb run --move-to, "move:") line is the result (the first
  // one says what is planned).
  const auto start = out.rfind("move to start: ");
  const auto alone = out.rfind("\nmove: ");
  const auto at = start != std::string::npos ? start : alone != std::string::npos ? alone + 1 : std::string::npos;
  if (at == std::string::npos) return r;
  r.line = out.substr(at, out.find('\n', at) - at);
  if (r.line.find(" peak command ") == std::string::npos) r.line.clear();
  r.arrived = r.line.find(": arrived after ") != std::string::npos;
  r.took = number_after(r.line, " after ");
  r.planned = number_after(r.line, "(planned ");
  r.velocity = number_after(r.line, "peak command velocity ");
  r.acceleration = number_after(r.line, ", acceleration ");
  r.jerk = number_after(r.line, ", jerk ");
  return r;
}

CommandPeaks command_peaks(const std::string& log_path, const std::array<double, 7>& velocity,
                           const std::array<double, 7>& acceleration) {
  CommandPeaks p;
  const std::vector<std::string> rows = lines(read_file(log_path));
  std::vector<double> last;
  for (std::size_t k = 1; k < rows.size(); ++k) {
    const std::vector<double> c = numbers(rows[k]);
    if (c.size() < kCommand + 7) continue;
    ++p.rows;
    for (std::size_t i = 0; i < 7; ++i) {
      p.velocity = std::max(p.velocity, std::abs(c[kCommand + i]) / velocity[i]);
      if (!last.empty()) {
        const double dt = (c[kCycle] - last[kCycle]) * 1e-3;
        p.acceleration = std::max(p.acceleration, std::abs(c[kCommand + i] - last[kCommand + i]) / dt / acceleration[i]);
      }
    }
    last = c;
  }
  return p;
}

}  // namespace spb::test
