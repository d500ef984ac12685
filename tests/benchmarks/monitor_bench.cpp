// The monitoring mode's evaluation (the speed target: under 10 ms median for the
// Figure-1 task, so 20 Hz leaves room): the interpreter's Figure-1 plan replayed as
// teleoperation at 20 Hz, one Monitor::update per iteration, with the path kept between
// evaluations (as the monitor runs) and with a planner call at every evaluation that holds A
// (the worst case). Median and 95th percentile per evaluation are reported as counters, over
// all evaluations and over those with A held (which check the path to the goal).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <string>

#include "core/exec/monitor.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/task/interpreter.hpp"
#include "core/task/task.hpp"
#include "core/world/scene_file.hpp"

namespace handey {
namespace {

std::string model(const std::string& relative) {
  return std::string(HANDEY_MODELS_DIR) + "/" + relative;
}

struct Replay {
  Scene scene;
  Task task;
  std::vector<TeleopSample> samples;
};

const Replay& figure1() {
  static const std::unique_ptr<Replay> replay = [] {
    auto r = std::make_unique<Replay>();
    r->scene = loadScene(model("scenes/figure1.scene.json"));
    r->task = loadTask(model("tasks/figure1.task.json"));
    const Plan plan = planTask(r->scene, r->task);
    const ArmModelPtr arm = loadSceneArm(r->scene, false);
    const double opening = r->scene.state.gripper_opening < 0
                               ? Gripper(r->scene.gripper).openingMax()
                               : r->scene.state.gripper_opening;
    r->samples = teleopFromPlan(plan, sceneConfiguration(r->scene, *arm), opening);
    return r;
  }();
  return *replay;
}

void evaluate(benchmark::State& state, bool keep_path) {
  const Replay& r = figure1();
  MonitorOptions options;
  options.keep_path = keep_path;
  std::vector<double> ms, held_ms;
  std::unique_ptr<Monitor> monitor;
  std::size_t k = 0;
  for (auto _ : state) {
    if (!monitor || k == r.samples.size()) {
      state.PauseTiming();
      monitor = std::make_unique<Monitor>(r.scene, r.task, options);
      k = 0;
      state.ResumeTiming();
    }
    const auto t0 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(monitor->update(r.samples[k++]));
    const double took =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    ms.push_back(took);
    if (monitor->world().held()) held_ms.push_back(took);
  }
  std::sort(ms.begin(), ms.end());
  if (!ms.empty()) {
    state.counters["median_ms"] = ms[ms.size() / 2];
    state.counters["p95_ms"] = ms[std::min(ms.size() - 1, ms.size() * 95 / 100)];
    state.counters["max_ms"] = ms.back();
  }
  std::sort(held_ms.begin(), held_ms.end());
  if (!held_ms.empty()) {
    // The evaluations with A in the gripper: the ones that check the path to the goal.
    state.counters["held_median_ms"] = held_ms[held_ms.size() / 2];
    state.counters["held_p95_ms"] =
        held_ms[std::min(held_ms.size() - 1, held_ms.size() * 95 / 100)];
  }
  state.counters["samples_per_replay"] = static_cast<double>(r.samples.size());
}

void BM_MonitorFigure1KeptPath(benchmark::State& state) { evaluate(state, true); }
void BM_MonitorFigure1PlanEveryTime(benchmark::State& state) { evaluate(state, false); }

BENCHMARK(BM_MonitorFigure1KeptPath)->Unit(benchmark::kMillisecond)->Iterations(1000);
BENCHMARK(BM_MonitorFigure1PlanEveryTime)->Unit(benchmark::kMillisecond)->Iterations(1000);

}  // namespace
}  // namespace handey

BENCHMARK_MAIN();
