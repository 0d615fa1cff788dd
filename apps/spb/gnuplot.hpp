#pragma once
// Running gnuplot on a script written next to its data (spb sim --out, spb check --out).

#include <string>

namespace spb::app {

/// `s` quoted for /bin/sh.
std::string shell_quote(const std::string& s);

/// `text` as the contents of a gnuplot single-quoted string: printable, and ' doubled (the
/// only escape inside such a string, gnuplot manual "Strings").
std::string gnuplot_text(const std::string& text);

/// True when a gnuplot program is on the PATH.
bool gnuplot_available();

/// Runs gnuplot on DIR/SCRIPT in DIR. Returns true, or false after one line on stderr
/// ("spb COMMAND: gnuplot failed ...").
bool run_gnuplot(const char* command, const std::string& dir, const std::string& script);

}  // namespace spb::app
