// Speed of the paper's 3+3 planner (planThreePlusThree): 50 seeded random pairs of
// collision-free configurations in the Figure-1 workcell (motion_bench's workcellQueries, the
// queries of the workcell benchmark), without and with the part A held; OMPL RRTConnect on
// the same queries for context; and a few MotionBenchMaker UR5 problems when the external
// data is there. Each benchmark iteration runs the whole query set once; the counters give
// the per-query median and 95th percentile (ms, CPU wall clock of the call), the success
// rate and the share of queries that needed the 3-D search (the others were the direct
// segment).
// Run: ./build/tests/benchmarks/handey_three_plus_three_bench

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "bench/motion_bench.hpp"
#include "core/collision/collision_world.hpp"
#include "core/planning/ompl_planner.hpp"
#include "core/planning/three_plus_three.hpp"
#include "core/world/scene_file.hpp"

namespace handey {
namespace {

constexpr int kQueries = 50;
constexpr std::uint64_t kSeed = 11;

struct Workcell {
  Scene scene;
  std::unique_ptr<CollisionWorld> world;
  std::vector<MotionRequest> bare, held;
};

Workcell& workcell() {
  static Workcell cell = [] {
    Workcell c;
    c.scene = loadScene(std::string(HANDEY_MODELS_DIR) + "/scenes/figure1.scene.json");
    c.world = std::make_unique<CollisionWorld>(makeCollisionWorld(c.scene));
    c.bare = workcellQueries(c.scene, *c.world, kQueries, kSeed, false);
    c.held = workcellQueries(c.scene, *c.world, kQueries, kSeed, true);
    return c;
  }();
  return cell;
}

double percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const size_t k = std::min(values.size() - 1, static_cast<size_t>(p * (values.size() - 1) + 0.5));
  return values[k];
}

double statOf(const MotionResult& result, const char* name) {
  for (const auto& [key, value] : result.stats) {
    if (key == name) return value;
  }
  return 0.0;
}

template <class Plan>
void runQueries(benchmark::State& state, const CollisionWorld& world,
                const std::vector<MotionRequest>& queries, Plan&& plan) {
  std::vector<double> ms;
  int solved = 0, grid = 0, runs = 0;
  for (auto _ : state) {
    for (const MotionRequest& request : queries) {
      const auto t0 = std::chrono::steady_clock::now();
      const MotionResult result = plan(world, request);
      ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      solved += result.solved();
      grid += statOf(result, "grid_used") > 0.0;
      ++runs;
      benchmark::DoNotOptimize(result);
    }
  }
  state.counters["median_ms"] = percentile(ms, 0.5);
  state.counters["p95_ms"] = percentile(ms, 0.95);
  state.counters["max_ms"] = percentile(ms, 1.0);
  state.counters["solved"] = static_cast<double>(solved) / std::max(runs, 1);
  state.counters["grid_used"] = static_cast<double>(grid) / std::max(runs, 1);
}

MotionResult handey(const CollisionWorld& world, const MotionRequest& request) {
  return planThreePlusThree(world, request);
}

MotionResult rrtConnect(const CollisionWorld& world, const MotionRequest& request) {
  OmplOptions options;
  options.try_direct = true;  // as the 3+3 planner does: the comparison is of the searches
  return planOmpl(world, request, options);
}

void BM_ThreePlusThreeWorkcell(benchmark::State& state) {
  runQueries(state, *workcell().world, workcell().bare, handey);
}
BENCHMARK(BM_ThreePlusThreeWorkcell)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_ThreePlusThreeWorkcellHeld(benchmark::State& state) {
  runQueries(state, *workcell().world, workcell().held, handey);
}
BENCHMARK(BM_ThreePlusThreeWorkcellHeld)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_RrtConnectWorkcell(benchmark::State& state) {
  runQueries(state, *workcell().world, workcell().bare, rrtConnect);
}
BENCHMARK(BM_RrtConnectWorkcell)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_RrtConnectWorkcellHeld(benchmark::State& state) {
  runQueries(state, *workcell().world, workcell().held, rrtConnect);
}
BENCHMARK(BM_RrtConnectWorkcellHeld)->Unit(benchmark::kMillisecond)->Iterations(1);

// Only the queries that the direct segment does not solve: the 3-D search at work.
void BM_ThreePlusThreeWorkcellSearchOnly(benchmark::State& state) {
  static const std::vector<MotionRequest> hard = [] {
    std::vector<MotionRequest> out;
    for (const auto* set : {&workcell().bare, &workcell().held}) {
      for (const MotionRequest& r : *set) {
        if (workcell().world->checkSegment(r.start, r.goal, r.opening, r.held).collision) {
          out.push_back(r);
        }
      }
    }
    return out;
  }();
  state.counters["queries"] = static_cast<double>(hard.size());
  runQueries(state, *workcell().world, hard, handey);
}
BENCHMARK(BM_ThreePlusThreeWorkcellSearchOnly)->Unit(benchmark::kMillisecond)->Iterations(3);

// The first problems of every MotionBenchMaker UR5 scenario (motion_bench's runner: the same
// world for both planners, every path re-checked at 2 mm), the 3+3 planner and RRTConnect.
// The runner's table goes to standard output.
void BM_MbmSubset(benchmark::State& state) {
  const std::string dir = std::string(HANDEY_SHARED_DATA_DIR) + "/motion/mbm_ur5";
  if (!std::filesystem::exists(dir + "/ur5.urdf")) {
    state.SkipWithError("external data ../shared/data/motion/mbm_ur5 is absent");
    return;
  }
  MotionBenchOptions options;
  options.per_scenario = static_cast<int>(state.range(0));
  const std::vector<NamedPlanner> planners{{"handey", handey}, {"ompl:RRTConnect", rrtConnect}};
  MotionBenchReport report;
  for (auto _ : state) report = runMbmBench(dir, planners, options);
  for (const PlannerSummary& p : report.planners) {
    const std::string key = p.planner == "handey" ? "handey" : "rrt";
    state.counters[key + "_success"] = p.overall.success_rate;
    state.counters[key + "_median_ms"] = p.overall.median_ms;
    state.counters[key + "_p95_ms"] = p.overall.p95_ms;
    state.counters[key + "_median_length"] = p.overall.median_path_length;
  }
  std::printf("%s\n", motionBenchTable(report).c_str());
}
BENCHMARK(BM_MbmSubset)->Arg(10)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace handey

BENCHMARK_MAIN();
