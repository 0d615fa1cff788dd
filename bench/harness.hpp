#pragma once
// The benchmark cases of spb_bench: one Case per row of the table. A case prepares its inputs
// once (outside any measurement) and then evaluates one call at a time, cycling through a
// fixed set of `period` prepared inputs, so that timing runs, callgrind runs and the
// allocation count all see exactly the same work.

#include <benchmark/benchmark.h>

#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace spb::bench {

/// One prepared case: evaluates it, cycling through its inputs.
class Runner {
 public:
  virtual ~Runner() = default;
  /// Evaluates the case `calls` times.
  virtual void run(std::size_t calls) = 0;
  /// Evaluates once more and checks the result; returns an empty string when it is right.
  virtual std::string check() = 0;
};

/// A Runner around `eval` (returns a result, called once per evaluation) and `verify` (takes
/// a result, returns an empty string or what is wrong with it).
template <class Eval, class Verify>
class LoopRunner final : public Runner {
 public:
  LoopRunner(Eval eval, Verify verify) : eval_(std::move(eval)), verify_(std::move(verify)) {}
  void run(std::size_t calls) override {
    for (std::size_t i = 0; i < calls; ++i) {
      auto result = eval_();
      benchmark::DoNotOptimize(result);
    }
  }
  std::string check() override { return verify_(eval_()); }

 private:
  Eval eval_;
  Verify verify_;
};

/// Builds a heap-allocated LoopRunner (the bench itself may allocate; setup is never measured).
template <class Eval, class Verify>
std::unique_ptr<Runner> make_runner(Eval eval, Verify verify) {
  return std::make_unique<LoopRunner<Eval, Verify>>(std::move(eval), std::move(verify));
}

/// Table sections, in display order.
enum class Section { Evaluation, Generation, Control };

/// One row of the table.
struct Case {
  std::string id;          ///< stable key: --case argument and instruction-file key
  Section section;         ///< where the row goes
  std::string row;         ///< row label in the table
  std::string peer;        ///< id of the row this one is compared with, or empty
  bool ours = false;       ///< spb code: must not allocate, checked by --check
  std::size_t period = 1;  ///< number of distinct prepared inputs the calls cycle through
  std::string series;      ///< generation rows: series name, for the per-waypoint slope
  int waypoints = 0;       ///< generation rows: number of waypoints
  std::function<std::unique_ptr<Runner>()> make;  ///< prepares the inputs
};

/// Registration functions, one per source file; each appends its rows in display order.
void add_peer_eigen_cases(std::vector<Case>& cases);
void add_peer_kdl_cases(std::vector<Case>& cases);
void add_spb_trajectory_cases(std::vector<Case>& cases);
void add_spb_stream_cases(std::vector<Case>& cases);
void add_spb_control_cases(std::vector<Case>& cases);

}  // namespace spb::bench
