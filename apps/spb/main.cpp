#include <cstdio>
#include <cstring>

#include "spb/commands.hpp"

namespace {

struct Command {
  const char* name;
  int (*main)(int argc, char** argv);
  const char* summary;
};

constexpr Command kCommands[] = {
    {"plan", spb::app::plan_main, "sample a waypoint file into a trajectory CSV"},
    {"sim", spb::app::sim_main, "closed-loop kinematic LWA4D simulation with summary and plots"},
    {"virtual-arm", spb::app::virtual_arm_main, "PRL+-like CiA 402 drives on a CAN interface, with fault injection"},
    {"run", spb::app::run_main, "real-time 1 kHz loop: trajectory, controller, drives, safe stop"},
    {"move", spb::app::move_main, "synchronised jerk-limited joint move of the simulated LWA4D"},
};

void usage(std::FILE* out) {
  std::fprintf(out, "usage: spb COMMAND [ARGS...]   (spb COMMAND --help for details)\n\ncommands:\n");
  for (const Command& c : kCommands) std::fprintf(out, "  %-12s %s\n", c.name, c.summary);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  if (std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    usage(stdout);
    return 0;
  }
  for (const Command& c : kCommands) {
    if (std::strcmp(argv[1], c.name) == 0) return c.main(argc - 1, argv + 1);
  }
  std::fprintf(stderr, "spb: unknown command '%s'\n", argv[1]);
  usage(stderr);
  return 2;
}
