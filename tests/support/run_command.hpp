#pragma once
// Runs a program as a child process for command-line tests: captures exit status, standard
// output and standard error. Test-only (uses the shell and temporary files).

#include <string>
#include <vector>

namespace spb::test {

struct CommandResult {
  int exit_status = -1;  ///< exit code, or 128 + signal number when killed by a signal
  std::string out;
  std::string err;
};

/// Runs `command` with /bin/sh (arguments must already be quoted) and waits for it.
CommandResult run_command(const std::string& command);

/// `s` quoted for /bin/sh (single quotes; a quote inside becomes '\'').
std::string shell_quoted(const std::string& s);

/// Shell command that starts the built `spb` program (its path, behind the emulator when
/// cross-compiled).
std::string spb_program();

/// Runs `command` like run_command, on the host when this runs inside the test VM started with
/// `run-in-vm --host-run` (SPB_VM_HOST_RUN set): for work that is not under test and that the
/// emulated CPUs are slow at. It runs in the directory the VM's command started in; its paths
/// must be visible on the host (the VM's out folder is). Elsewhere it runs here.
CommandResult run_on_host(const std::string& command);

/// Runs the independent CiA 301/402 checker of a candump log (tests/hil/check_canopen_candump.py)
/// with `options`, by the Python interpreter found at configure time (not a launcher on the
/// PATH: see tests/CMakeLists.txt), on the host when in the test VM (run_on_host), and prints
/// its report.
CommandResult run_candump_check(const std::string& log, const std::string& options);

/// True when a gnuplot program is on the PATH (the tests of pictures need it).
bool gnuplot_available();

/// A fresh empty scratch folder under the build tree, named after `name`.
std::string scratch_dir(const std::string& name);

/// Writes `text` to `path` (overwrites).
void write_file(const std::string& path, const std::string& text);

/// Reads a whole file ("" when missing).
std::string read_file(const std::string& path);

/// The lines of `text`, without their newlines.
std::vector<std::string> lines(const std::string& text);

/// The numeric cells of one CSV row, in order (non-numeric cells such as words are skipped).
std::vector<double> numbers(const std::string& row);

}  // namespace spb::test
