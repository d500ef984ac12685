// Simulated range finder: one 640x480 depth map of the Figure-1 workcell, building the Embree
// scene each time (renderDepth) and reusing a prebuilt one (RangeFinderSim::render), the case
// of the localization benchmark's hundreds of maps. Run: handey_range_sim_bench.

#include <benchmark/benchmark.h>

#include <string>

#include "core/perception/range_finder_sim.hpp"
#include "core/world/scene_file.hpp"

namespace {

const handey::Scene& figure1() {
  static const handey::Scene scene =
      handey::loadScene(std::string(HANDEY_MODELS_DIR) + "/scenes/figure1.scene.json");
  return scene;
}

void BM_RenderDepthBuildingTheScene(benchmark::State& state) {
  const handey::Scene& scene = figure1();
  const handey::CameraModel camera = handey::CameraModel::fromRangeFinder(scene.range_finder);
  int valid = 0;
  for (auto _ : state) {
    const handey::DepthMap map = handey::renderDepth(scene, camera);
    valid = map.validCount();
    benchmark::DoNotOptimize(valid);
  }
  state.counters["valid_pixels"] = valid;
}
BENCHMARK(BM_RenderDepthBuildingTheScene)->Unit(benchmark::kMillisecond);

void BM_RenderDepthPrebuiltScene(benchmark::State& state) {
  const handey::Scene& scene = figure1();
  const handey::CameraModel camera = handey::CameraModel::fromRangeFinder(scene.range_finder);
  const handey::RangeFinderSim sim(scene);
  uint64_t seed = 1;
  int valid = 0;
  for (auto _ : state) {
    handey::RangeSimOptions options;
    options.seed = seed++;
    const handey::DepthMap map = sim.render(camera, options);
    valid = map.validCount();
    benchmark::DoNotOptimize(valid);
  }
  state.counters["valid_pixels"] = valid;
}
BENCHMARK(BM_RenderDepthPrebuiltScene)->Unit(benchmark::kMillisecond);

void BM_RenderDepthPrebuiltNoiseless(benchmark::State& state) {
  const handey::Scene& scene = figure1();
  const handey::CameraModel camera = handey::CameraModel::fromRangeFinder(scene.range_finder);
  const handey::RangeFinderSim sim(scene);
  handey::RangeSimOptions options;
  options.noise_sigma = 0;
  for (auto _ : state) {
    const handey::DepthMap map = sim.render(camera, options);
    benchmark::DoNotOptimize(map.data().data());
  }
}
BENCHMARK(BM_RenderDepthPrebuiltNoiseless)->Unit(benchmark::kMillisecond);

void BM_BuildEmbreeScene(benchmark::State& state) {
  const handey::Scene& scene = figure1();
  for (auto _ : state) {
    handey::RangeFinderSim sim(scene);
    benchmark::DoNotOptimize(sim);
  }
}
BENCHMARK(BM_BuildEmbreeScene)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
