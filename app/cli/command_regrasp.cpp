// handey-cli regrasp: the put-downs and pick-ups that take part A from a grasp that picks it
// up to one that lets it be assembled (step K of a task), or why there is no such sequence.

#include <cmath>

#include "app/cli/cli_internal.hpp"
#include "core/collision/collision_world.hpp"
#include "core/common/error.hpp"
#include "core/planning/regrasp_planner.hpp"
#include "core/robot/ik.hpp"
#include "core/task/solve_step.hpp"
#include "core/task/task.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {
namespace {

Json choiceJson(const GraspChoice& c, const RegraspGraph& graph) {
  const Grasp& g = graph.grasps()[static_cast<size_t>(c.grasp)];
  return {{"grasp", c.grasp},
          {"face", g.face},
          {"opposite_face", g.opposite_face},
          {"theta", c.theta},
          {"q", toJson(Eigen::VectorXd(c.q))}};
}

Json graspListJson(const std::vector<int>& grasps, const RegraspGraph& graph) {
  Json list = Json::array();
  for (int j : grasps) {
    const Grasp& g = graph.grasps()[static_cast<size_t>(j)];
    list.push_back({{"grasp", j}, {"face", g.face}, {"opposite_face", g.opposite_face}});
  }
  return list;
}

}  // namespace

