// handey-cli validate: re-checks a plan against the scene it is to run in, independently of
// the planner (collisions, joint limits, continuity, gripper states, final poses). Exit 0 when
// it passes, 1 with the problems, 2 for a plan file that cannot be read.

#include "app/cli/cli_internal.hpp"
#include "core/common/error.hpp"
#include "core/task/plan.hpp"
#include "core/task/plan_validator.hpp"
#include "core/task/task.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {

Outcome runValidate(const Args& args, std::ostream& err) {
  const ScenePlan loaded = loadScenePlan(args);
  const Scene& scene = loaded.scene;
  const Plan& plan = loaded.plan;
  const std::string& plan_path = loaded.plan_path;
  const std::string task_path = planTaskPath(plan, plan_path);
  const Task task = loadTask(task_path);
  const ValidationReport report = validatePlan(scene, task, plan);
  if (report.ok) {
    err << "handey-cli validate: the plan passes (" << report.moves_checked << " moves, "
        << report.segments_checked << " segments)\n";
  } else {
    err << "handey-cli validate: " << report.problems.size() << " problem(s):\n";
    for (const std::string& p : report.problems) err << "  " << p << "\n";
  }
  return {Json{{"ok", report.ok},
               {"problems", report.problems},
               {"moves_checked", report.moves_checked},
               {"segments_checked", report.segments_checked},
               {"min_clearance", report.min_clearance},
               {"plan", plan_path},
               {"task", task_path},
               // What the operator approves: `execute --approved-digest` runs this plan only.
               {"plan_digest", planDigest(plan)}},
          report.ok ? 0 : 1};
}

}  // namespace handey::cli
