// handey-cli ik: every joint vector (inside the limits) that puts the tool link at a pose.

#include "app/cli/cli_internal.hpp"
#include "core/robot/ik.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {

Outcome runIk(const Args& args, std::ostream& err) {
  const Scene scene = loadScene(args.require("scene"));
  const Pose target = args.pose("pose");
  const ArmModelPtr arm = loadSceneArm(scene, /*load_meshes=*/false);
  const auto solver = IkSolver::create(arm);
  const IkSolutions result = solver->solve(target);
  Json solutions = Json::array();
  Json singular = Json::array();
  for (size_t i = 0; i < result.solutions.size(); ++i) {
    solutions.push_back(toJson(Eigen::VectorXd(result.solutions[i])));
    singular.push_back(result.singularity[i] != 0);
  }
  err << "handey-cli ik: " << solver->kindName() << ", " << result.solutions.size()
      << " solution(s)" << (result.reason.empty() ? "" : ": " + result.reason) << "\n";
  return {Json{{"status", toString(result.status)},
               {"solver", solver->kindName()},
               {"solutions", std::move(solutions)},
               {"singular", std::move(singular)},
               {"reason", result.reason}},
          result.ok() ? 0 : 1};
}

}  // namespace handey::cli
