#pragma once
// The waypoint reader of `spb run --stream PATH`: the waypoint CSV (waypoint_csv.hpp: a header
// line naming t,tb,x,y,z,qw,qx,qy,qz, then one waypoint per line) read from a file, a FIFO or
// standard input ("-") as its lines come, on a thread of its own that push()es each waypoint
// into the run's stream. A waypoint is pushed once the next line has come (or end of input,
// which marks it `last`). A bad line gets "PATH:LINE: what is wrong" on stderr and is
// skipped; the run goes on. The stream's own refusals (time not after the previous one, a
// blend that does not fit) are counted by the stream and named by line with line_of().

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "spb/stream_feed.hpp"
#include "spb/waypoint_csv.hpp"

namespace spb::app {

class StreamReader {
 public:
  StreamReader() = default;
  StreamReader(const StreamReader&) = delete;
  StreamReader& operator=(const StreamReader&) = delete;
  ~StreamReader();

  /// Opens `path` ("-": standard input) and reads, blocking, the header and the first two
  /// waypoints (bad lines reported and skipped). False with `error` (one line) when the file
  /// cannot be read, the header is bad or has no t and tb, the input ends before two
  /// waypoints, or a signal (Ctrl-C) interrupts the wait.
  bool open(const std::string& path, std::string& error);

  /// The first waypoint (after open()), where the run starts.
  [[nodiscard]] const Waypoint<double>& first() const { return held_[0]; }

  /// Pushes the first waypoint into `stream` (before the cycle starts, on this thread).
  void push_first(AppStream& stream);

  /// The reader thread: until `done` or the end of input, reads lines and pushes waypoints
  /// (a full queue is retried every millisecond).
  void run(AppStream& stream, const std::atomic<bool>& done);

  /// Waypoints pushed and bad lines so far (read after the thread has ended).
  [[nodiscard]] std::uint64_t pushed() const { return pushed_lines_.size(); }
  [[nodiscard]] std::uint64_t bad_lines() const { return bad_lines_; }
  [[nodiscard]] bool ended() const { return ended_; }
  /// Source line of the pushed waypoint number `index` (0-based, the stream's Status index), 0 if none.
  [[nodiscard]] int line_of(std::int32_t index) const;
  [[nodiscard]] const std::string& path() const { return path_; }

 private:
  enum class Read { Line, Waiting, End };
  // The next complete line into line_ (with its number), Waiting after `timeout_ms` without one.
  Read next_line(int timeout_ms);
  // line_ as a waypoint; false after reporting a bad line (comments and blank lines: false, silent).
  bool parse_line(Waypoint<double>& w);
  bool push(AppStream& stream, const Waypoint<double>& w, bool last, int line, const std::atomic<bool>* done);

  std::string path_;
  int fd_ = -1;
  bool owns_fd_ = false;
  std::string header_;
  std::string pending_;  // bytes read after the last complete line
  std::string line_;
  int line_number_ = 0;
  bool eof_ = false;
  bool skipping_ = false;
  bool interrupted_ = false;
  bool ended_ = false;
  Waypoint<double> held_[2]{};
  int held_lines_[2] = {0, 0};
  int held_count_ = 0;
  std::vector<int> pushed_lines_;
  std::uint64_t bad_lines_ = 0;
};

}  // namespace spb::app