Outcome runRegrasp(const Args& args, std::ostream& err) {
  const std::string& scene_path = args.require("scene");
  const Scene scene = loadScene(scene_path);
  const Task task = loadTask(args.require("task"));
  const double step_value = args.number("step", 0.0);
  const int step = static_cast<int>(step_value);
  if (step != step_value) throw InputError("", "--step", "must be a whole number");
  RegraspOptions options;
  if (args.has("resolution")) {
    const double degrees = args.number("resolution", 10.0);
    options.resolution = degrees * 3.14159265358979323846 / 180.0;
    if (!(degrees > 0.0) || !std::isfinite(degrees)) {
      throw InputError("", "--resolution",
                       "must be a positive number of degrees, got " + *args.get("resolution"));
    }
  }
  const SolveReport solved = solveStep(scene, task, step);
  if (solved.status == SolveReport::Status::Inconsistent) {
    err << "handey-cli regrasp: the relations of step " << step
        << " are inconsistent: " << solved.conflict_reason << "\n";
    return {Json{{"status", "inconsistent_task"}, {"reason", solved.conflict_reason}}, 1};
  }
  const std::string& part = task.steps[static_cast<size_t>(step)].place;
  const CollisionWorld world = makeCollisionWorld(scene);
  const IkSolverPtr ik = IkSolver::create(world.armPtr());

  RegraspGraphPtr graph;
  try {
    graph = buildRegraspGraph(scene, part, world, *ik, options);
  } catch (const InputError& e) {
    if (e.field() == "resolution") throw InputError(e.file(), "--resolution", e.detail());
    throw;
  }
  const auto queryFor = [&](const RegraspGraph& g) {
    RegraspQuery query;
    if (scene.held() && *scene.held() == part) {
      // In hand: the grasp the scene's state holds it with.
      const Pose gripper_in_part = scene.heldInTool().inverse() * scene.gripper.mount_pose;
      query.in_hand = matchGrasp(g, scene.gripper, gripper_in_part);
      if (!query.in_hand) {
        throw InputError(scene_path, "state.held.pose_in_tool",
                         "'" + part + "' is held in a way none of its " +
                             std::to_string(g.grasps().size()) +
                             " grasps describes (within 2 mm and 2 degrees)");
      }
    } else {
      query.start_pose = scene.body(part).pose;
    }
    query.goal_pose = solved.pose_world;
    return query;
  };
  RegraspQuery query = queryFor(*graph);
  RegraspPlan plan = planRegrasp(*graph, world, *ik, query);
  // No sequence: the denser graph, with the grasps moved along their edges too, as the
  // interpreter tries it.
  if (plan.status == RegraspPlan::Status::Impossible && graph->anyPlacementFits()) {
    RegraspOptions denser = options;
    denser.along_edge = true;
    RegraspGraphPtr dense = buildRegraspGraph(scene, part, world, *ik, denser);
    RegraspQuery dense_query = queryFor(*dense);
    RegraspPlan again = planRegrasp(*dense, world, *ik, dense_query);
    if (again.status != RegraspPlan::Status::Impossible) {
      graph = std::move(dense);
      query = std::move(dense_query);
      plan = std::move(again);
    }
  }

  Json placements = Json::array();
  for (size_t i = 0; i < graph->placements().size(); ++i) {
    const Placement& p = graph->placements()[i];
    const PlacementUse& use = graph->placementUse()[i];
    int vertices = 0;
    for (size_t j = 0; j < graph->grasps().size(); ++j) {
      vertices += graph->map(static_cast<int>(i), static_cast<int>(j)).empty() ? 0 : 1;
    }
    placements.push_back({{"index", p.index},
                          {"stable", p.stable},
                          {"margin", p.margin},
                          {"touching_faces", p.touching_faces},
                          {"fits", use.fits},
                          {"reason", use.reason},
                          {"grasps_with_valid_pairs", vertices}});
  }
  Json steps = Json::array();
  for (const RegraspStep& s : plan.steps) {
    steps.push_back({{"placement", s.placement},
                     {"phi", s.phi},
                     {"part_pose_world", poseToJson(s.part_world)},
                     {"put_down", choiceJson(s.put_down, *graph)},
                     {"pick_up", choiceJson(s.pick_up, *graph)}});
  }
  const RegraspGraph::Stats& stats = graph->stats();
  Json j = {{"status", toString(plan.status)},
            {"part", part},
            {"step", step},
            {"regrasps", static_cast<int>(plan.steps.size())},
            {"steps", steps},
            {"reachable_grasps", graspListJson(plan.start_grasps, *graph)},
            {"assembly_grasps", graspListJson(plan.final_grasps, *graph)},
            {"joint_motion", plan.joint_motion},
            {"reason", plan.stage.reason},
            {"graph",
             {{"placements", placements},
              {"grasps", static_cast<int>(graph->grasps().size())},
              {"vertices", static_cast<int>(graph->vertices().size())},
              {"placement_edges", static_cast<int>(graph->placementEdges().size())},
              {"grasp_edges", static_cast<int>(graph->graspEdges().size())},
              {"resolution_deg", graph->resolution() * 180.0 / 3.14159265358979323846},
              {"along_edge", graph->options().along_edge},
              {"cells", stats.cells},
              {"valid_cells", stats.valid_cells},
              {"ik_calls", stats.ik_calls},
              {"collision_checks", stats.collision_checks},
              {"build_ms", stats.build_ms},
              {"fingerprint", graph->fingerprint()}}},
            {"search_ms", plan.stage.timing.phase("search")},
            {"plan_ms", plan.stage.timing.total_ms}};
  if (plan.status != RegraspPlan::Status::Impossible) {
    j["start_grasp"] = choiceJson(plan.start, *graph);
    j["start_in_hand"] = query.in_hand.has_value();
    if (query.in_hand) j["start_grasp"].erase("q");  // the arm is wherever it is
    j["final_grasp"] = choiceJson(plan.goal, *graph);
  }
  switch (plan.status) {
    case RegraspPlan::Status::Direct:
      err << "handey-cli regrasp: no regrasp needed: grasp " << plan.start.grasp << " picks "
          << part << " up and permits the assembly\n";
      break;
    case RegraspPlan::Status::Found:
      err << "handey-cli regrasp: " << plan.steps.size() << " regrasp(s)\n";
      break;
    case RegraspPlan::Status::Impossible:
      err << "handey-cli regrasp: no regrasp sequence: " << plan.stage.reason << "\n";
      break;
  }
  return {std::move(j), plan.status == RegraspPlan::Status::Impossible ? 1 : 0};
}

}  // namespace handey::cli
