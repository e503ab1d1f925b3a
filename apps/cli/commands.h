#pragma once
// The `caustic` command line: subcommands that map onto docs/architecture.md's arrows.

namespace caustic::cli {

// Parses the arguments and runs the subcommand. Returns the exit status:
// 0 success, 2 bad input (one line on stderr), 1 an internal failure.
int run(int argc, char** argv);

}  // namespace caustic::cli
