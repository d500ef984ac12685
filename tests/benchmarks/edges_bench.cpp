// Edges and 3-D segments of one 640x480 depth map of the Figure-1 workcell (1 mm noise):
// the whole extraction (what the localizer pays per map) and its two stages.
// Run: handey_edges_bench.

#include <benchmark/benchmark.h>

#include <string>

#include "core/perception/edges.hpp"
#include "core/perception/range_finder_sim.hpp"
#include "core/world/scene_file.hpp"

namespace {

const handey::DepthMap& figure1Map() {
  static const handey::DepthMap map = [] {
    const handey::Scene scene =
        handey::loadScene(std::string(HANDEY_MODELS_DIR) + "/scenes/figure1.scene.json");
    handey::RangeSimOptions options;
    options.noise_sigma = 0.001;
    options.seed = 1;
    return handey::renderDepth(scene, handey::CameraModel::fromRangeFinder(scene.range_finder),
                               options);
  }();
  return map;
}

void BM_ExtractSegments(benchmark::State& state) {
  const handey::DepthMap& map = figure1Map();
  size_t segments = 0;
  for (auto _ : state) {
    const std::vector<handey::Segment3> segs = handey::extractSegments(map);
    segments = segs.size();
    benchmark::DoNotOptimize(segs.data());
  }
  state.counters["segments"] = static_cast<double>(segments);
}
BENCHMARK(BM_ExtractSegments)->Unit(benchmark::kMillisecond);

void BM_DetectEdges(benchmark::State& state) {
  const handey::DepthMap& map = figure1Map();
  for (auto _ : state) {
    const handey::EdgeMap edges = handey::detectEdges(map);
    benchmark::DoNotOptimize(edges.kind.data());
  }
}
BENCHMARK(BM_DetectEdges)->Unit(benchmark::kMillisecond);

void BM_FitSegments(benchmark::State& state) {
  const handey::DepthMap& map = figure1Map();
  const handey::EdgeMap edges = handey::detectEdges(map);
  for (auto _ : state) {
    const std::vector<handey::Segment3> segs = handey::fitSegments(map, edges);
    benchmark::DoNotOptimize(segs.data());
  }
}
BENCHMARK(BM_FitSegments)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
