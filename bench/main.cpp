// spb_bench: the microbenchmarks of the paper's Table I, spb next to its peers.
//
//   spb_bench [Google Benchmark flags]          every row with Google Benchmark's own output
//   spb_bench --list                            row ids, one per line
//   spb_bench --case ID --calls N               prepares row ID and evaluates it N times
//                                               (the callgrind runner: two run lengths)
//   spb_bench --check                           runs every row once around its inputs and
//                                               checks results and zero allocations (ctest)
//   spb_bench --table [--instructions FILE] [Google Benchmark flags]
//                                               times every row and prints the Markdown table
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "harness.hpp"
#include "scenario.hpp"

namespace spb::bench {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// The cost of the harness itself: cycling through 1000 prepared inputs and keeping the
/// result, with no work; included in every other row's figures.
std::unique_ptr<Runner> make_overhead() {
  struct State {
    std::vector<double> t = spread(0.0, 1.0);
    std::size_t i = 0;
  };
  auto eval = [s = State{}]() mutable {
    const double t = s.t[s.i];
    s.i = s.i + 1 == s.t.size() ? 0 : s.i + 1;
    return t;
  };
  auto verify = [](double t) { return t > 0.0 && t < 1.0 ? std::string() : std::string("bad input"); };
  return make_runner(eval, verify);
}

/// Every row: spb's first, then the peers, each section in display order.
std::vector<Case> all_cases() {
  std::vector<Case> cases;
  cases.push_back({"harness.overhead", Section::Evaluation,
                   "harness overhead (next input, keep result; included in every row)", "", true,
                   kPeriod, "", 0, make_overhead});
  add_spb_trajectory_cases(cases);
  add_spb_stream_cases(cases);
  add_spb_control_cases(cases);
  add_peer_eigen_cases(cases);
#ifdef SPB_BENCH_HAVE_KDL
  add_peer_kdl_cases(cases);
#endif
  std::stable_sort(cases.begin(), cases.end(),
                   [](const Case& a, const Case& b) { return a.section < b.section; });
  return cases;
}

const Case* find(const std::vector<Case>& cases, const std::string& id) {
  for (const Case& c : cases)
    if (c.id == id) return &c;
  return nullptr;
}

/// Allocations per call over one full period of inputs, after one warm-up period.
double allocations_per_call(Runner& runner, std::size_t period) {
  const std::size_t calls = std::max<std::size_t>(period, 16);
  runner.run(calls);
  const spb::test::AllocationCounter counter;
  runner.run(calls);
  return static_cast<double>(counter.count()) / static_cast<double>(calls);
}

int run_calls(const std::vector<Case>& cases, const std::string& id, const char* calls_text) {
  const Case* c = find(cases, id);
  char* end = nullptr;
  const unsigned long long calls = std::strtoull(calls_text, &end, 10);
  if (c == nullptr || end == calls_text || *end != '\0') {
    std::fprintf(stderr, "spb_bench: unknown case '%s' or bad --calls '%s'\n", id.c_str(),
                 calls_text);
    return 2;
  }
  auto runner = c->make();
  runner->run(static_cast<std::size_t>(calls));
  return 0;
}

int run_check(const std::vector<Case>& cases) {
  int failures = 0;
  for (const Case& c : cases) {
    auto runner = c.make();
    const double allocs = allocations_per_call(*runner, c.period);
    std::string why = runner->check();
    if (why.empty() && c.ours && allocs != 0.0) why = "allocates on the heap";
    std::printf("%-28s %-6s allocs/call %-8.3g %s\n", c.id.c_str(), why.empty() ? "ok" : "FAIL",
                allocs, why.c_str());
    failures += why.empty() ? 0 : 1;
  }
#ifndef SPB_BENCH_HAVE_KDL
  std::printf("note: built without Orocos KDL (Debian liborocos-kdl-dev): no KDL peer rows\n");
#endif
  std::printf("%zu cases, %d failed\n", cases.size(), failures);
  return failures == 0 ? 0 : 1;
}

double percentile(const std::vector<double>& v, double p) {
  std::vector<double> s = v;
  std::sort(s.begin(), s.end());
  if (s.empty()) return 0.0;
  const double pos = p * static_cast<double>(s.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, s.size() - 1);
  return s[lo] + (pos - static_cast<double>(lo)) * (s[hi] - s[lo]);
}
double p10(const std::vector<double>& v) { return percentile(v, 0.10); }
double p90(const std::vector<double>& v) { return percentile(v, 0.90); }

/// Collects the median, p10 and p90 of the per-call CPU time of each row.
class Collector final : public benchmark::BenchmarkReporter {
 public:
  struct Times {
    double median = kNaN, p10 = kNaN, p90 = kNaN;
  };
  bool ReportContext(const Context&) override { return true; }
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      if (r.run_type != Run::RT_Aggregate) continue;
      Times& t = times[r.run_name.function_name];
      const double ns = r.GetAdjustedCPUTime();
      if (r.aggregate_name == "median") t.median = ns;
      if (r.aggregate_name == "p10") t.p10 = ns;
      if (r.aggregate_name == "p90") t.p90 = ns;
      if (r.aggregate_name == "median") std::fprintf(stderr, "  %-28s %10.1f ns\n", r.run_name.function_name.c_str(), ns);
    }
  }
  std::map<std::string, Times> times;
};

