// Relation solving: a three-relation step (two against, one parallel) with the free-DOF
// analysis; and the Figure-1 step of the bundled workcell with and without the contact check.

#include <benchmark/benchmark.h>

#include "core/geometry/polyhedron.hpp"
#include "core/relations/relation_solver.hpp"
#include "core/task/solve_step.hpp"
#include "core/world/scene_file.hpp"

namespace {

using namespace handey;

Feature side(const Polyhedron& box, const Eigen::Vector3d& n) {
  Feature f;
  f.normal = n;
  f.point = 0.5 * box.bounds().sizes().cwiseProduct(n);
  return f;
}

void BM_ThreeRelationsTwoBoxes(benchmark::State& state) {
  const Polyhedron a = Polyhedron::box({0.1, 0.06, 0.04});
  const Polyhedron b = Polyhedron::box({0.3, 0.2, 0.1});
  SolveRequest request;
  request.part_a = &a;
  request.part_b = &b;
  request.check_contact = false;
  request.reference = poseFromXyzRpy({0.5, 0.4, 0.3}, {0.1, -0.05, 0.2});
  Relation r0, r1, r2;
  r0.type = RelationType::Against;
  r0.a = side(a, -Eigen::Vector3d::UnitZ());
  r0.b = side(b, Eigen::Vector3d::UnitZ());
  r1.type = RelationType::Against;
  r1.a = side(a, -Eigen::Vector3d::UnitX());
  r1.b = side(b, Eigen::Vector3d::UnitX());
  r2.type = RelationType::Parallel;
  r2.sense = Sense::Same;
  r2.a = side(a, Eigen::Vector3d::UnitY());
  r2.b = side(b, Eigen::Vector3d::UnitY());
  request.relations = {r0, r1, r2};
  for (auto _ : state) benchmark::DoNotOptimize(solveRelations(request));
}
BENCHMARK(BM_ThreeRelationsTwoBoxes)->Unit(benchmark::kMicrosecond);

void figure1(benchmark::State& state, bool contact) {
  const std::string models = HANDEY_MODELS_DIR;
  const Scene scene = loadScene(models + "/scenes/figure1.scene.json");
  const Task task = loadTask(models + "/tasks/figure1.task.json");
  for (auto _ : state) benchmark::DoNotOptimize(solveStep(scene, task, 0, contact));
}
void BM_Figure1Step(benchmark::State& state) { figure1(state, false); }
void BM_Figure1StepWithContactCheck(benchmark::State& state) { figure1(state, true); }
BENCHMARK(BM_Figure1Step)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Figure1StepWithContactCheck)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
