// spb plot: pictures of a `spb run --log` file (run_log.hpp). Reads the log line by line,
// writes the data files of the pictures as temporaries (nothing appears unless the whole log
// is valid), then a gnuplot script, and runs gnuplot on it.

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/SVD>

#include "spb/atomic_output_file.hpp"
#include "spb/commands.hpp"
#include "spb/gnuplot.hpp"
#include "spb/lwa4d.hpp"
#include "spb/printable.hpp"
#include "spb/run_log.hpp"
#include "spb/strict_number.hpp"
#include "spb/tasks.hpp"
#include "spb/workspace_controller.hpp"

namespace spb::app {
namespace {

constexpr const char* kPlotHelp = R"(usage: spb plot LOG --out DIR [--task NAME | --waypoints FILE] [--profile P]

Turns the per-cycle log of `spb run --log LOG` into pictures (PNG, drawn by gnuplot) in DIR:
  path_3d.png               the flange path in space, reference (line) and actual (dots, from
                            the measured joint angles), with small orientation frames (x red,
                            y green, z blue) at the waypoints of --task / --waypoints, else at
                            nine equal steps of the run
  position.png              flange x, y, z against time: reference lines, actual dots
  tracking_error.png        position and orientation error in two panels
  joint_positions.png       each joint's measured angle within its limits (dashed)
  joint_velocity_share.png  each joint's velocity command as a share of its limit (%)
  singular_value.png        the smallest singular value of the Jacobian at the measured angles
  speed_factor.png          the speed factor and the joint that limits it
  jitter_histogram.png      how late each cycle started after its release (log-scale counts)
  execution_time.png        the tracking cycle's execution time per cycle, with p50, p99, max
Units follow the values (m or mm, rad or mrad, s or ms, us). The data files next to them
(path.csv, joints.csv, frames.csv, timing.csv, jitter_histogram.csv) and the script plots.gp
are written even without gnuplot, to render elsewhere (gnuplot plots.gp in DIR). Rows of a
--move-to-start move (execution time 0, no reference) appear in the joint and timing pictures
only. Limits are the LWA4D's (spb/lwa4d.hpp).

Options:
  --out DIR          folder for the pictures and their data (made if missing)
  --task NAME        the built-in task the run followed (screw, fig5), for the waypoint frames
  --waypoints FILE   the waypoint CSV the run followed, for the waypoint frames
  --profile P        blend profile of that task or file: parabolic (default) or c2

Exit status: 0 pictures drawn, 1 gnuplot missing or failing, or an output that cannot be
written (one line on stderr; the data files are kept), 2 invalid input or usage: a missing or
malformed log is one line "LOG:LINE: what is wrong" and nothing is written.
)";

// The files spb plot writes in DIR.
constexpr const char* kDataFiles[] = {"path.csv", "joints.csv", "frames.csv", "timing.csv", "jitter_histogram.csv",
                                      "plots.gp"};
constexpr const char* kPathPictures[] = {"path_3d.png", "position.png", "tracking_error.png"};
constexpr const char* kPictures[] = {"joint_positions.png", "joint_velocity_share.png", "singular_value.png",
                                     "speed_factor.png",    "jitter_histogram.png",     "execution_time.png"};

struct PlotOptions {
  std::string log;
  std::string out;
  std::string task;
  std::string waypoints;
  BlendProfile profile = BlendProfile::Parabolic;
};

int parse_options(int argc, char** argv, PlotOptions& opt) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--help" || a == "-h") {
      std::fputs(kPlotHelp, stdout);
      return 0;
    }
    if ((a == "--out" || a == "--task" || a == "--waypoints") && has_value) {
      std::string& value = a == "--out" ? opt.out : a == "--task" ? opt.task : opt.waypoints;
      value = argv[++i];
      if (value.empty()) {
        std::fprintf(stderr, "spb plot: %s needs a value\n", a.c_str());
        return 2;
      }
    } else if (a == "--profile" && has_value) {
      if (!parse_blend_profile(argv[++i], opt.profile)) {
        std::fprintf(stderr, "spb plot: --profile needs parabolic or c2, got %s\n", in_quotes(argv[i]).c_str());
        return 2;
      }
    } else if (!a.empty() && a[0] != '-' && opt.log.empty()) {
      opt.log = a;
    } else {
      std::fprintf(stderr, "spb plot: unexpected argument %s (see spb plot --help)\n", in_quotes(a).c_str());
      return 2;
    }
  }
  if (opt.log.empty() || opt.out.empty()) {
    std::fprintf(stderr, "spb plot: give a run log and --out DIR (see spb plot --help)\n");
    return 2;
  }
  if (!opt.task.empty() && !opt.waypoints.empty()) {
    std::fprintf(stderr, "spb plot: give --task or --waypoints, not both\n");
    return 2;
  }
  for (const auto& list : {std::vector<const char*>(std::begin(kDataFiles), std::end(kDataFiles)),
                           std::vector<const char*>(std::begin(kPathPictures), std::end(kPathPictures)),
                           std::vector<const char*>(std::begin(kPictures), std::end(kPictures))}) {
    for (const char* name : list) {
      const std::string path = opt.out + "/" + name;
      if (same_file(path, opt.log) || (!opt.waypoints.empty() && same_file(path, opt.waypoints))) {
        std::fprintf(stderr, "spb plot: output %s is an input file\n", in_quotes(path, kPathEchoBytes).c_str());
        return 2;
      }
    }
  }
  return -1;
}

