// Speed of OMPL's RRTConnect through planOmpl in the Figure-1 workcell: 20 seeded random pairs
// of collision-free configurations (with and without part A held), and one query that must
// go around a block. Each benchmark iteration plans every pair once; the counters give the
// median and 95th percentile of the per-query time (planning and simplification, as
// MotionResult::time_ms reports it), the success rate, the median path length, the medians of
// the fixed cost of a call (setup_ms), of the simplification time and of the number of
// configurations checked.
// Run: ./build/tests/benchmarks/handey_ompl_bench

#include <benchmark/benchmark.h>

#include <algorithm>
#include <iostream>
#include <memory>
#include <random>

#include "core/collision/collision_world.hpp"
#include "core/planning/ompl_planner.hpp"
#include "core/world/scene_file.hpp"

namespace handey {
namespace {

constexpr unsigned kSeed = 20240611;
constexpr int kPairs = 20;

struct Cell {
  Scene scene;
  std::unique_ptr<CollisionWorld> world;
  std::unique_ptr<CollisionWorld> boxed;  // with a block across the detour query
  HeldPart held;
};

Cell& cell() {
  static Cell c = [] {
    Cell out;
    out.scene = loadScene(std::string(HANDEY_MODELS_DIR) + "/scenes/figure1.scene.json");
    out.world = std::make_unique<CollisionWorld>(makeCollisionWorld(out.scene));
    // A between the fingers, as in the collision benchmark.
    out.held = {"A", out.world->gripper().gripPointInTool() *
                         Pose(Eigen::Translation3d(-0.03, -0.008, -0.02))};
    Eigen::VectorXd middle(6);
    middle << 0.0, 0.5, -2.0, 0.0, 0.5, 0.0;
    Scene boxed = out.scene;
    Body block;
    block.name = "block";
    block.role = BodyRole::Obstacle;
    block.shape.kind = Shape::Kind::Box;
    block.shape.box = Eigen::Vector3d(0.2, 0.2, 0.2);
    block.pose = Pose(Eigen::Translation3d(out.world->arm().toolPose(middle).translation()));
    boxed.addBody(block);
    out.boxed = std::make_unique<CollisionWorld>(makeCollisionWorld(boxed));
    return out;
  }();
  return c;
}

// Uniform in the joint limits, kept when collision-free (with the held part, if any).
std::vector<MotionRequest> randomPairs(const CollisionWorld& world,
                                       const std::optional<HeldPart>& held) {
  std::mt19937 rng(kSeed);
  const ArmModel& arm = world.arm();
  auto sample = [&] {
    for (;;) {
      Eigen::VectorXd q(arm.dof());
      for (int i = 0; i < arm.dof(); ++i) {
        q[i] = std::uniform_real_distribution<double>(arm.joints()[i].lower,
                                                      arm.joints()[i].upper)(rng);
      }
      if (!world.check(q, 0.04, held).collision) return q;
    }
  };
  std::vector<MotionRequest> out;
  for (int i = 0; i < kPairs; ++i) {
    MotionRequest request;
    request.start = sample();
    request.goal = sample();
    request.opening = 0.04;
    request.held = held;
    request.seed = static_cast<std::uint64_t>(i) + 1;
    request.time_limit_s = 1.0;
    out.push_back(request);
  }
  return out;
}

double quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const size_t index =
      std::min(values.size() - 1, static_cast<size_t>(q * static_cast<double>(values.size())));
  return values[index];
}

void runQueries(benchmark::State& state, const CollisionWorld& world,
                const std::vector<MotionRequest>& requests, const OmplOptions& options) {
  std::vector<double> times, lengths, setup_times, simplify_times, checks;
  int solved = 0, total = 0;
  for (auto _ : state) {
    for (const MotionRequest& request : requests) {
      const MotionResult result = planOmpl(world, request, options);
      benchmark::DoNotOptimize(result.path.data());
      times.push_back(result.stage.timing.total_ms);
      for (const auto& [key, value] : result.stats) {
        if (key == "setup_ms") setup_times.push_back(value);
        if (key == "simplify_ms") simplify_times.push_back(value);
        if (key == "collision_checks") checks.push_back(value);
      }
      ++total;
      if (result.solved()) {
        ++solved;
        lengths.push_back(jointPathLength(result.path));
      }
    }
  }
  state.counters["queries"] = static_cast<double>(requests.size());
  state.counters["median_ms"] = quantile(times, 0.5);
  state.counters["p95_ms"] = quantile(times, 0.95);
  state.counters["success"] = total > 0 ? static_cast<double>(solved) / total : 0.0;
  state.counters["median_length_rad"] = quantile(lengths, 0.5);
  state.counters["median_setup_ms"] = quantile(setup_times, 0.5);
  state.counters["median_simplify_ms"] = quantile(simplify_times, 0.5);
  state.counters["median_checks"] = quantile(checks, 0.5);
}

void BM_RRTConnectRandomPairs(benchmark::State& state) {
  static const std::vector<MotionRequest> requests = randomPairs(*cell().world, std::nullopt);
  runQueries(state, *cell().world, requests, OmplOptions{});
}
BENCHMARK(BM_RRTConnectRandomPairs)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_RRTConnectRandomPairsHeldA(benchmark::State& state) {
  static const std::vector<MotionRequest> requests = randomPairs(*cell().world, cell().held);
  runQueries(state, *cell().world, requests, OmplOptions{});
}
BENCHMARK(BM_RRTConnectRandomPairsHeldA)->Unit(benchmark::kMillisecond)->Iterations(3);

// The same pairs with the straight segment tried first (OmplOptions::try_direct).
void BM_RRTConnectRandomPairsTryDirect(benchmark::State& state) {
  static const std::vector<MotionRequest> requests = randomPairs(*cell().world, std::nullopt);
  OmplOptions options;
  options.try_direct = true;
  runQueries(state, *cell().world, requests, options);
}
BENCHMARK(BM_RRTConnectRandomPairsTryDirect)->Unit(benchmark::kMillisecond)->Iterations(3);

// Swinging the arm about the base through a 20 cm block: 20 seeds of one query.
void BM_RRTConnectDetour(benchmark::State& state) {
  static const std::vector<MotionRequest> requests = [] {
    std::vector<MotionRequest> out;
    for (int i = 0; i < kPairs; ++i) {
      MotionRequest request;
      request.start = Eigen::VectorXd(6);
      request.start << -0.9, 0.5, -2.0, 0.0, 0.5, 0.0;
      request.goal = request.start;
      request.goal[0] = 0.9;
      request.seed = static_cast<std::uint64_t>(i) + 1;
      out.push_back(request);
    }
    return out;
  }();
  runQueries(state, *cell().boxed, requests, OmplOptions{});
}
BENCHMARK(BM_RRTConnectDetour)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
}  // namespace handey

BENCHMARK_MAIN();
