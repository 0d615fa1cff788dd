// The waypoint reader of spb run --stream (see stream_reader.hpp).

#include "spb/stream_reader.hpp"

#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>

#include "spb/printable.hpp"

namespace spb::app {

StreamReader::~StreamReader() {
  if (owns_fd_ && fd_ >= 0) ::close(fd_);
}

StreamReader::Read StreamReader::next_line(int timeout_ms) {
  for (;;) {
    const std::size_t newline = pending_.find('\n');
    if (skipping_) {  // the rest of a line that was too long
      if (newline == std::string::npos) {
        pending_.clear();
      } else {
        pending_.erase(0, newline + 1);
        skipping_ = false;
        continue;
      }
    } else if (newline != std::string::npos || (eof_ && !pending_.empty())) {
      const std::size_t end = newline == std::string::npos ? pending_.size() : newline;
      line_.assign(pending_, 0, end);
      pending_.erase(0, newline == std::string::npos ? end : end + 1);
      if (!line_.empty() && line_.back() == '\r') line_.pop_back();
      ++line_number_;
      return Read::Line;
    } else if (pending_.size() > kMaxWaypointLineBytes) {
      ++line_number_;
      ++bad_lines_;
      std::fprintf(stderr, "%s:%d: line longer than %zu bytes; skipped\n", printable(path_, kPathEchoBytes).c_str(),
                   line_number_, kMaxWaypointLineBytes);
      pending_.clear();
      skipping_ = true;
      continue;
    }
    if (eof_) return Read::End;
    pollfd p{fd_, POLLIN, 0};
    const int ready = ::poll(&p, 1, timeout_ms);
    if (ready < 0 && errno == EINTR) {
      // A signal while waiting without a timeout (before the run: Ctrl-C) ends the wait.
      if (timeout_ms < 0) {
        interrupted_ = true;
        return Read::End;
      }
      continue;
    }
    if (ready == 0) return Read::Waiting;
    char buf[4096];
    const ssize_t n = ready < 0 ? -1 : ::read(fd_, buf, sizeof buf);
    if (n < 0 && (errno == EINTR || errno == EAGAIN)) continue;
    if (n <= 0) {
      if (n < 0) {
        std::fprintf(stderr, "%s: read error: %s\n", printable(path_, kPathEchoBytes).c_str(), std::strerror(errno));
      }
      eof_ = true;
      continue;
    }
    pending_.append(buf, static_cast<std::size_t>(n));
  }
}

bool StreamReader::parse_line(Waypoint<double>& w) {
  std::size_t first = line_.find_first_not_of(" \t");
  if (first == std::string::npos || line_[first] == '#') return false;
  WaypointFile file;
  InputError error;
  if (!parse_waypoint_csv(header_ + "\n" + line_ + "\n", path_, file, error) || file.waypoints.size() != 1) {
    std::fprintf(stderr, "%s:%d: %s; skipped\n", printable(path_, kPathEchoBytes).c_str(), line_number_,
                 file.waypoints.empty() && error.message.empty() ? "not a waypoint" : error.message.c_str());
    ++bad_lines_;
    return false;
  }
  w = file.waypoints[0];
  if (!detail::all_finite(w) || !(std::abs(w.q.norm() - 1.0) <= AppStream::kUnitNormTolerance) || !(w.tb > 0.0)) {
    std::fprintf(stderr, "%s:%d: %s; skipped\n", printable(path_, kPathEchoBytes).c_str(), line_number_,
                 !detail::all_finite(w) ? "a value is not finite"
                 : !(w.tb > 0.0)        ? "tb is not positive"
                                        : "the quaternion qw,qx,qy,qz is not of unit norm");
    ++bad_lines_;
    return false;
  }
  return true;
}

bool StreamReader::open(const std::string& path, std::string& error) {
  path_ = path;
  const std::string shown = printable(path, kPathEchoBytes);
  if (path == "-") {
    fd_ = STDIN_FILENO;
  } else {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) {
      error = "spb run: cannot open " + shown + ": " + std::strerror(errno);
      return false;
    }
    owns_fd_ = true;
  }
  // The header: the first line that is neither blank nor a comment.
  for (;;) {
    if (next_line(-1) != Read::Line) {
      error = interrupted_ ? "spb run: interrupted while waiting for the header of " + shown
                           : shown + ": no header line (t,tb,x,y,z,qw,qx,qy,qz)";
      return false;
    }
    const std::size_t first = line_.find_first_not_of(" \t");
    if (first != std::string::npos && line_[first] != '#') break;
  }
  header_ = line_;
  WaypointFile file;
  InputError bad;
  if (!parse_waypoint_csv(header_ + "\n", path_, file, bad)) {
    error = shown + ":" + std::to_string(line_number_) + ": " + bad.message;
    return false;
  }
  if (!file.has_times) {
    error = shown + ":" + std::to_string(line_number_) + ": the header has no t and tb columns";
    return false;
  }
  while (held_count_ < 2) {
    if (next_line(-1) != Read::Line) break;
    Waypoint<double> w;
    if (!parse_line(w)) continue;
    held_[held_count_] = w;
    held_lines_[held_count_] = line_number_;
    ++held_count_;
  }
  if (held_count_ < 2) {
    error = interrupted_ ? "spb run: interrupted while waiting for the first waypoints of " + shown
                         : shown + ": the input ended before two waypoints";
    return false;
  }
  return true;
}

bool StreamReader::push(AppStream& stream, const Waypoint<double>& w, bool last, int line,
                        const std::atomic<bool>* done) {
  while (!stream.push(w, last).ok()) {
    if (done != nullptr && done->load()) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  pushed_lines_.push_back(line);
  return true;
}

void StreamReader::push_first(AppStream& stream) { static_cast<void>(push(stream, held_[0], false, held_lines_[0], nullptr)); }

void StreamReader::run(AppStream& stream, const std::atomic<bool>& done) {
  // held_[1] waits for its successor (or the end, which makes it `last`).
  Waypoint<double> held = held_[1];
  int held_line = held_lines_[1];
  while (!done.load()) {
    const Read r = next_line(100);
    if (r == Read::Waiting) continue;
    if (r == Read::End) {
      static_cast<void>(push(stream, held, true, held_line, &done));
      ended_ = true;
      return;
    }
    Waypoint<double> w;
    if (!parse_line(w)) continue;
    if (!push(stream, held, false, held_line, &done)) return;
    held = w;
    held_line = line_number_;
  }
}

int StreamReader::line_of(std::int32_t index) const {
  return index >= 0 && static_cast<std::size_t>(index) < pushed_lines_.size() ? pushed_lines_[static_cast<std::size_t>(index)]
                                                                                : 0;
}

}  // namespace spb::app
