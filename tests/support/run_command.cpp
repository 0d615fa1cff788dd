#include "run_command.hpp"

#include <sys/wait.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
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

std::string candump_check_command(const std::string& log, const std::string& options) {
  // -S: no site import; the checker needs only the standard library (1 s less a start in the VM).
  std::string command = shell_quoted(SPB_PYTHON);
  command.append(" -S ").append(shell_quoted(std::string(SPB_SOURCE_DIR) + "/tests/hil/check_canopen_candump.py"));
  command.append(" ").append(shell_quoted(log)).append(" ").append(options);
  return command;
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
