// Localization of part A in the Figure-1 workcell's 640x480 depth map (with its clutter and
// the scene's noise): the whole locate() (edges, matching, verification, refinement), one
// thread. Run: handey_localizer_bench. The many-scene suite is `handey-cli bench locate`.

#include <benchmark/benchmark.h>

#include <string>

#include "core/perception/localizer.hpp"
#include "core/perception/range_finder_sim.hpp"
#include "core/world/scene_file.hpp"

namespace {

void BM_LocatePartAFigure1(benchmark::State& state) {
  const handey::Scene scene =
      handey::loadScene(std::string(HANDEY_MODELS_DIR) + "/scenes/figure1.scene.json");
  const handey::DepthMap map =
      handey::renderDepth(scene, handey::CameraModel::fromRangeFinder(scene.range_finder));
  const handey::Localizer localizer(scene.body("A").geometry);
  handey::LocateOptions options;
  options.noise_sigma = scene.range_finder.noise_sigma;
  options.use_region = true;
  options.region = {scene.v_area.min, scene.v_area.max};
  bool found = false;
  int verified = 0;
  for (auto _ : state) {
    const handey::LocateReport report = localizer.locate(map, options);
    found = report.found;
    verified = report.hypotheses_verified;
    benchmark::DoNotOptimize(found);
  }
  state.counters["found"] = found ? 1 : 0;
  state.counters["score"] = localizer.locate(map, options).best_score_seen;
  state.counters["verified"] = verified;
}
BENCHMARK(BM_LocatePartAFigure1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
