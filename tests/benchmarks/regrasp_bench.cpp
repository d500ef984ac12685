// Regrasp planning: building the graph (placements, grasps, every theta-phi map at 10 degrees
// with IK and full collision checks of arm, gripper and part) for parts of 6 to 10 placements
// and 30 to 50 grasps, and the search on a built graph (the bundled two-regrasp task).

#include <benchmark/benchmark.h>

#include <memory>
#include <string>

#include "core/collision/collision_world.hpp"
#include "core/planning/regrasp_planner.hpp"
#include "core/robot/ik.hpp"
#include "core/task/solve_step.hpp"
#include "core/task/task.hpp"
#include "core/world/scene_file.hpp"

namespace handey {
namespace {

std::string model(const std::string& relative) {
  return std::string(HANDEY_MODELS_DIR) + "/" + relative;
}

struct Cell {
  Scene scene;
  std::unique_ptr<CollisionWorld> world;
  IkSolverPtr ik;
};

// "figure1": part A as bundled (9 placements); "octagon": A replaced by an octagonal prism
// (10 placements); "regrasp": the bundled regrasp workcell.
Cell& cell(const std::string& name) {
  static std::map<std::string, std::unique_ptr<Cell>> cells;
  auto& slot = cells[name];
  if (!slot) {
    slot = std::make_unique<Cell>();
    slot->scene = loadScene(
        model(name == "regrasp" ? "scenes/regrasp.scene.json" : "scenes/figure1.scene.json"));
    if (name == "octagon") {
      Body a = slot->scene.body("A");
      slot->scene.removeBody("A");
      a.geometry = std::make_shared<const Polyhedron>(Polyhedron::cylinder(0.035, 0.05, 8));
      a.shape.kind = Shape::Kind::Mesh;  // the world then uses the geometry given here
      a.shape.mesh = "octagonal prism (generated)";
      a.pose.translation().z() = 0.025;
      slot->scene.addBody(a);
    }
    slot->world = std::make_unique<CollisionWorld>(makeCollisionWorld(slot->scene));
    slot->ik = IkSolver::create(slot->world->armPtr());
  }
  return *slot;
}

void buildGraph(benchmark::State& state, const std::string& scene, const std::string& part) {
  Cell& c = cell(scene);
  RegraspGraphPtr graph;
  for (auto _ : state) {
    graph = buildRegraspGraph(c.scene, part, *c.world, *c.ik);
    benchmark::DoNotOptimize(graph);
  }
  int stable = 0;
  for (const Placement& p : graph->placements()) stable += p.stable ? 1 : 0;
  state.counters["placements"] = stable;
  state.counters["grasps"] = static_cast<double>(graph->grasps().size());
  state.counters["cells"] = static_cast<double>(graph->stats().cells);
  state.counters["valid"] = static_cast<double>(graph->stats().valid_cells);
  state.counters["checks"] = static_cast<double>(graph->stats().collision_checks);
}
BENCHMARK_CAPTURE(buildGraph, figure1_A, std::string("figure1"), std::string("A"))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(buildGraph, octagonal_prism, std::string("octagon"), std::string("A"))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(buildGraph, block_1, std::string("regrasp"), std::string("block_1"))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(buildGraph, block_2, std::string("regrasp"), std::string("block_2"))
    ->Unit(benchmark::kMillisecond);

// The search alone (the graph built once): start and final grasps are computed per call too,
// reported apart as plan_ms.
void searchGraph(benchmark::State& state, const std::string& block) {
  Cell& c = cell("regrasp");
  const RegraspGraphPtr graph = buildRegraspGraph(c.scene, block, *c.world, *c.ik);
  const Task task = loadTask(model("tasks/regrasp_" + block + ".task.json"));
  RegraspQuery query;
  query.start_pose = c.scene.body(block).pose;
  query.goal_pose = solveStep(c.scene, task, 0).pose_world;
  double search_ms = 0.0, plan_ms = 0.0;
  int regrasps = 0;
  for (auto _ : state) {
    const RegraspPlan plan = planRegrasp(*graph, *c.world, *c.ik, query);
    search_ms += plan.stage.timing.phase("search");
    plan_ms += plan.stage.timing.total_ms;
    regrasps = static_cast<int>(plan.steps.size());
  }
  state.counters["search_ms"] = search_ms / static_cast<double>(state.iterations());
  state.counters["plan_ms"] = plan_ms / static_cast<double>(state.iterations());
  state.counters["regrasps"] = regrasps;
}
BENCHMARK_CAPTURE(searchGraph, one_regrasp, std::string("block_1"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(searchGraph, two_regrasps, std::string("block_2"))->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace handey

BENCHMARK_MAIN();
