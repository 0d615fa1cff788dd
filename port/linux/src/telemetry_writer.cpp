#include "spb/port/linux/telemetry_writer.hpp"

#include <sched.h>

#include <ctime>

namespace spb::port::linux_ {

TelemetryThread::~TelemetryThread() { stop(); }

Status TelemetryThread::start(Drain drain, void* owner, std::chrono::milliseconds poll) noexcept {
  if (running_ || drain == nullptr) return Error::InvalidArgument;
  drain_ = drain;
  owner_ = owner;
  poll_ = poll.count() > 0 ? poll : std::chrono::milliseconds(1);
  stop_.store(false, std::memory_order_relaxed);
  pthread_attr_t attr;
  if (pthread_attr_init(&attr) != 0) return Error::IoError;
  // Explicitly SCHED_OTHER: never inherit the RT loop's SCHED_FIFO.
  sched_param param{};
  param.sched_priority = 0;
  const bool attr_ok = pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED) == 0 &&
                       pthread_attr_setschedpolicy(&attr, SCHED_OTHER) == 0 &&
                       pthread_attr_setschedparam(&attr, &param) == 0;
  const int err = attr_ok ? pthread_create(&thread_, &attr, &TelemetryThread::body, this) : -1;
  pthread_attr_destroy(&attr);
  if (err != 0) return Error::IoError;
  running_ = true;
  return {};
}

void TelemetryThread::stop() noexcept {
  if (!running_) return;
  stop_.store(true, std::memory_order_release);
  pthread_join(thread_, nullptr);
  running_ = false;
}

void* TelemetryThread::body(void* self) noexcept {
  auto& t = *static_cast<TelemetryThread*>(self);
  const auto ms = t.poll_.count();
  timespec pause{};
  pause.tv_sec = static_cast<time_t>(ms / 1000);
  pause.tv_nsec = static_cast<long>((ms % 1000) * 1'000'000L);
  for (;;) {
    // Read the flag before draining: after it is seen, one drain that finds nothing ends it.
    const bool finishing = t.stop_.load(std::memory_order_acquire);
    const std::size_t handled = t.drain_(t.owner_);
    if (handled == 0) {
      if (finishing) break;
      nanosleep(&pause, nullptr);
    }
  }
  return nullptr;
}

}  // namespace spb::port::linux_
