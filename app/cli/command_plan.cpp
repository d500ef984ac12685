// handey-cli plan: the interpreter on one task: relations, range finder, localization, grasps,
// approach, gross motions, regrasps; prints the plan (and writes it with --out). Exit 1 with
// the failing stage and every rejected candidate when no plan exists.

#include <cmath>

#include "app/cli/cli_internal.hpp"
#include "core/common/error.hpp"
#include "core/perception/depth_io.hpp"
#include "core/task/interpreter.hpp"
#include "core/task/plan.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {

Outcome runPlan(const Args& args, std::ostream& err) {
  const std::string& scene_path = args.require("scene");
  const Scene scene = loadScene(scene_path);
  const std::string& task_path = args.require("task");
  const Task task = loadTask(task_path);
  InterpreterOptions options;
  if (args.has("seed")) {
    const double seed = args.number("seed", 1.0);
    if (!(seed >= 0) || seed != std::floor(seed) || seed > 9.0e15) {
      throw InputError("", "--seed", "must be a whole number >= 0, got " + *args.get("seed"));
    }
    options.seed = static_cast<std::uint64_t>(seed);
  }
  if (args.has("depth") != args.has("camera")) {
    throw InputError("", "--depth", "give both --depth D.png and --camera C.json");
  }
  if (args.has("depth")) options.depth = readDepthArgs(args, scene);
  options.progress = [&](const std::string& stage, int step) {
    err << "handey-cli plan: step " << step << ": " << stage << "\n";
  };
  const Plan plan = planTask(scene, task, options, scene_path, task_path);
  Json j = Json::parse(planToJson(plan));
  if (plan.status == Plan::Status::Ok) {
    err << "handey-cli plan: " << plan.ops.size() << " operations, " << plan.metrics.duration_s
        << " s of motion, planned in " << plan.timing_ms.back().second << " ms\n";
  } else {
    err << "handey-cli plan: no plan: " << plan.failed_stage << ": " << plan.failure_reason << "\n";
    for (const Rejection& r : plan.rejected) {
      err << "  " << r.stage << ": " << r.candidate << ": " << r.reason << "\n";
    }
  }
  return {std::move(j), plan.status == Plan::Status::Ok ? 0 : 1};
}

}  // namespace handey::cli
