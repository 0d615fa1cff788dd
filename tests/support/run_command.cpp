#include "run_command.hpp"

#include <sys/wait.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>
#include <unistd.h>

namespace spb::test {

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

bool gnuplot_available() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

std::string scratch_dir(const std::string& name) {
  // In the test VM the build tree is read-only; SPB_VM_OUT is its writable folder.
  const char* vm_out = std::getenv("SPB_VM_OUT");
  const std::filesystem::path root = vm_out != nullptr ? std::filesystem::path(vm_out) : std::filesystem::path(SPB_BINARY_DIR);
  const std::filesystem::path dir = root / "test-scratch" / (name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

CommandResult run_command(const std::string& command) {
  static std::atomic<int> counter{0};
  const std::string base = scratch_dir("cmd" + std::to_string(counter++));
  const std::string out = base + "/stdout", err = base + "/stderr";
  const std::string full = "(" + command + ") >'" + out + "' 2>'" + err + "' </dev/null";
  const int raw = std::system(full.c_str());
  CommandResult r;
  if (raw != -1 && WIFEXITED(raw)) r.exit_status = WEXITSTATUS(raw);
  r.out = read_file(out);
  r.err = read_file(err);
  std::filesystem::remove_all(base);
  return r;
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

std::vector<double> numbers(const std::string& row) {
  std::vector<double> v;
  std::istringstream in(row);
  for (std::string cell; std::getline(in, cell, ',');) {
    char* end = nullptr;
    const double d = std::strtod(cell.c_str(), &end);
    if (end != cell.c_str()) v.push_back(d);
  }
  return v;
}

std::string spb_program() {
  const std::string emulator = SPB_TEST_EMULATOR;
  const std::string program = std::string(SPB_BINARY_DIR) + "/apps/spb";
  return emulator.empty() ? program : emulator + " " + program;
}

namespace {

std::string candump_check_command(const std::string& log, const std::string& options) {
  // -S: no site import; the checker needs only the standard library (1 s less a start in the VM).
  std::string command = shell_quoted(SPB_PYTHON);
  command.append(" -S ").append(shell_quoted(std::string(SPB_SOURCE_DIR) + "/tests/hil/check_canopen_candump.py"));
  command.append(" ").append(shell_quoted(log)).append(" ").append(options);
  return command;
}

}  // namespace

CommandResult run_on_host(const std::string& command) {
  const char* requests = std::getenv("SPB_VM_HOST_RUN");
  if (requests == nullptr || *requests == '\0') return run_command(command);
  static std::atomic<int> counter{0};
  const std::string id = std::string(requests) + "/" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
  write_file(id + ".tmp", command);
  std::filesystem::rename(id + ".tmp", id + ".cmd");  // the host takes only complete requests
  CommandResult r;
  // The host polls every 50 ms; a checker takes a few seconds. 600 s: the host is gone.
  for (int waited_ms = 0; !std::filesystem::exists(id + ".rc"); waited_ms += 20) {
    if (waited_ms > 600'000) {
      r.err = "run_on_host: no answer from the host in 600 s to: " + command;
      return r;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  r.exit_status = std::atoi(read_file(id + ".rc").c_str());
  r.out = read_file(id + ".out");
  std::filesystem::remove(id + ".rc");
  std::filesystem::remove(id + ".out");
  return r;
}

CommandResult run_candump_check(const std::string& log, const std::string& options) {
  const std::string command = candump_check_command(log, options);
  CommandResult r = run_on_host(command);
  std::printf("%s: %s%s", command.c_str(), r.out.c_str(), r.err.c_str());
  return r;
}

std::string shell_quoted(const std::string& s) {
  // Appended piece by piece: g++ 12 for aarch64 reads "'" + std::string as an overlapping
  // memcpy (-Wrestrict).
  std::string r;
  r += '\'';
  for (const char c : s) {
    if (c == '\'') {
      r += "'\\''";
    } else {
      r += c;
    }
  }
  r += '\'';
  return r;
}

}  // namespace spb::test
