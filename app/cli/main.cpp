// handey-cli: the launcher. It answers `help` and usage errors from the command table alone,
// then loads the library that runs the command (command_specs.hpp) from its own folder and
// calls it, so a light command such as info does not pay for loading OpenCV, OMPL and Embree.
#include <dlfcn.h>
#include <unistd.h>

#include <climits>
#include <iostream>
#include <string>
#include <vector>

#include "app/cli/command_specs.hpp"

namespace {

std::string ownFolder() {
  char path[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", path, sizeof(path) - 1);
  if (n <= 0) return ".";
  std::string self(path, static_cast<size_t>(n));
  const size_t slash = self.rfind('/');
  return slash == std::string::npos ? "." : self.substr(0, slash);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace handey::cli;
  const std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "help" || args[0] == "--help" || args[0] == "-h") {
    printUsage(std::cerr);
    return args.empty() ? 2 : 0;
  }
  const CommandSpec* spec = findCommand(args[0]);
  if (spec == nullptr) {
    std::cerr << "handey-cli: unknown command '" << args[0] << "' (see handey-cli help)\n";
    return 2;
  }
  const std::string library = ownFolder() + "/" + (spec->light ? kLightLibrary : kFullLibrary);
  void* handle = dlopen(library.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    std::cerr << "handey-cli: cannot load " << library << ": " << dlerror() << "\n";
    return 2;
  }
  using Entry = int (*)(int, char**);
  const auto run = reinterpret_cast<Entry>(dlsym(handle, kEntryPoint));
  if (run == nullptr) {
    std::cerr << "handey-cli: " << library << " has no " << kEntryPoint << "\n";
    return 2;
  }
  return run(argc - 1, argv + 1);
}
