#include "spb/waypoint_csv.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "spb/printable.hpp"
#include "spb/strict_number.hpp"

namespace spb::app {
namespace {

constexpr std::array<std::string_view, 9> kColumns = {"t", "tb", "x", "y", "z", "qw", "qx", "qy", "qz"};
enum Column : int { kT, kTb, kX, kY, kZ, kQw, kQx, kQy, kQz };
constexpr std::string_view kByteOrderMark = "\xEF\xBB\xBF";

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

// Why a cell is not an acceptable value of column k, or "" when `value` holds it.
std::string check_cell(std::string_view cell, std::size_t k, double& value) {
  switch (parse_decimal(cell, value)) {
    case NumberStatus::Ok: break;
    case NumberStatus::NotANumber: return in_quotes(cell) + " is not a number";
    case NumberStatus::NotFinite: return in_quotes(cell) + ": value is not finite";
    case NumberStatus::TooLarge: return in_quotes(cell) + " is too large for a double";
  }
  const bool time = k == kT || k == kTb;
  const double bound = time ? kMaxWaypointTime : kMaxWaypointPosition;
  if ((time || k <= kZ) && std::abs(value) > bound) {
    char detail[96];
    std::snprintf(detail, sizeof detail, " is beyond the %g %s this program accepts", bound, time ? "s" : "m");
    return in_quotes(cell) + detail;
  }
  return "";
}

// The shortest text that reads back as `v` exactly, so that close times print differently.
std::string shortest(double v) {
  char text[32];
  const auto result = std::to_chars(text, text + sizeof text, v);
  return std::string(text, result.ptr);
}

// Reads at most `limit` + 1 bytes of `path` into `out`; false with `error.message` set.
bool read_bounded(const std::string& path, std::size_t limit, std::string& out, InputError& error) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    error.message = std::string("cannot open file: ") + std::strerror(errno);
    return false;
  }
  struct stat st {};
  const char* kind = nullptr;
  if (::fstat(fd, &st) != 0) {
    kind = "cannot be examined";
  } else if (S_ISDIR(st.st_mode)) {
    kind = "is a directory, not a waypoint file";
  } else if (S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode)) {
    kind = "is a device, not a waypoint file";
  } else if (S_ISSOCK(st.st_mode)) {
    kind = "is a socket, not a waypoint file";
  }
  if (kind != nullptr) {
    error.message = kind;
    ::close(fd);
    return false;
  }
  out.clear();
  char buffer[65536];
  for (;;) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      error.message = std::string("cannot read file: ") + std::strerror(errno);
      ::close(fd);
      return false;
    }
    if (n == 0) break;
    out.append(buffer, static_cast<std::size_t>(n));
    if (out.size() > limit) {
      error.message = "file is larger than " + std::to_string(limit >> 20) + " MiB";
      ::close(fd);
      return false;
    }
  }
  ::close(fd);
  return true;
}

}  // namespace

std::string InputError::to_string() const {
  const std::string where = printable(path, kPathEchoBytes);
  return line > 0 ? where + ":" + std::to_string(line) + ": " + message : where + ": " + message;
}

bool read_waypoint_csv(const std::string& path, WaypointFile& out, InputError& error) {
  out = WaypointFile{};
  out.path = path;
  error = InputError{path, 0, ""};
  std::string text;
  if (!read_bounded(path, kMaxWaypointFileBytes, text, error)) return false;
  return parse_waypoint_csv(text, path, out, error);
}

bool parse_waypoint_csv(std::string_view text, const std::string& path, WaypointFile& out, InputError& error) {
  out = WaypointFile{};
  out.path = path;
  error = InputError{path, 0, ""};
  if (text.substr(0, kByteOrderMark.size()) == kByteOrderMark) text.remove_prefix(kByteOrderMark.size());
  std::array<int, kColumns.size()> index{};
  index.fill(-1);
  std::size_t width = 0;
  bool have_header = false;
  for (int line_no = 1; !text.empty(); ++line_no) {
    const std::size_t newline = text.find('\n');
    const std::string_view raw = text.substr(0, newline);
    text.remove_prefix(newline == std::string_view::npos ? text.size() : newline + 1);
    error.line = line_no;
    if (raw.size() > kMaxWaypointLineBytes) {
      error.message = "line is longer than " + std::to_string(kMaxWaypointLineBytes) + " bytes";
      return false;
    }
    if (raw.find('\0') != std::string_view::npos) {
      error.message = "line contains a NUL byte (not a text file?)";
      return false;
    }
    const std::string_view line = trim(raw);
    if (line.empty()) continue;
    if (line.front() == '#') {
      out.comments.push_back({line_no, std::string(trim(line.substr(1)))});
      continue;
    }
    const std::vector<std::string_view> cells = split(line);
    if (!have_header) {
      for (std::size_t c = 0; c < cells.size(); ++c) {
        std::size_t k = 0;
        while (k < kColumns.size() && kColumns[k] != cells[c]) ++k;
        if (k == kColumns.size()) {
          error.message = "unknown column " + in_quotes(cells[c]) + " (expected t,tb,x,y,z,qw,qx,qy,qz)";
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
      const std::string problem = check_cell(cells[static_cast<std::size_t>(index[k])], k, v[k]);
      if (!problem.empty()) {
        error.message = "column '" + std::string(kColumns[k]) + "': " + problem;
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

bool limits_from_comments(const WaypointFile& file, double (&limits)[kLimitCount], InputError& error) {
  for (const CsvComment& c : file.comments) {
    if (c.text.rfind("limits:", 0) != 0) continue;
    std::string rest = c.text.substr(7);
    std::replace(rest.begin(), rest.end(), ',', ' ');
    std::size_t pos = 0;
    while ((pos = rest.find_first_not_of(" \t", pos)) != std::string::npos) {
      const std::size_t stop = rest.find_first_of(" \t", pos);
      const std::string item = rest.substr(pos, stop == std::string::npos ? std::string::npos : stop - pos);
      pos = stop == std::string::npos ? rest.size() : stop;
      const std::size_t eq = item.find('=');
      const std::string key = item.substr(0, eq);
      int k = 0;
      while (k < kLimitCount && key != kLimitNames[k]) ++k;
      double value = 0;
      if (eq == std::string::npos || k == kLimitCount ||
          !parse_decimal_in(std::string_view(item).substr(eq + 1), kMinLimit, kMaxLimit, value)) {
        char range[64];
        std::snprintf(range, sizeof range, "%g to %g", kMinLimit, kMaxLimit);
        error = {file.path, c.line, "limits: expected key=value with key max-speed, max-accel, "
                                    "max-angular-speed, max-angular-accel, max-jerk or max-angular-jerk and value " + std::string(range) +
                                    ", got " + in_quotes(item)};
        return false;
      }
      if (std::isnan(limits[k])) limits[k] = value;
    }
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
      char overlap[32];
      std::snprintf(overlap, sizeof overlap, "%.3g", end_a - begin_b);
      e.message += " with waypoint " + std::to_string(i - 1) + " (line " +
                   std::to_string(file.lines[static_cast<std::size_t>(i - 1)]) + "): its window ends at " +
                   shortest(end_a) + " s, after " + shortest(begin_b) + " s (by " + overlap + " s)";
    }
  } else if (status.error() == Error::TooFewWaypoints || status.error() == Error::CapacityExceeded) {
    e.message += " (file has " + std::to_string(file.waypoints.size()) + " waypoints)";
  }
  return e;
}

}  // namespace spb::app
