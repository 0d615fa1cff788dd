#pragma once
// Output files of the spb program that appear whole or not at all: the data goes to a
// temporary file in the destination's folder, renamed onto the destination only when every
// write, the flush and the close succeeded; on failure, destruction or a signal the
// temporary is removed and a previous file of that name is left as it was. A destination
// that exists and is not a regular file (/dev/null, /dev/stdout, a FIFO) is written directly.

#include <cstdio>
#include <string>

namespace spb::app {

/// One output file written atomically (see the file comment). Not copyable.
class AtomicOutputFile {
 public:
  AtomicOutputFile() = default;
  AtomicOutputFile(const AtomicOutputFile&) = delete;
  AtomicOutputFile& operator=(const AtomicOutputFile&) = delete;
  /// Removes the temporary file unless commit() succeeded.
  ~AtomicOutputFile();

  /// Creates the temporary file for `path`; false with `error` ("cannot write 'PATH': reason").
  bool open(const std::string& path, std::string& error);
  /// The stream to write to (nullptr before open()).
  [[nodiscard]] std::FILE* file() const { return file_; }
  /// Flushes, syncs, closes and renames onto the destination; false with `error` on any write
  /// error so far (the temporary is then removed).
  bool commit(std::string& error);
  /// Closes and removes the temporary (no effect after commit()).
  void discard();

  /// Makes SIGINT, SIGTERM and SIGHUP remove every open temporary file before the process
  /// dies of the signal, and makes an exceeded file-size limit (SIGXFSZ) a write error.
  static void remove_temporaries_on_signals();

 private:
  std::FILE* file_ = nullptr;
  std::string path_;
  std::string temporary_;  // empty when writing the destination directly
  int slot_ = -1;          // entry in the signal handler's table of temporaries
};

/// True when both paths exist and name the same file (an output that would destroy an input).
bool same_file(const std::string& a, const std::string& b);

}  // namespace spb::app
