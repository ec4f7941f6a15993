// Sub-commands that live outside the CLI's own parser: each takes the arguments after its
// name (argv[0] is the command name) and returns the process exit code; errors are thrown as
// UsageError / InputError (exit 2) or Error (exit 1) and reported by main.
#pragma once

namespace meldrt {

int runBenchCommand(int argc, char** argv); // bench/bench_command.cpp
int runDemoCommand(int argc, char** argv);  // engine/demo/demo_command.cpp

} // namespace meldrt
