#pragma once
// Echoing user input (cells of a file, arguments, file names) in a one-line message safely:
// control bytes, invalid UTF-8 and invisible or direction-changing characters are escaped,
// and long input is cut, so a message stays one short line that cannot drive the terminal.

#include <cstddef>
#include <string>
#include <string_view>

namespace spb::app {

/// Longest echo of an input cell or argument in a message (bytes of the original text).
inline constexpr std::size_t kEchoBytes = 80;

/// Longest echo of a file name in a message.
inline constexpr std::size_t kPathEchoBytes = 512;

/// `text` with \\, control bytes (\n, \r, \t, \xNN), bytes that are not UTF-8 (\xNN) and the
/// characters U+0080..U+009F, U+200B..U+200F, U+202A..U+202E, U+2066..U+2069, U+FEFF (\u{XXXX})
/// escaped; when longer than `max_bytes` cut there and followed by "... (N bytes)".
std::string printable(std::string_view text, std::size_t max_bytes = kEchoBytes);

/// printable(text) between single quotes (a quote inside is escaped as \'); not std::quoted.
std::string in_quotes(std::string_view text, std::size_t max_bytes = kEchoBytes);

}  // namespace spb::app
