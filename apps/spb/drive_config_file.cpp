#include "spb/drive_config_file.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace spb::app {

namespace {

constexpr long kMaxBytes = 1L << 20;  // a DCF of a drive is a few kB

}  // namespace

bool load_drive_config(const std::string& path, hal::canopen::DriveConfigFile& out, std::string& error) {
  error = path;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    error += ": cannot open: ";
    error += std::strerror(errno);
    return false;
  }
  std::string text;
  char buffer[4096];
  std::size_t n = 0;
  bool too_large = false;
  while ((n = std::fread(buffer, 1, sizeof buffer, f)) > 0) {
    text.append(buffer, n);
    if (static_cast<long>(text.size()) > kMaxBytes) {
      too_large = true;
      break;
    }
  }
  const bool read_error = std::ferror(f) != 0;
  std::fclose(f);
  if (read_error || too_large) {
    error += read_error ? ": read error" : ": larger than 1 MiB, not a drive configuration";
    return false;
  }
  hal::canopen::DriveConfigError e;
  if (hal::canopen::parse_drive_config(text, out, e).ok()) {
    error.clear();
    return true;
  }
  if (e.line > 0) {
    error += ":";
    error += std::to_string(e.line);
  }
  error += ": ";
  error += e.message.data();
  return false;
}

}  // namespace spb::app
