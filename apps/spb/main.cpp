#include <cstdio>
#include <cstring>
#include <string>

#include "spb/commands.hpp"
#include "spb/printable.hpp"

namespace {

struct Command {
  const char* name;
  int (*main)(int argc, char** argv);
  const char* summary;
};

constexpr Command kCommands[] = {
    {"plan", spb::app::plan_main, "sample a waypoint file into a trajectory CSV"},
    {"check", spb::app::check_main, "pre-flight of a task on the LWA4D model: joint needs against limits, reach"},
    {"sim", spb::app::sim_main, "closed-loop kinematic LWA4D simulation with summary and plots"},
    {"virtual-arm", spb::app::virtual_arm_main, "PRL+-like CiA 402 drives on a CAN interface, with fault injection"},
    {"run", spb::app::run_main, "real-time 1 kHz loop: trajectory, controller, drives, safe stop"},
    {"plot", spb::app::plot_main, "pictures of a spb run --log file: path, joints, speed factor, timing"},
    {"move", spb::app::move_main, "synchronised jerk-limited joint move of the simulated LWA4D"},
    {"canopen", spb::app::canopen_main, "CANopen commissioning: scan, NMT, SDO read/write, dump, CiA 402 state, EMCY"},
};

void usage() {
  std::fprintf(stdout, "usage: spb COMMAND [ARGS...]   (spb COMMAND --help for details)\n\ncommands:\n");
  for (const Command& c : kCommands) std::fprintf(stdout, "  %-12s %s\n", c.name, c.summary);
  std::fputs("\nexit status: 0 success, 1 runtime or output failure, 2 invalid input or usage (one line\n"
             "on stderr, nothing written), 128+N killed by signal N\n", stdout);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "spb: no command given (see spb --help)\n");
    return 2;
  }
  if (std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    usage();
    return 0;
  }
  for (const Command& c : kCommands) {
    if (std::strcmp(argv[1], c.name) == 0) return c.main(argc - 1, argv + 1);
  }
  std::string names;
  for (const Command& c : kCommands) names += (names.empty() ? "" : ", ") + std::string(c.name);
  std::fprintf(stderr, "spb: unknown command %s (commands: %s; see spb --help)\n", spb::app::in_quotes(argv[1]).c_str(),
               names.c_str());
  return 2;
}
