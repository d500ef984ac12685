#pragma once
// The command-line twin of the workstation: every command prints JSON to `out` (or --out FILE)
// and human messages to `err`. Exit codes: 0 success, 1 valid input without a solution,
// 2 bad input or usage.

#include <ostream>
#include <string>
#include <vector>

namespace handey {

int runCli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
/// runCli on argv (argv[0] the command) with standard output and error; an exception that
/// escapes is still reported (exit 2), never a crash. What the command libraries export.
int runCliMain(int argc, char** argv);

}  // namespace handey