struct Row {
  const Case* c = nullptr;
  std::string label;
  double median = kNaN, p10 = kNaN, p90 = kNaN;
  double instructions = kNaN;
  double allocs = kNaN;
};

std::string fixed(double v, int digits) {
  if (std::isnan(v)) return "n/a";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

std::string grouped(double v) {
  if (std::isnan(v)) return "n/a";
  const long long n = std::llround(v);
  const std::string digits = std::to_string(n < 0 ? -n : n);
  std::string s = n < 0 ? "-" : "";
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) s += ',';
    s += digits[i];
  }
  return s;
}

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown CPU";
}

std::string cpu_isa() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("flags", 0) != 0) continue;
    std::string out;
    for (const char* f : {"sse4_2", "avx", "avx2", "fma", "avx512f"})
      if ((" " + line + " ").find(std::string(" ") + f + " ") != std::string::npos)
        out += std::string(out.empty() ? "" : " ") + f;
    return out;
  }
  return "unknown";
}

/// Reads the instruction file the callgrind runner writes: "# note" lines, then
/// "id n1 n2 instructions(n1) instructions(n2)" lines.
std::map<std::string, double> read_instructions(const std::string& path, std::vector<std::string>& notes) {
  std::map<std::string, double> per_call;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    if (line[0] == '#') {
      notes.push_back(line.substr(line.find_first_not_of("# ")));
      continue;
    }
    std::istringstream fields(line);
    std::string id;
    double n1 = 0, n2 = 0, i1 = 0, i2 = 0;
    if (fields >> id >> n1 >> n2 >> i1 >> i2 && n2 > n1) per_call[id] = (i2 - i1) / (n2 - n1);
  }
  return per_call;
}

std::string ratio(const Row& ours, const Row* peer) {
  if (peer == nullptr) return "";
  const std::string name = peer->label.rfind("peer: ", 0) == 0 ? peer->label.substr(6) : peer->label;
  return fixed(ours.instructions / peer->instructions, 3) + " / " +
         fixed(ours.median / peer->median, 3) + " of " + name;
}

