// The interpreter on the Figure-1 task: planned from the scene (the workcell model built in
// the call, as handey-cli plan does) and planned again in a model already built (as the
// window does after loading the scene), and the plan's validation both ways. Run:
//   ./build/tests/benchmarks/handey_interpreter_bench
#include <benchmark/benchmark.h>

#include <string>

#include "core/cell/workcell.hpp"
#include "core/task/interpreter.hpp"
#include "core/task/plan_validator.hpp"
#include "core/task/task.hpp"
#include "core/world/scene_file.hpp"

namespace handey {
namespace {

std::string model(const std::string& relative) {
  return std::string(HANDEY_MODELS_DIR) + "/" + relative;
}

const Scene& scene() {
  static const Scene s = loadScene(model("scenes/figure1.scene.json"));
  return s;
}
const Task& task() {
  static const Task t = loadTask(model("tasks/figure1.task.json"));
  return t;
}

void BM_PlanFromTheScene(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(planTask(scene(), task()));
}
BENCHMARK(BM_PlanFromTheScene)->Unit(benchmark::kMillisecond)->MinTime(3.0);

void BM_PlanInABuiltModel(benchmark::State& state) {
  const WorkcellPtr cell = Workcell::build(scene());
  planTask(cell, task());  // the localizer and the padded world are built on first use
  for (auto _ : state) benchmark::DoNotOptimize(planTask(cell, task()));
}
BENCHMARK(BM_PlanInABuiltModel)->Unit(benchmark::kMillisecond)->MinTime(3.0);

void BM_ValidateFromTheScene(benchmark::State& state) {
  const Plan plan = planTask(scene(), task());
  for (auto _ : state) benchmark::DoNotOptimize(validatePlan(scene(), task(), plan));
}
BENCHMARK(BM_ValidateFromTheScene)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_ValidateInABuiltModel(benchmark::State& state) {
  const WorkcellPtr cell = Workcell::build(scene());
  const Plan plan = planTask(cell, task());
  for (auto _ : state) benchmark::DoNotOptimize(validatePlan(cell, task(), plan));
}
BENCHMARK(BM_ValidateInABuiltModel)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_BuildTheModel(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(Workcell::build(scene()));
}
BENCHMARK(BM_BuildTheModel)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace
}  // namespace handey

BENCHMARK_MAIN();
