// libhandey_cli_full.so: every command (the launcher sends it those the light library does not
// run).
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
      {"render-depth", runRenderDepth},
      {"calibrate-range", runCalibrateRange},
      {"calibrate-sensor", runCalibrateSensor},
      {"solve", runSolve},
      {"locate", runLocate},
      {"segment", runSegment},
      {"grasps", runGrasps},
      {"bench", runBench},
      {"placements", runPlacements},
      {"regrasp", runRegrasp},
      {"plan", runPlan},
      {"validate", runValidate},
      {"execute", runExecute},
      {"monitor", runMonitor},
      {"jog", runJog},
      {"partial", runPartial},
      {"motion", runMotion},
  };
  return table;
}

}  // namespace handey::cli

extern "C" __attribute__((visibility("default"))) int handey_cli_run(int argc, char** argv) {
  return handey::runCliMain(argc, argv);
}
