// spb plot on real run logs: a short `spb run --drives sim --log` of the screw task (and one with
// --move-to-start) becomes the documented PNG files (valid PNG headers, not empty) and data
// files that hold what the log holds: one row per logged cycle, a jitter histogram whose counts
// add up to the cycles, a path that starts on the first waypoint, orientation frames of the
// stated length with orthogonal axes. A missing, truncated or garbled log is one line
// "LOG:LINE: ...", exit 2, and nothing in the output folder; a quoted log name never runs as
// gnuplot code; without gnuplot the data files and the script are written and the error names
// the fix.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "run_command.hpp"

namespace {

using spb::test::gnuplot_available;
using spb::test::lines;
using spb::test::numbers;
using spb::test::read_file;
using spb::test::run_command;
using spb::test::shell_quoted;
using spb::test::spb_program;
using spb::test::write_file;


constexpr const char* kPictures[] = {"path_3d.png",         "position.png",       "tracking_error.png",
                                     "joint_positions.png", "joint_velocity_share.png", "singular_value.png",
                                     "speed_factor.png",    "jitter_histogram.png", "execution_time.png"};
constexpr const char* kDataFiles[] = {"path.csv", "joints.csv", "frames.csv", "timing.csv", "jitter_histogram.csv",
                                      "plots.gp"};

// A short real run of the screw task over the simulated drives; returns the log's path.
std::string run_log(const std::string& dir, const std::string& extra = "") {
  const std::string log = dir + "/run.csv";
  const auto r = run_command(spb_program() + " run --task screw --drives sim --duration 1.5 --late-cycles 1000 "
                             "--max-error 0.05,0.5 --rt " + extra + " --log " + shell_quoted(log));
  EXPECT_EQ(r.exit_status, 0) << r.out << r.err;
  return log;
}

// The data rows of a CSV file (header dropped), as numbers.
std::vector<std::vector<double>> rows_of(const std::string& path) {
  std::vector<std::vector<double>> rows;
  const auto text = lines(read_file(path));
  for (std::size_t k = 1; k < text.size(); ++k) rows.push_back(numbers(text[k]));
  return rows;
}

void expect_png(const std::string& path) {
  const std::string png = read_file(path);
  EXPECT_GT(png.size(), 2000u) << path;
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << path;
}

// One line on stderr with `fragment`, exit `status`, nothing on stdout.
void expect_one_line(const spb::test::CommandResult& r, int status, const std::string& fragment) {
  EXPECT_EQ(r.exit_status, status) << r.out << r.err;
  const auto err = lines(r.err);
  ASSERT_EQ(err.size(), 1u) << r.err;
  EXPECT_NE(err[0].find(fragment), std::string::npos) << err[0];
}

TEST(Plot, RunLogBecomesPicturesAndDataThatMatchTheLog) {
  const std::string dir = spb::test::scratch_dir("plot_run");
  const std::string log = run_log(dir);
  const auto log_rows = rows_of(log);
  ASSERT_GT(log_rows.size(), 1000u);
  const std::string out = dir + "/pictures";
  const auto r = run_command(spb_program() + " plot " + shell_quoted(log) + " --out " + shell_quoted(out) + " --task screw");
  if (gnuplot_available()) {
    ASSERT_EQ(r.exit_status, 0) << r.out << r.err;
    EXPECT_TRUE(r.err.empty()) << r.err;
    for (const char* png : kPictures) expect_png(out + "/" + png);
  } else {
    expect_one_line(r, 1, "apt-get install gnuplot-nox");
  }
  for (const char* name : kDataFiles) EXPECT_TRUE(std::filesystem::exists(out + "/" + name)) << name;

  // One row per logged cycle in the joint and timing files, and on the path (no move here).
  const auto joints = rows_of(out + "/joints.csv");
  const auto timing = rows_of(out + "/timing.csv");
  const auto path = rows_of(out + "/path.csv");
  ASSERT_EQ(joints.size(), log_rows.size());
  ASSERT_EQ(timing.size(), log_rows.size());
  ASSERT_EQ(path.size(), log_rows.size());
  for (std::size_t k = 0; k < log_rows.size(); ++k) {
    ASSERT_EQ(joints[k].size(), 18u);
    EXPECT_DOUBLE_EQ(joints[k][0], log_rows[k][1]);
    for (std::size_t i = 0; i < 7; ++i) EXPECT_NEAR(joints[k][1 + i], log_rows[k][5 + i], 1e-12);
    EXPECT_GT(joints[k][17], 0.0) << "smallest singular value, row " << k;
    EXPECT_NEAR(timing[k][1], log_rows[k][2], 1e-9) << "jitter, row " << k;
  }
  // The jitter histogram: contiguous bins from the smallest to the largest logged value whose
  // counts add up to the cycles.
  double lo = 1e300;
  double hi = -1e300;
  for (const auto& row : log_rows) {
    lo = std::min(lo, row[2]);
    hi = std::max(hi, row[2]);
  }
  const auto bins = rows_of(out + "/jitter_histogram.csv");
  ASSERT_FALSE(bins.empty());
  double sum = 0;
  for (std::size_t b = 0; b < bins.size(); ++b) {
    ASSERT_EQ(bins[b].size(), 3u);
    EXPECT_LT(bins[b][0], bins[b][1]);
    if (b > 0) {
      EXPECT_NEAR(bins[b][0], bins[b - 1][1], 1e-6 * std::abs(bins[b][0]) + 1e-9);
    }
    sum += bins[b][2];
  }
  EXPECT_EQ(sum, static_cast<double>(log_rows.size()));
  EXPECT_LE(bins.front()[0], lo);
  EXPECT_GT(bins.front()[2], 0.0);
  EXPECT_GE(bins.back()[1], hi);
  EXPECT_GT(bins.back()[2], 0.0);
  EXPECT_LE(bins.size(), 151u);
  // The path starts on the first waypoint: the log's first reference, the first frame (the
  // task's waypoint 1) and the measured flange (it starts there) all agree.
  const auto frames = rows_of(out + "/frames.csv");
  ASSERT_EQ(frames.size(), 8u) << "the screw task's waypoints";
  for (std::size_t a = 0; a < 3; ++a) {
    EXPECT_NEAR(path[0][2 + a], log_rows[0][19 + a], 1e-9);
    EXPECT_NEAR(frames[0][a], log_rows[0][19 + a], 1e-7);
    EXPECT_NEAR(path[0][5 + a], path[0][2 + a], 1e-3) << "actual flange at the start";
  }
  // Every frame: three orthogonal axes of one length.
  const double length = std::sqrt(frames[0][3] * frames[0][3] + frames[0][4] * frames[0][4] + frames[0][5] * frames[0][5]);
  EXPECT_GT(length, 0.004);
  for (const auto& f : frames) {
    ASSERT_EQ(f.size(), 12u);
    for (std::size_t a = 0; a < 3; ++a) {
      for (std::size_t b = 0; b < 3; ++b) {
        double dot = 0;
        for (std::size_t c = 0; c < 3; ++c) dot += f[3 + 3 * a + c] * f[3 + 3 * b + c];
        EXPECT_NEAR(dot, a == b ? length * length : 0.0, 1e-9);
      }
    }
  }
  // The script draws each picture it names, and only from files in its folder.
  const std::string script = read_file(out + "/plots.gp");
  for (const char* png : kPictures) EXPECT_NE(script.find(std::string("set output '") + png + "'"), std::string::npos) << png;
  EXPECT_EQ(script.find(dir), std::string::npos);
}

TEST(Plot, MoveToStartRowsStayOffThePath) {
  const std::string dir = spb::test::scratch_dir("plot_move");
  const auto start = run_command(spb_program() + " run --task screw --print-start");
  ASSERT_EQ(start.exit_status, 0) << start.err;
  std::vector<double> deg = numbers(lines(start.out)[0]);
  ASSERT_EQ(deg.size(), 7u);
  deg[0] += 4.0;
  std::string from;
  for (double d : deg) {
    if (!from.empty()) from += ',';
    from += std::to_string(d);
  }
  const std::string log = run_log(dir, "--move-to-start --from-deg " + from);
  const auto log_rows = rows_of(log);
  std::size_t moving = 0;
  while (moving < log_rows.size() && log_rows[moving][3] == 0.0 && log_rows[moving][19] == 0.0) ++moving;
  ASSERT_GT(moving, 10u) << "the move's rows come first";
  const std::string out = dir + "/pictures";
  const auto r = run_command(spb_program() + " plot " + shell_quoted(log) + " --out " + shell_quoted(out));
  EXPECT_EQ(r.exit_status, gnuplot_available() ? 0 : 1) << r.out << r.err;
  const auto path = rows_of(out + "/path.csv");
  EXPECT_EQ(rows_of(out + "/joints.csv").size(), log_rows.size());
  ASSERT_EQ(path.size(), log_rows.size() - moving);
  for (std::size_t a = 0; a < 3; ++a) EXPECT_NEAR(path[0][2 + a], log_rows[moving][19 + a], 1e-9);
  // Execution time only where the tracking cycle ran: the move's rows have none.
  const auto timing = lines(read_file(out + "/timing.csv"));
  ASSERT_EQ(timing.size(), log_rows.size() + 1);
  EXPECT_EQ(numbers(timing[1]).size(), 2u) << timing[1];
  EXPECT_EQ(numbers(timing.back()).size(), 3u) << timing.back();
  // Without --task: nine frames along the run.
  EXPECT_EQ(rows_of(out + "/frames.csv").size(), 9u);
  // A log with no cycle on the path (only the move) draws no path pictures, and those of an
  // earlier plot into the folder are gone rather than left to contradict the data.
  std::string move_only;
  const auto text = lines(read_file(log));
  for (std::size_t k = 0; k <= moving; ++k) move_only += text[k] + "\n";
  write_file(dir + "/move.csv", move_only);
  const auto m = run_command(spb_program() + " plot " + shell_quoted(dir + "/move.csv") + " --out " + shell_quoted(out));
  EXPECT_EQ(m.exit_status, gnuplot_available() ? 0 : 1) << m.out << m.err;
  EXPECT_EQ(rows_of(out + "/path.csv").size(), 0u);
  EXPECT_EQ(rows_of(out + "/joints.csv").size(), moving);
  EXPECT_FALSE(std::filesystem::exists(out + "/path_3d.png"));
  EXPECT_FALSE(std::filesystem::exists(out + "/execution_time.png"));
  if (gnuplot_available()) expect_png(out + "/joint_positions.png");
}

TEST(Plot, BadLogsAreOneLineWithTheirLineAndWriteNothing) {
  const std::string dir = spb::test::scratch_dir("plot_bad");
  const std::string log = run_log(dir);
  const auto text = lines(read_file(log));
  ASSERT_GT(text.size(), 20u);
  const auto plot = [&](const std::string& input) {
    return run_command(spb_program() + " plot " + shell_quoted(input) + " --out " + shell_quoted(dir + "/out"));
  };
  const auto nothing_written = [&](const std::string& what) {
    EXPECT_FALSE(std::filesystem::exists(dir + "/out")) << what;
  };
  expect_one_line(plot(dir + "/missing.csv"), 2, "missing.csv: cannot read");
  nothing_written("missing");
  // Cut in the middle of line 11 (a run killed while writing).
  std::string cut;
  for (std::size_t k = 0; k < 10; ++k) cut += text[k] + "\n";
  cut += text[10].substr(0, text[10].size() / 2);
  write_file(dir + "/cut.csv", cut);
  expect_one_line(plot(dir + "/cut.csv"), 2, "cut.csv:11: ");
  nothing_written("cut");
  // Line 7 cut short but ended: too few columns.
  std::string short_line;
  for (std::size_t k = 0; k < 12; ++k) short_line += (k == 6 ? text[k].substr(0, text[k].size() / 2) : text[k]) + "\n";
  write_file(dir + "/short.csv", short_line);
  expect_one_line(plot(dir + "/short.csv"), 2, "short.csv:7: ");
  nothing_written("short");
  // A garbled number, a nan and a cycle that goes back.
  for (const auto& [cell, fragment] : {std::pair<std::string, std::string>{"4x.5", "column 'jitter_us'"},
                                       {"nan", "column 'jitter_us'"}}) {
    std::string bad;
    for (std::size_t k = 0; k < 12; ++k) {
      std::string l = text[k];
      if (k == 9) {
        const auto a = l.find(',', l.find(',') + 1);
        l = l.substr(0, a + 1) + cell + l.substr(l.find(',', a + 1));
      }
      bad += l + "\n";
    }
    write_file(dir + "/bad.csv", bad);
    expect_one_line(plot(dir + "/bad.csv"), 2, "bad.csv:10: " + fragment);
    nothing_written(cell);
  }
  std::string back;
  for (std::size_t k = 0; k < 12; ++k) back += text[k == 8 ? 2 : k] + "\n";
  write_file(dir + "/back.csv", back);
  expect_one_line(plot(dir + "/back.csv"), 2, "back.csv:9: ");
  write_file(dir + "/header.csv", "t,x\n1,2\n");
  expect_one_line(plot(dir + "/header.csv"), 2, "header.csv:1: ");
  write_file(dir + "/empty.csv", text[0] + "\n");
  expect_one_line(plot(dir + "/empty.csv"), 2, "empty.csv:2: ");
  nothing_written("header, empty");
  // An existing folder keeps what it had.
  std::filesystem::create_directories(dir + "/out");
  write_file(dir + "/out/path.csv", "old\n");
  expect_one_line(plot(dir + "/cut.csv"), 2, "cut.csv:11: ");
  EXPECT_EQ(read_file(dir + "/out/path.csv"), "old\n");
  // A log name with quotes reaches gnuplot as text, never as code.
  if (gnuplot_available()) {
    const std::string name = "x'; system \"touch pwned\"; print '.csv";
    std::filesystem::copy_file(log, dir + "/" + name);
    const auto quoted = run_command("cd " + shell_quoted(dir) + " && " + spb_program() + " plot " + shell_quoted(name) +
                                    " --out quoted");
    EXPECT_EQ(quoted.exit_status, 0) << quoted.err;
    EXPECT_TRUE(std::filesystem::exists(dir + "/quoted/path_3d.png"));
    EXPECT_FALSE(std::filesystem::exists(dir + "/quoted/pwned"));
    EXPECT_FALSE(std::filesystem::exists(dir + "/pwned"));
  }
  // Usage.
  expect_one_line(run_command(spb_program() + " plot " + shell_quoted(log)), 2, "--out");
  expect_one_line(run_command(spb_program() + " plot " + shell_quoted(log) + " --out " + shell_quoted(dir + "/o") +
                              " --task nosuch"), 2, "nosuch");
}

TEST(Plot, WithoutGnuplotTheDataAndScriptAreWrittenAndTheErrorNamesTheFix) {
  const std::string dir = spb::test::scratch_dir("plot_nognuplot");
  const std::string log = run_log(dir);
  const auto r = run_command("PATH=/nonexistent " + spb_program() + " plot " + shell_quoted(log) + " --out " +
                             shell_quoted(dir + "/out"));
  expect_one_line(r, 1, "apt-get install gnuplot-nox");
  for (const char* name : kDataFiles) EXPECT_GT(read_file(dir + "/out/" + name).size(), 10u) << name;
  for (const char* png : kPictures) EXPECT_FALSE(std::filesystem::exists(dir + "/out/" + png)) << png;
  // A gnuplot that fails is an error too, not a silent success.
  std::filesystem::create_directories(dir + "/bin");
  write_file(dir + "/bin/gnuplot", "#!/bin/sh\nexit 3\n");
  std::filesystem::permissions(dir + "/bin/gnuplot", std::filesystem::perms(0755));
  const auto failing = run_command("PATH=" + shell_quoted(dir + "/bin") + ":\"$PATH\" " + spb_program() + " plot " +
                                   shell_quoted(log) + " --out " + shell_quoted(dir + "/out2"));
  expect_one_line(failing, 1, "gnuplot failed");
}

}  // namespace
