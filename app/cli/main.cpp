#include <iostream>
#include <string>
#include <vector>

#include "app/cli/cli.hpp"

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  try {
    return handey::runCli(args, std::cout, std::cerr);
  } catch (const std::exception& e) {
    std::cerr << "handey-cli: internal error: " << e.what() << "\n";
    return 2;  // an escaped exception is still reported as bad input, never a crash
  }
}