// One parsed log line.
struct LogRow {
  std::uint64_t cycle = 0;
  double t = 0.0;
  double jitter_us = 0.0;
  double compute_us = 0.0;
  std::int64_t state = 0;
  Lwa4dVector phi = Lwa4dVector::Zero();
  Lwa4dVector command = Lwa4dVector::Zero();
  Pose<double> reference;
  double position_error = 0.0;
  double orientation_error = 0.0;
  double tau = 0.0;
  double sigma = 0.0;
  std::int64_t limiting_joint = 0;

  // A --move-to-start row: no reference and no execution time recorded.
  [[nodiscard]] bool moving() const {
    return compute_us == 0.0 && reference.x.isZero(0.0) && reference.q.w() == 1.0 && reference.q.vec().isZero(0.0);
  }
};

// Parses `line` into `row`; false with `error` naming the column.
bool parse_row(std::string_view line, LogRow& row, std::string& error) {
  static constexpr const char* kNames[kRunLogColumns] = {
      "cycle", "t",    "jitter_us", "compute_us", "state", "phi1", "phi2",           "phi3",              "phi4",
      "phi5",  "phi6", "phi7",      "cmd1",       "cmd2",  "cmd3", "cmd4",           "cmd5",              "cmd6",
      "cmd7",  "x",    "y",         "z",          "qw",    "qx",   "qy",             "qz",                "position_error",
      "orientation_error", "tau", "sigma", "limiting_joint"};
  std::string_view cells[kRunLogColumns];
  std::size_t n = 0;
  std::size_t begin = 0;
  while (true) {
    const std::size_t comma = line.find(',', begin);
    const std::size_t end = comma == std::string_view::npos ? line.size() : comma;
    if (n < kRunLogColumns) cells[n] = line.substr(begin, end - begin);
    ++n;
    if (comma == std::string_view::npos) break;
    begin = comma + 1;
  }
  if (n != kRunLogColumns) {
    error = std::to_string(n) + " columns, a run log line has " + std::to_string(kRunLogColumns);
    return false;
  }
  double v[kRunLogColumns] = {};
  for (std::size_t c = 0; c < kRunLogColumns; ++c) {
    if (c == 0) {
      if (!parse_unsigned(cells[0], row.cycle)) {
        error = "column 'cycle': " + in_quotes(cells[0]) + " is not a cycle number";
        return false;
      }
      continue;
    }
    if (c == 4 || c == 30) {
      std::int64_t k = 0;
      if (!parse_integer(cells[c], 0, c == 4 ? 3 : kLwa4dDofs, k)) {
        error = std::string("column '") + kNames[c] + "': " + in_quotes(cells[c]) + " is not " +
                (c == 4 ? "a tracking state 0-3" : "a joint number 0-7");
        return false;
      }
      (c == 4 ? row.state : row.limiting_joint) = k;
      continue;
    }
    if (parse_decimal(cells[c], v[c]) != NumberStatus::Ok) {
      error = std::string("column '") + kNames[c] + "': " + in_quotes(cells[c]) + " is not a finite number";
      return false;
    }
  }
  row.t = v[1];
  row.jitter_us = v[2];
  row.compute_us = v[3];
  for (int i = 0; i < kLwa4dDofs; ++i) {
    row.phi(i) = v[5 + i];
    row.command(i) = v[12 + i];
  }
  row.reference.x = Eigen::Vector3d(v[19], v[20], v[21]);
  row.reference.q = Eigen::Quaterniond(v[22], v[23], v[24], v[25]);
  row.position_error = v[26];
  row.orientation_error = v[27];
  row.tau = v[28];
  row.sigma = v[29];
  return true;
}