int run_table(std::vector<Case>& cases, int argc, char** argv) {
  std::string instruction_file;
  std::vector<char*> args{argv[0]};
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--table") == 0) continue;
    if (std::strcmp(argv[i], "--instructions") == 0 && i + 1 < argc) {
      instruction_file = argv[++i];
      continue;
    }
    args.push_back(argv[i]);
  }
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());

  std::map<std::string, std::unique_ptr<Runner>> runners;
  std::vector<Row> rows;
  for (const Case& c : cases) {
    runners[c.id] = c.make();
    Runner* runner = runners[c.id].get();
    Row row;
    row.c = &c;
    row.label = c.row;
    row.allocs = allocations_per_call(*runner, c.period);
    rows.push_back(row);
    benchmark::RegisterBenchmark(c.id.c_str(),
                                 [runner](benchmark::State& state) {
                                   constexpr benchmark::IterationCount kBatch = 16;
                                   while (state.KeepRunningBatch(kBatch))
                                     runner->run(static_cast<std::size_t>(kBatch));
                                 })
        ->Unit(benchmark::kNanosecond)
        ->ComputeStatistics("p10", p10)
        ->ComputeStatistics("p90", p90);
  }
  Collector collector;
  benchmark::RunSpecifiedBenchmarks(&collector);

  std::vector<std::string> notes;
  const std::map<std::string, double> instructions =
      instruction_file.empty() ? std::map<std::string, double>{} : read_instructions(instruction_file, notes);
  for (Row& r : rows) {
    const auto t = collector.times.find(r.c->id);
    if (t != collector.times.end()) {
      r.median = t->second.median;
      r.p10 = t->second.p10;
      r.p90 = t->second.p90;
    }
    const auto i = instructions.find(r.c->id);
    if (i != instructions.end()) r.instructions = i->second;
  }
  auto row_of = [&](const std::string& id) -> const Row* {
    for (const Row& r : rows)
      if (r.c->id == id) return &r;
    return nullptr;
  };

  const benchmark::CPUInfo& cpu = benchmark::CPUInfo::Get();
  std::printf("# spb microbenchmarks (the paper's Table I and more)\n\n");
  std::printf("- CPU: %s, %d logical CPUs, %.0f MHz; ISA: %s%s\n", cpu_model().c_str(), cpu.num_cpus,
              cpu.cycles_per_second / 1e6, cpu_isa().c_str(),
              cpu.scaling == benchmark::CPUInfo::Scaling::ENABLED ? " (frequency scaling on)" : "");
  std::printf("- Compiler: %s %s; flags: %s (no -march: baseline x86-64); library code adds "
              "-fno-exceptions -fno-rtti -DEIGEN_NO_MALLOC\n",
#if defined(__clang__)
              "clang",
#else
              "g++",
#endif
              __VERSION__, SPB_BENCH_CXX_FLAGS);
  std::printf("- Time: CPU time per call, median and p10-p90 over the repetitions of Google "
              "Benchmark (each repetition a mean over many calls).\n");
  for (const std::string& note : notes) std::printf("- %s\n", note.c_str());
  std::printf("- Ratio: this row / the peer row, instructions / time (below 1: spb is cheaper).\n");
#ifndef SPB_BENCH_HAVE_KDL
  std::printf("- Built without Orocos KDL (Debian liborocos-kdl-dev): no KDL peer rows.\n");
