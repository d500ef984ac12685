// handey-cli motion: a collision-free, timed joint path between two configurations of the
// scene's arm (the paper's 3+3 planner, OMPL's planners behind it), or why there is none.

#include <cmath>

#include "app/cli/cli_internal.hpp"
#include "core/collision/collision_world.hpp"
#include "core/common/error.hpp"
#include "core/planning/motion_planner.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {

Outcome runMotion(const Args& args, std::ostream& err) {
  const Scene scene = loadScene(args.require("scene"));
  const CollisionWorld world = makeCollisionWorld(scene);
  for (const auto& w : world.arm().warnings()) err << "warning: " << w << "\n";
  for (const auto& w : world.warnings()) err << "warning: " << w << "\n";
  const ArmModel& arm = world.arm();

  MotionRequest request;
  request.start = args.vector("from", arm.dof());
  request.goal = args.vector("to", arm.dof());
  request.opening = args.has("gripper")
                        ? world.gripper().validatedOpening(args.number("gripper", 0.0), "--gripper")
                        : world.gripper().clampOpening(scene.state.gripper_opening);
  request.held = heldPart(args, scene, arm, request.start);
  if (args.has("seed")) {
    const double seed = args.number("seed", 1);
    if (!(seed >= 0) || seed != std::floor(seed) || seed > 9.0e15) {
      throw InputError("", "--seed", "must be a whole number >= 0, got " + *args.get("seed"));
    }
    request.seed = static_cast<std::uint64_t>(seed);
  }
  if (args.has("time-limit")) {
    request.time_limit_s = args.number("time-limit", 1.0);
    if (!(request.time_limit_s > 0.0) || !(request.time_limit_s <= 3600.0)) {
      throw InputError(
          "", "--time-limit",
          "must be a positive number of seconds, at most 3600, got " + *args.get("time-limit"));
    }
  }
  MotionOptions options;
  if (auto planner = args.get("planner")) options.planner = *planner;
  if (args.flag("no-fallback")) options.fallback.clear();

  PlannedMotion motion;
  try {
    motion = planMotion(world, request, options);
  } catch (const InputError& e) {
    // Name the command-line option rather than the planner's field.
    std::string field = e.field();
    if (field.rfind("start", 0) == 0) field = "--from" + field.substr(5);
    if (field.rfind("goal", 0) == 0) field = "--to" + field.substr(4);
    if (field == "planner") field = "--planner";
    throw InputError(e.file(), field, e.detail());
  }
  const MotionResult& r = motion.result;

  Json path = Json::array();
  for (const Eigen::VectorXd& q : r.path) path.push_back(toJson(q));
  Json attempts = Json::array();
  for (const MotionResult& a : motion.attempts) {
    attempts.push_back({{"planner", a.planner},
                        {"status", toString(a.status)},
                        {"reason", a.stage.reason},
                        {"time_ms", a.stage.timing.total_ms}});
  }
  Json stats = Json::object();
  for (const auto& [key, value] : r.stats) stats[key] = value;
  Json pair = r.colliding_pair.first.empty()
                  ? Json(nullptr)
                  : Json::array({r.colliding_pair.first, r.colliding_pair.second});

  err << "handey-cli motion: " << toString(r.status) << " by " << r.planner;
  if (r.solved()) {
    err << ", " << r.path.size() << " waypoints, " << motion.duration_s() << " s of motion";
  } else {
    err << ": " << r.stage.reason;
  }
  err << " (" << r.stage.timing.total_ms << " ms)\n";
  return {Json{{"status", toString(r.status)},
               {"planner", r.planner},
               {"path", std::move(path)},
               {"times", r.solved() ? Json(motion.timed.times) : Json::array()},
               {"duration_s", r.solved() ? Json(motion.duration_s()) : Json(nullptr)},
               {"path_length", jointPathLength(r.path)},
               {"time_ms", r.stage.timing.total_ms},
               {"reason", r.stage.reason},
               {"colliding_pair", std::move(pair)},
               {"attempts", std::move(attempts)},
               {"stats", std::move(stats)},
               {"held", request.held ? Json(request.held->name) : Json(nullptr)},
               {"seed", request.seed}},
          r.solved() ? 0 : 1};
}

}  // namespace handey::cli