// p-quantile of `values` (reordered).
double quantile(std::vector<double>& values, double p) {
  if (values.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(std::min(p * static_cast<double>(values.size()), static_cast<double>(values.size() - 1)));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

// Bin width (us) of 1, 2 or 5 times a power of ten giving at most 150 bins over `span` (us).
double histogram_bin(double span) {
  double width = 0.001;  // the log's resolution (1 ns)
  for (int k = 0; span / width > 150.0; ++k) width *= k % 3 == 1 ? 2.5 : 2.0;
  return width;
}

// Removes the output folder at the end unless kept, when this run made it and it is empty
// (after the outputs' temporaries are gone: declare it before them).
struct MadeFolder {
  std::string path;
  bool keep = false;
  ~MadeFolder() {
    std::error_code ec;
    if (!keep && !path.empty() && std::filesystem::is_empty(path, ec)) std::filesystem::remove(path, ec);
  }
};

struct Outputs {
  AtomicOutputFile path;
  AtomicOutputFile joints;
  AtomicOutputFile frames;
  AtomicOutputFile timing;
  AtomicOutputFile histogram;
  AtomicOutputFile script;
};

}  // namespace

int plot_main(int argc, char** argv) {
  AtomicOutputFile::remove_temporaries_on_signals();
  PlotOptions opt;
  if (const int status = parse_options(argc, argv, opt); status >= 0) return status;
  const std::string log_name = printable(opt.log, kPathEchoBytes);
  std::ifstream in(opt.log, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "%s: cannot read the run log: %s\n", log_name.c_str(), std::strerror(errno));
    return 2;
  }
  auto trajectory = std::make_unique<TaskTrajectory>();
  const bool have_waypoints = !opt.task.empty() || !opt.waypoints.empty();
  if (have_waypoints) {
    if (const int status = load_task_or_file("plot", opt.task, opt.waypoints, *trajectory, opt.profile); status >= 0) {
      return status;
    }
  }
  std::string line;
  if (!std::getline(in, line) || line + "\n" != kRunLogHeader) {
    std::fprintf(stderr, "%s:1: not a spb run --log file (its header is cycle,t,jitter_us,...,limiting_joint)\n",
                 log_name.c_str());
    return 2;
  }
  MadeFolder made;
  std::error_code ec;
  if (!std::filesystem::exists(opt.out, ec)) made.path = opt.out;
  Outputs out;
  std::filesystem::create_directories(opt.out, ec);
  if (ec) {
    std::fprintf(stderr, "spb plot: cannot make the folder %s: %s\n", in_quotes(opt.out, kPathEchoBytes).c_str(),
                 ec.message().c_str());
    return 1;
  }
  std::string error;
  const std::string dir = opt.out + "/";
  if (!out.path.open(dir + "path.csv", error) || !out.joints.open(dir + "joints.csv", error) ||
      !out.frames.open(dir + "frames.csv", error) || !out.timing.open(dir + "timing.csv", error) ||
      !out.histogram.open(dir + "jitter_histogram.csv", error) || !out.script.open(dir + "plots.gp", error)) {
    std::fprintf(stderr, "spb plot: %s\n", error.c_str());
    return 1;
  }
  std::fputs("t,tau,ref_x,ref_y,ref_z,x,y,z,position_error,orientation_error\n", out.path.file());
  std::fputs("t,phi1,phi2,phi3,phi4,phi5,phi6,phi7,cmd1,cmd2,cmd3,cmd4,cmd5,cmd6,cmd7,sigma,limiting_joint,"
             "min_singular\n", out.joints.file());
  std::fputs("t,jitter_us,compute_us\n", out.timing.file());

  const auto chain = lwa4d_chain<double>();
  const auto limits = lwa4d_limits<double>();
  std::vector<double> jitter;
  std::vector<double> compute;
  std::vector<Pose<double>> sampled;  // reference poses every kSampleStep path rows
  constexpr long kSampleStep = 50;
  long rows = 0;
  bool limited = false;  // a joint limited the speed factor in some cycle
  long path_rows = 0;
  double t_first = 0.0;
  double t_last = 0.0;
  double max_position_error = 0.0;
  double max_orientation_error = 0.0;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300);
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-1e300);
  std::uint64_t last_cycle = 0;
  for (long number = 2; std::getline(in, line); ++number) {
    LogRow r;
    if (in.eof()) {
      std::fprintf(stderr, "%s:%ld: the line is cut off (no end of line): the log is incomplete\n", log_name.c_str(), number);
      return 2;
    }
    if (!parse_row(line, r, error)) {
      std::fprintf(stderr, "%s:%ld: %s\n", log_name.c_str(), number, error.c_str());
      return 2;
    }
    if (rows > 0 && (r.cycle <= last_cycle || r.t < t_last)) {
      std::fprintf(stderr, "%s:%ld: cycle %llu does not follow cycle %llu\n", log_name.c_str(), number,
                   static_cast<unsigned long long>(r.cycle), static_cast<unsigned long long>(last_cycle));
      return 2;
    }
    if (std::abs(r.reference.q.norm() - 1.0) > 1e-6) {
      std::fprintf(stderr, "%s:%ld: the reference orientation qw,qx,qy,qz is not a unit quaternion\n", log_name.c_str(),
                   number);
      return 2;
    }
    last_cycle = r.cycle;
    if (rows == 0) t_first = r.t;
    t_last = r.t;
    ++rows;
    limited = limited || r.limiting_joint > 0;
    jitter.push_back(r.jitter_us);
    const bool moving = r.moving();
    std::fprintf(out.timing.file(), "%.6f,%.3f,", r.t, r.jitter_us);
    if (!moving) {
      std::fprintf(out.timing.file(), "%.3f", r.compute_us);
      compute.push_back(r.compute_us);
    }
    std::fputc('\n', out.timing.file());
    const Eigen::Matrix<double, 6, kLwa4dDofs> j = chain.jacobian(r.phi);
    const double s = Eigen::JacobiSVD<Eigen::Matrix<double, 6, kLwa4dDofs>>(j).singularValues()(5);
    std::fprintf(out.joints.file(), "%.6f", r.t);
    for (int i = 0; i < kLwa4dDofs; ++i) std::fprintf(out.joints.file(), ",%.9g", r.phi(i));
    for (int i = 0; i < kLwa4dDofs; ++i) std::fprintf(out.joints.file(), ",%.9g", r.command(i));
    std::fprintf(out.joints.file(), ",%.9g,%lld,%.6g\n", r.sigma, static_cast<long long>(r.limiting_joint), s);
    if (moving) continue;
    const Pose<double> actual = chain.forward_kinematics(r.phi);
    std::fprintf(out.path.file(), "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", r.t, r.tau, r.reference.x.x(),
                 r.reference.x.y(), r.reference.x.z(), actual.x.x(), actual.x.y(), actual.x.z(), r.position_error,
                 r.orientation_error);
    if (path_rows % kSampleStep == 0) sampled.push_back(r.reference);
    ++path_rows;
    max_position_error = std::max(max_position_error, r.position_error);
    max_orientation_error = std::max(max_orientation_error, r.orientation_error);
    lo = lo.cwiseMin(r.reference.x).cwiseMin(actual.x);
    hi = hi.cwiseMax(r.reference.x).cwiseMax(actual.x);
  }
  if (in.bad()) {
    std::fprintf(stderr, "%s: read error\n", log_name.c_str());
    return 2;
  }
  if (rows == 0) {
    std::fprintf(stderr, "%s:2: the log has no cycles\n", log_name.c_str());
    return 2;
  }

  // Frames at the waypoints, else at nine equal steps of the run on the path.
  std::vector<Pose<double>> frames;
  std::string frames_note;
  if (have_waypoints) {
    frames = waypoint_poses(*trajectory, lo, hi);
    frames_note = "at the waypoints (numbered)";
  } else if (!sampled.empty()) {
    for (int k = 0; k <= 8; ++k) frames.push_back(sampled[static_cast<std::size_t>(k) * (sampled.size() - 1) / 8]);
    frames_note = "at nine equal steps of the run";
  }
  write_frames(out.frames.file(), frames, lo, hi);

  // The jitter histogram: every bin from the smallest to the largest value, empty ones too.
  const auto [min_it, max_it] = std::minmax_element(jitter.begin(), jitter.end());
  const double j_min = *min_it;
  const double j_max = *max_it;
  const double width = histogram_bin(j_max - j_min);
  const double first_bin = std::floor(j_min / width) * width;
  const auto bins = static_cast<std::size_t>(std::floor((j_max - first_bin) / width)) + 1;
  std::vector<long> counts(bins, 0);
  for (const double v : jitter) {
    counts[std::min(bins - 1, static_cast<std::size_t>(std::max(0.0, std::floor((v - first_bin) / width))))] += 1;
  }
  std::fputs("from_us,to_us,count\n", out.histogram.file());
  for (std::size_t b = 0; b < bins; ++b) {
    std::fprintf(out.histogram.file(), "%.6g,%.6g,%ld\n", first_bin + width * static_cast<double>(b),
                 first_bin + width * static_cast<double>(b + 1), counts[b]);
  }

  // The script.
  std::FILE* gp = out.script.file();
  Figure f;
  f.gp = gp;
  f.name = gnuplot_text(std::filesystem::path(opt.log).filename().string());
  f.time = unit_for(Quantity::Time, std::max(std::abs(t_first), std::abs(t_last)));
  std::fprintf(gp, "# spb plot %s: gnuplot plots.gp in this folder draws the pictures\n", f.name.c_str());
  const DataColumns path{"path.csv", 1, static_cast<int>(std::max(1L, path_rows / 150))};
  const DataColumns joints{"joints.csv", 1, 1};
  if (path_rows > 0) {
    const AxisUnit length = unit_for(Quantity::Length, std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff()));
    plot_path_3d(f, path, 3, 6, "frames.csv", length, frames_note, lo, hi);
    plot_position_tracking(f, path, 3, 6, length);
    plot_tracking_error(f, path, 9, 10, unit_for(Quantity::Length, max_position_error),
                        unit_for(Quantity::Angle, max_orientation_error));
  }
  plot_joint_positions(f, joints, 2, limits);
  double factor[kLwa4dDofs];
  for (int i = 0; i < kLwa4dDofs; ++i) factor[i] = 100.0 / limits.velocity(i);
  plot_joint_share(f, joints, "joint_velocity_share.png", 9, factor, true, "velocity",
                   "joint velocity commands as a share of their limits");
  plot_singular_value(f, joints, 18, WorkspaceControllerConfig<double>{}.s_min);
  plot_speed_factor(f, joints, 16, limited ? 17 : 0, limited ? "" : " (no joint limited it)");

  const double p50 = quantile(jitter, 0.5);
  const double p99 = quantile(jitter, 0.99);
  const AxisUnit jitter_unit = unit_for(Quantity::Time, std::max(std::abs(j_min), std::abs(j_max)) * 1e-6);
  const double js = jitter_unit.scale * 1e-6;
  begin_figure(f, "jitter_histogram.png", 1000, 600);
  std::fprintf(gp,
               "set title '%s: release jitter of %ld cycles (p50 %.1f µs, p99 %.1f µs, max %.1f µs)'\n"
               "set xlabel 'start of the cycle after its release (%s)'\nset ylabel 'cycles'\nset logscale y\n"
               "set xrange [%.9g:%.9g]\nset yrange [0.8:*]\nset style fill solid 0.6 border lc rgb '#1f77b4'\nunset key\n"
               "plot 'jitter_histogram.csv' skip 1 u (($1+$2)/2*%.17g):($3 > 0 ? $3 : 1/0):(($2-$1)*%.17g) w boxes "
               "lc rgb '#1f77b4'\n",
               f.name.c_str(), rows, p50, p99, j_max, jitter_unit.name, first_bin * js,
               (first_bin + width * static_cast<double>(bins)) * js, js, js);
  if (!compute.empty()) {
    const double c50 = quantile(compute, 0.5);
    const double c99 = quantile(compute, 0.99);
    const double c_max = *std::max_element(compute.begin(), compute.end());
    begin_figure(f, "execution_time.png", 1000, 600);
    std::fprintf(gp, "set title '%s: execution time of the tracking cycle per cycle'\nset ylabel 'execution time (µs)'\n"
                 "set yrange [0:*]\n", f.name.c_str());
    std::fprintf(gp, "set xlabel '%s (%s)'\nset xrange [%.9g:%.9g]\n", f.time_label.c_str(), f.time.name,
                 t_first * f.time.scale, t_last * f.time.scale);
    std::fprintf(gp,
                 "plot 'timing.csv' skip 1 u ($1*%.17g):3 w p pt 7 ps 0.3 lc rgb '#1f77b4' t 'one cycle', "
                 "%.6g w l lw 2 lc rgb '#2ca02c' t 'p50 %.1f µs', %.6g w l dt 2 lw 2 lc rgb '#ff7f0e' t 'p99 %.1f µs', "
                 "%.6g w l dt 3 lw 2 lc rgb '#d62728' t 'max %.1f µs'\n",
                 f.time.scale, c50, c50, c99, c99, c_max, c_max);
  }
  for (AtomicOutputFile* file : {&out.path, &out.joints, &out.frames, &out.timing, &out.histogram, &out.script}) {
    if (!file->commit(error)) {
      std::fprintf(stderr, "spb plot: %s\n", error.c_str());
      return 1;
    }
  }
  made.keep = true;
  const std::string shown = printable(opt.out, kPathEchoBytes);
  std::printf("spb plot: %s, %ld cycles (%ld on the path), %.3f s\n", log_name.c_str(), rows, path_rows, t_last - t_first);
  std::printf("  wrote                %s/{path,joints,frames,timing,jitter_histogram}.csv, %s/plots.gp\n", shown.c_str(),
              shown.c_str());
  // Pictures of an earlier plot into this folder would not match the new data.
  for (const char* png : kPathPictures) std::filesystem::remove(dir + png, ec);
  for (const char* png : kPictures) std::filesystem::remove(dir + png, ec);
  if (!render("plot", opt.out, "plots.gp")) return 1;
  if (path_rows > 0) {
    for (const char* png : kPathPictures) std::printf("  picture              %s/%s\n", shown.c_str(), png);
  }
  for (const char* png : kPictures) {
    if (compute.empty() && std::string_view(png) == "execution_time.png") continue;
    std::printf("  picture              %s/%s\n", shown.c_str(), png);
  }
  return 0;
}

}  // namespace spb::app
