#include "spb/waypoint_csv.hpp"

#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string_view>

namespace spb::app {
namespace {

constexpr std::array<std::string_view, 9> kColumns = {"t", "tb", "x", "y", "z", "qw", "qx", "qy", "qz"};
enum Column : int { kT, kTb, kX, kY, kZ, kQw, kQx, kQy, kQz };

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> cells;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    cells.push_back(trim(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) return cells;
    start = comma + 1;
  }
}

bool parse_number(std::string_view cell, double& out) {
  if (cell.empty()) return false;
  const std::string text(cell);
  char* end = nullptr;
  errno = 0;
  out = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size() && errno != ERANGE;
}

}  // namespace

std::string InputError::to_string() const {
  return line > 0 ? path + ":" + std::to_string(line) + ": " + message : path + ": " + message;
}

bool read_waypoint_csv(const std::string& path, WaypointFile& out, InputError& error) {
  out = WaypointFile{};
  out.path = path;
  error = InputError{path, 0, ""};
  std::ifstream in(path);
  if (!in) {
    error.message = "cannot open file";
    return false;
  }
  std::array<int, kColumns.size()> index{};
  index.fill(-1);
  std::size_t width = 0;
  bool have_header = false;
  std::string raw;
  for (int line_no = 1; std::getline(in, raw); ++line_no) {
    const std::string_view line = trim(raw);
    if (line.empty()) continue;
    if (line.front() == '#') {
      out.comments.push_back({line_no, std::string(trim(line.substr(1)))});
      continue;
    }
    const std::vector<std::string_view> cells = split(line);
    error.line = line_no;
    if (!have_header) {
      for (std::size_t c = 0; c < cells.size(); ++c) {
        std::size_t k = 0;
        while (k < kColumns.size() && kColumns[k] != cells[c]) ++k;
        if (k == kColumns.size()) {
          error.message = "unknown column '" + std::string(cells[c]) + "' (expected t,tb,x,y,z,qw,qx,qy,qz)";
          return false;
        }
        if (index[k] >= 0) {
          error.message = "column '" + std::string(cells[c]) + "' appears twice";
          return false;
        }
        index[k] = static_cast<int>(c);
      }
      for (std::size_t k = kX; k < kColumns.size(); ++k) {
        if (index[k] < 0) {
          error.message = "missing column '" + std::string(kColumns[k]) + "'";
          return false;
        }
      }
      if ((index[kT] < 0) != (index[kTb] < 0)) {
        error.message = std::string("column '") + (index[kT] < 0 ? "t" : "tb") +
                        "' is missing (give both t and tb, or neither)";
        return false;
      }
      out.has_times = index[kT] >= 0;
      width = cells.size();
      have_header = true;
      continue;
    }
    if (cells.size() != width) {
      error.message = "expected " + std::to_string(width) + " values, found " + std::to_string(cells.size());
      return false;
    }
    std::array<double, kColumns.size()> v{};
    for (std::size_t k = 0; k < kColumns.size(); ++k) {
      if (index[k] < 0) continue;
      if (!parse_number(cells[static_cast<std::size_t>(index[k])], v[k])) {
        error.message = "column '" + std::string(kColumns[k]) + "': '" +
                        std::string(cells[static_cast<std::size_t>(index[k])]) + "' is not a number";
        return false;
      }
      if (!std::isfinite(v[k])) {
        error.message = "column '" + std::string(kColumns[k]) + "': value is not finite";
        return false;
      }
    }
    Waypoint<double> w;
    w.t = v[kT];
    w.tb = v[kTb];
    w.x = Eigen::Vector3d(v[kX], v[kY], v[kZ]);
    w.q = Eigen::Quaterniond(v[kQw], v[kQx], v[kQy], v[kQz]);
    out.waypoints.push_back(w);
    out.lines.push_back(line_no);
  }
  error.line = 0;
  if (!have_header) {
    error.message = "no header line (expected t,tb,x,y,z,qw,qx,qy,qz)";
    return false;
  }
  return true;
}

InputError describe_status(const WaypointFile& file, const Status& status) {
  InputError e{file.path, 0, to_string(status.error())};
  const std::int32_t i = status.index();
  if (i >= 0 && static_cast<std::size_t>(i) < file.lines.size()) {
    e.line = file.lines[static_cast<std::size_t>(i)];
    e.message = "waypoint " + std::to_string(i) + ": " + e.message;
    if (status.error() == Error::BlendOverlap && i > 0) {
      const auto& a = file.waypoints[static_cast<std::size_t>(i - 1)];
      const auto& b = file.waypoints[static_cast<std::size_t>(i)];
      const bool first = i - 1 == 0, last = static_cast<std::size_t>(i) + 1 == file.waypoints.size();
      const double end_a = first ? a.t + a.tb : a.t + a.tb / 2;
      const double begin_b = last ? b.t - b.tb : b.t - b.tb / 2;
      char detail[160];
      std::snprintf(detail, sizeof detail, " with waypoint %d (line %d): its window ends at %.6g s, after %.6g s",
                    i - 1, file.lines[static_cast<std::size_t>(i - 1)], end_a, begin_b);
      e.message += detail;
    }
  } else if (status.error() == Error::TooFewWaypoints || status.error() == Error::CapacityExceeded) {
    e.message += " (file has " + std::to_string(file.waypoints.size()) + " waypoints)";
  }
  return e;
}

}  // namespace spb::app
