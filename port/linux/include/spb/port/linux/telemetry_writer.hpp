#pragma once
// Telemetry off the real-time path: the RT loop pushes fixed-size records into an SpscRing;
// a background (SCHED_OTHER) thread drains it and writes one CSV line per record. The RT side
// never does I/O; a full ring refuses the record and counts it (SpscRing::dropped()).

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>

#include <pthread.h>

#include "spb/result.hpp"
#include "spb/spsc_ring.hpp"

namespace spb::port::linux_ {

/// The background thread of a TelemetryWriter (non-template part). Not real-time.
class TelemetryThread {
 public:
  /// Handles what is queued now; returns the number of records handled.
  using Drain = std::size_t (*)(void* owner) noexcept;

  TelemetryThread() noexcept = default;
  TelemetryThread(const TelemetryThread&) = delete;
  TelemetryThread& operator=(const TelemetryThread&) = delete;
  ~TelemetryThread();

  /// Starts a SCHED_OTHER thread calling drain(owner), sleeping `poll` whenever it handled
  /// nothing. Errors: InvalidArgument (already running, null drain), IoError (pthread).
  Status start(Drain drain, void* owner, std::chrono::milliseconds poll) noexcept;
  /// Asks the thread to finish, lets it drain once more until empty, and joins it.
  void stop() noexcept;
  [[nodiscard]] bool running() const noexcept { return running_; }

 private:
  static void* body(void* self) noexcept;

  Drain drain_ = nullptr;
  void* owner_ = nullptr;
  std::chrono::milliseconds poll_{2};
  std::atomic<bool> stop_{false};
  bool running_ = false;
  pthread_t thread_{};
};

/// Drains an SpscRing<Record, Capacity> to a FILE, one line per record made by format
/// (snprintf-like: characters written, negative on error; lines longer than kLineMax are an
/// error). The header line, if any, is the caller's to write before start().
template <class Record, std::size_t Capacity>
class TelemetryWriter {
 public:
  using Ring = SpscRing<Record, Capacity>;
  using Format = int (*)(const Record& record, char* buffer, std::size_t size) noexcept;
  static constexpr std::size_t kLineMax = 1024;

  /// Binds the ring, the output and the formatter (all must outlive the writer).
  TelemetryWriter(Ring& ring, std::FILE* out, Format format) noexcept : ring_(ring), out_(out), format_(format) {}

  /// Starts the writer thread. Start it before apply_rt_setup() pins or raises the caller.
  /// Errors: InvalidArgument (null output or format, already running), IoError.
  Status start(std::chrono::milliseconds poll = std::chrono::milliseconds(2)) noexcept {
    if (out_ == nullptr || format_ == nullptr) return Error::InvalidArgument;
    return thread_.start(&drain_some, this, poll);
  }

  /// Stops after writing every record pushed before the call (the producer must have stopped)
  /// and flushes. Errors: IoError when a record could not be formatted or written (those
  /// records are counted in failed()).
  Status stop() noexcept {
    thread_.stop();
    if (out_ != nullptr && std::fflush(out_) != 0) failed_.fetch_add(1, std::memory_order_relaxed);
    return failed() == 0 ? Status{} : Status(Error::IoError);
  }

  /// Records written so far (safe from any thread).
  [[nodiscard]] std::uint64_t written() const noexcept { return written_.load(std::memory_order_relaxed); }
  /// Records (or the final flush) that failed.
  [[nodiscard]] std::uint64_t failed() const noexcept { return failed_.load(std::memory_order_relaxed); }

 private:
  static std::size_t drain_some(void* self) noexcept {
    auto& w = *static_cast<TelemetryWriter*>(self);
    std::size_t handled = 0;
    Record record;
    char line[kLineMax];
    while (w.ring_.try_pop(record)) {
      ++handled;
      const int n = w.format_(record, line, sizeof line);
      if (n < 0 || static_cast<std::size_t>(n) >= sizeof line ||
          std::fwrite(line, 1, static_cast<std::size_t>(n), w.out_) != static_cast<std::size_t>(n)) {
        w.failed_.fetch_add(1, std::memory_order_relaxed);
      } else {
        w.written_.fetch_add(1, std::memory_order_relaxed);
      }
    }
    return handled;
  }

  Ring& ring_;
  std::FILE* out_;
  Format format_;
  std::atomic<std::uint64_t> written_{0};
  std::atomic<std::uint64_t> failed_{0};
  TelemetryThread thread_;
};

}  // namespace spb::port::linux_
