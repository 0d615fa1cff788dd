#include "spb/atomic_output_file.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>

#include "spb/printable.hpp"

namespace spb::app {
namespace {

// The temporaries a signal handler removes: fixed storage, written before `used` is set.
constexpr int kSlots = 8;
constexpr std::size_t kPathBytes = 4096;
struct Slot {
  std::atomic<bool> used{false};
  char path[kPathBytes] = {};
};
Slot g_slots[kSlots];

int claim_slot(const std::string& path) {
  if (path.size() >= kPathBytes) return -1;
  for (int i = 0; i < kSlots; ++i) {
    if (!g_slots[i].used.load()) {
      std::memcpy(g_slots[i].path, path.c_str(), path.size() + 1);
      g_slots[i].used.store(true);
      return i;
    }
  }
  return -1;
}

void release_slot(int& slot) {
  if (slot >= 0) g_slots[slot].used.store(false);
  slot = -1;
}

void remove_temporaries_and_die(int sig) {
  for (Slot& s : g_slots) {
    if (s.used.load()) ::unlink(s.path);
  }
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

std::string cannot_write(const std::string& path, const char* reason) {
  return "cannot write " + in_quotes(path, kPathEchoBytes) + ": " + reason;
}

}  // namespace

AtomicOutputFile::~AtomicOutputFile() { discard(); }

bool AtomicOutputFile::open(const std::string& path, std::string& error) {
  discard();
  path_ = path;
  struct stat st {};
  if (path.empty()) {
    error = "an output file name is empty";
    return false;
  }
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
    if (S_ISDIR(st.st_mode)) {
      error = cannot_write(path, "it is a directory");
      return false;
    }
    file_ = std::fopen(path.c_str(), "w");
    if (file_ == nullptr) {
      error = cannot_write(path, std::strerror(errno));
      return false;
    }
    return true;
  }
  const std::size_t slash = path.rfind('/');
  const std::string folder = slash == std::string::npos ? "" : path.substr(0, slash + 1);
  const std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
  std::string temporary = folder + "." + name.substr(0, 200) + ".XXXXXX";
  const int fd = ::mkostemp(temporary.data(), O_CLOEXEC);
  if (fd < 0) {
    error = cannot_write(path, std::strerror(errno));
    return false;
  }
  slot_ = claim_slot(temporary);
  temporary_ = temporary;
  const mode_t mask = ::umask(0);
  ::umask(mask);
  (void)::fchmod(fd, 0666 & ~mask);
  file_ = ::fdopen(fd, "w");
  if (file_ == nullptr) {
    error = cannot_write(path, std::strerror(errno));
    ::close(fd);
    discard();
    return false;
  }
  return true;
}

bool AtomicOutputFile::commit(std::string& error) {
  if (file_ == nullptr) {
    error = cannot_write(path_, "not open");
    return false;
  }
  bool ok = std::fflush(file_) == 0 && std::ferror(file_) == 0;
  int saved = errno;
  if (ok && !temporary_.empty() && ::fsync(::fileno(file_)) != 0) {
    ok = false;
    saved = errno;
  }
  if (std::fclose(file_) != 0 && ok) {
    ok = false;
    saved = errno;
  }
  file_ = nullptr;
  if (ok && !temporary_.empty() && std::rename(temporary_.c_str(), path_.c_str()) != 0) {
    ok = false;
    saved = errno;
  }
  if (!ok) {
    error = cannot_write(path_, saved != 0 ? std::strerror(saved) : "write error");
    discard();
    return false;
  }
  release_slot(slot_);
  temporary_.clear();
  return true;
}

void AtomicOutputFile::discard() {
  if (file_ != nullptr) std::fclose(file_);
  file_ = nullptr;
  if (!temporary_.empty()) ::unlink(temporary_.c_str());
  temporary_.clear();
  release_slot(slot_);
}

void AtomicOutputFile::remove_temporaries_on_signals() {
  struct sigaction action {};
  action.sa_handler = remove_temporaries_and_die;
  sigemptyset(&action.sa_mask);
  for (const int sig : {SIGINT, SIGTERM, SIGHUP}) sigaction(sig, &action, nullptr);
  ::signal(SIGXFSZ, SIG_IGN);
}

bool same_file(const std::string& a, const std::string& b) {
  struct stat sa {}, sb {};
  return ::stat(a.c_str(), &sa) == 0 && ::stat(b.c_str(), &sb) == 0 && sa.st_dev == sb.st_dev &&
         sa.st_ino == sb.st_ino;
}

}  // namespace spb::app
