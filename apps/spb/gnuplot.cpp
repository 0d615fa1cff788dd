// Running gnuplot (see gnuplot.hpp).

#include "spb/gnuplot.hpp"

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>

#include "spb/printable.hpp"

namespace spb::app {

std::string shell_quote(const std::string& s) {
  std::string r = "'";
  for (const char c : s) r += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return r + "'";
}

std::string gnuplot_text(const std::string& text) {
  std::string r;
  for (const char c : printable(text, kPathEchoBytes)) r += c == '\'' ? std::string("''") : std::string(1, c);
  return r;
}

bool gnuplot_available() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

bool run_gnuplot(const char* command, const std::string& dir, const std::string& script) {
  const std::string line = "cd -- " + shell_quote(dir) + " && gnuplot " + shell_quote(script) + " >/dev/null 2>&1";
  const int status = std::system(line.c_str());
  if (status != 0) {
    std::fprintf(stderr, "spb %s: gnuplot failed on %s (status %d); the CSV files are written\n", command,
                 in_quotes(dir + "/" + script, kPathEchoBytes).c_str(), WIFEXITED(status) ? WEXITSTATUS(status) : -1);
    return false;
  }
  return true;
}

}  // namespace spb::app
