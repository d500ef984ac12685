// libhandey_cli_light.so: the commands that need a scene, an arm and a collision world but
// none of OpenCV, OMPL or Embree (command_specs.hpp).
#include "app/cli/cli.hpp"
#include "app/cli/cli_internal.hpp"

namespace handey::cli {

const std::map<std::string, RunFunction>& runners() {
  static const std::map<std::string, RunFunction> table = {
      {"info", runInfo},
      {"faces", runFaces},
      {"fk", runFk},
      {"ik", runIk},
      {"collide", runCollide},
      {"solve", runSolve},
      {"placements", runPlacements},
  };
  return table;
}

}  // namespace handey::cli

extern "C" __attribute__((visibility("default"))) int handey_cli_run(int argc, char** argv) {
  return handey::runCliMain(argc, argv);
}