#endif

  const char* titles[] = {"Per-cycle evaluation (1 kHz marching unless noted)", "Generation",
                          "Kinematics and control, LWA4 (7 DOF)"};
  std::vector<Row> slopes;
  for (int section = 0; section < 3; ++section) {
    std::printf("\n### %s\n\n", titles[section]);
    std::printf("| Row | median ns | p10-p90 ns | instructions/call | allocations/call | ratio to peer (instr / time) |\n");
    std::printf("|---|---:|---:|---:|---:|---|\n");
    auto print = [&](const Row& r) {
      const Row* peer = r.c && !r.c->peer.empty() ? row_of(r.c->peer) : nullptr;
      std::printf("| %s | %s | %s-%s | %s | %s | %s |\n", r.label.c_str(), fixed(r.median, 1).c_str(),
                  fixed(r.p10, 1).c_str(), fixed(r.p90, 1).c_str(), grouped(r.instructions).c_str(),
                  fixed(r.allocs, r.allocs == std::floor(r.allocs) ? 0 : 2).c_str(),
                  ratio(r, peer).c_str());
    };
    for (const Row& r : rows)
      if (static_cast<int>(r.c->section) == section) print(r);
    if (section != static_cast<int>(Section::Generation)) continue;
    std::map<std::string, std::pair<const Row*, const Row*>> series;
    for (const Row& r : rows) {
      if (r.c->series.empty()) continue;
      auto& [lo, hi] = series[r.c->series];
      if (lo == nullptr || r.c->waypoints < lo->c->waypoints) lo = &r;
      if (hi == nullptr || r.c->waypoints > hi->c->waypoints) hi = &r;
    }
    for (const auto& [name, ends] : series) {
      const auto [lo, hi] = ends;
      const double dn = hi->c->waypoints - lo->c->waypoints;
      Row s;
      s.label = hi->label.substr(0, hi->label.rfind(", n =")) + ", per waypoint (slope n = " +
                std::to_string(lo->c->waypoints) + " to " + std::to_string(hi->c->waypoints) + ")";
      s.median = (hi->median - lo->median) / dn;
      s.instructions = (hi->instructions - lo->instructions) / dn;
      s.allocs = (hi->allocs - lo->allocs) / dn;
      std::printf("| %s | %s | | %s | %s | |\n", s.label.c_str(), fixed(s.median, 1).c_str(),
                  grouped(s.instructions).c_str(), fixed(s.allocs, 2).c_str());
      slopes.push_back(s);
      slopes.back().label = name;
    }
  }

  std::printf("\n### Targets (issue 4)\n\n");
  auto instr = [&](const std::string& id) {
    const Row* r = row_of(id);
    return r ? r->instructions : kNaN;
  };
  auto slope = [&](const std::string& name) {
    for (const Row& s : slopes)
      if (s.label == name) return s.instructions;
    return kNaN;
  };
  auto target = [](const char* what, double value, double limit) {
    const char* verdict = std::isnan(value) || std::isnan(limit) ? "not measured"
                          : value <= limit                       ? "met"
                                                                 : "MISSED";
    std::printf("- %s: %s instructions, target <= %s: %s", what, grouped(value).c_str(),
                grouped(limit).c_str(), verdict);
    if (!std::isnan(value) && !std::isnan(limit) && value > limit)
      std::printf(" (by %s, %.0f %%)", grouped(value - limit).c_str(), 100.0 * (value - limit) / limit);
    std::printf("\n");
  };
  target("pose+velocity, linear region", instr("spb.pv.linear.d"), 250);
  target("pose+velocity, blend region", instr("spb.pv.blend.d"), 800);
  target("pose+velocity+acceleration, linear, below KDL", instr("spb.pva.linear.d"), instr("kdl.pva.linear"));
  target("pose+velocity+acceleration, blend, below KDL", instr("spb.pva.blend.d"), instr("kdl.pva.blend"));
  target("full control step", instr("spb.step.d"), 12000);
  target("tracking cycle, double", instr("spb.cycle.d"), 15000);
  target("generation per waypoint", slope("spb"), 600);
  bool allocation_free = true;
  for (const Row& r : rows)
    if (r.c->ours && r.allocs != 0.0) allocation_free = false;
  std::printf("- zero allocations in every spb row: %s\n", allocation_free ? "met" : "MISSED");
  return 0;
}

}  // namespace
}  // namespace spb::bench

int main(int argc, char** argv) {
  using namespace spb::bench;
  std::vector<Case> cases = all_cases();
  if (argc >= 2 && std::strcmp(argv[1], "--list") == 0) {
    for (const Case& c : cases) std::printf("%s\n", c.id.c_str());
    return 0;
  }
  if (argc == 5 && std::strcmp(argv[1], "--case") == 0 && std::strcmp(argv[3], "--calls") == 0)
    return run_calls(cases, argv[2], argv[4]);
  if (argc == 2 && std::strcmp(argv[1], "--check") == 0) return run_check(cases);
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "--table") == 0) return run_table(cases, argc, argv);

  benchmark::Initialize(&argc, argv);
  std::vector<std::unique_ptr<Runner>> runners;
  for (const Case& c : cases) {
    runners.push_back(c.make());
    Runner* runner = runners.back().get();
    benchmark::RegisterBenchmark(c.id.c_str(), [runner](benchmark::State& state) {
      constexpr benchmark::IterationCount kBatch = 16;
      while (state.KeepRunningBatch(kBatch)) runner->run(static_cast<std::size_t>(kBatch));
    })->Unit(benchmark::kNanosecond);
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
