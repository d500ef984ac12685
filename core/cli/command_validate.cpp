// handey-cli validate: re-checks a plan against the scene it is to run in, independently of
// the planner (collisions, joint limits, continuity, gripper states, final poses). Exit 0 when
// it passes, 1 with the problems, 2 for a plan file that cannot be read.

#include <filesystem>

#include "core/cli/cli_internal.hpp"
#include "core/common/error.hpp"
#include "core/task/plan.hpp"
#include "core/task/plan_validator.hpp"
#include "core/task/task.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {
namespace {

namespace fs = std::filesystem;

/// The plan's task file: as written, else relative to the plan file's folder.
std::string taskPath(const Plan& plan, const std::string& plan_path) {
  if (plan.task.empty()) throw InputError(plan_path, "task", "the plan names no task file");
  if (fs::exists(plan.task)) return plan.task;
  const fs::path beside = fs::path(plan_path).parent_path() / plan.task;
  if (fs::path(plan.task).is_relative() && fs::exists(beside)) return beside.string();
  throw InputError(plan_path, "task",
                   "task file '" + plan.task + "' not found (as written, nor beside the plan)");
}

}  // namespace

Outcome runValidate(const Args& args, std::ostream& err) {
  const Scene scene = loadScene(args.require("scene"));
  const std::string& plan_path = args.require("plan");
  const Plan plan = loadPlan(plan_path);
  requirePlanMatchesScene(plan, scene, plan_path, args.require("scene"));
  const std::string task_path = taskPath(plan, plan_path);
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
               {"task", task_path}},
          report.ok ? 0 : 1};
}

}  // namespace handey::cli
