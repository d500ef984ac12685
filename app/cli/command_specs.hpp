#pragma once
// The commands of handey-cli as the command line sees them: names, options, the help text,
// and which of the two command libraries runs each. The launcher (main.cpp) reads this table
// alone, so `help` and a usage error need no library; a command is then run by
// libhandey_cli_light.so (the commands that load a scene, an arm and a collision world: info,
// faces, fk, ik, collide, solve, placements) or libhandey_cli_full.so (the rest, which also
// need OpenCV, OMPL and Embree), so that the light commands start without loading those.
// Standard library only.

#include <ostream>
#include <set>
#include <string>
#include <vector>

namespace handey::cli {

struct CommandSpec {
  std::string name;
  std::string usage;    ///< e.g. "--scene S [--part NAME | --mesh FILE]"
  std::string summary;  ///< one line
  std::set<std::string> options;
  std::set<std::string> flags;
  bool light = false;  ///< run by libhandey_cli_light.so
  /// When not empty, the first word after the command must be one of these (`bench locate`);
  /// the command reads it as the option "subcommand".
  std::set<std::string> subcommands = {};
};

/// Every command, in the order `help` lists them.
const std::vector<CommandSpec>& commandSpecs();
/// The spec named `name`, or null.
const CommandSpec* findCommand(const std::string& name);
/// The help text of `handey-cli help`.
void printUsage(std::ostream& err);

/// The library that runs a command (light or full), and the C entry point each exports:
/// int handey_cli_run(int argc, char** argv), argv[0] the command name.
constexpr const char* kLightLibrary = "libhandey_cli_light.so";
constexpr const char* kFullLibrary = "libhandey_cli_full.so";
constexpr const char* kEntryPoint = "handey_cli_run";

}  // namespace handey::cli
