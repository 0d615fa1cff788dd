#pragma once
// The subcommands of the `spb` program. Each lives in its own file in this folder and is
// listed in main.cpp. Conventions: exit 0 on success, 2 on invalid input or usage (one line
// on stderr saying which input and what is wrong, nothing written), 1 on a runtime or output
// failure (one line on stderr). Outputs go through AtomicOutputFile; echoed input through
// printable() or in_quotes(); numbers through strict_number.hpp.

namespace spb::app {

int plan_main(int argc, char** argv);
int sim_main(int argc, char** argv);
int virtual_arm_main(int argc, char** argv);
int run_main(int argc, char** argv);
int move_main(int argc, char** argv);
int check_main(int argc, char** argv);
int canopen_main(int argc, char** argv);
int plot_main(int argc, char** argv);

}  // namespace spb::app
