// Localization of part A in the Figure-1 workcell's 640x480 depth map (with its clutter and
// the scene's noise): the whole locate() (edges, matching, verification, refinement), one
// thread; and a second look at part B lying with its groove against the table (choosing the
// turn among the two half-turned candidates, then deciding on the map of the part shown),
// beside the locate() of the same first map. Run: handey_localizer_bench. The many-scene suite
// is `handey-cli bench locate`.

#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <limits>
#include <string>

#include "bench/locate_bench.hpp"
#include "core/perception/localizer.hpp"
#include "core/perception/range_finder_sim.hpp"
#include "core/perception/second_look.hpp"
#include "core/robot/gripper.hpp"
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

// Part B upside down in the V-area (groove against the table), the rest of Figure 1 without
// part A and its clutter: the first map cannot tell it from its half turn.
struct GrooveDown {
  handey::Scene scene;
  handey::PolyhedronPtr model;
  handey::Pose truth = handey::Pose::Identity();
  handey::DepthMap map;
  handey::LocateOptions options;

  GrooveDown() {
    scene = handey::loadScene(std::string(HANDEY_MODELS_DIR) + "/scenes/figure1.scene.json");
    for (const char* c : {"clutter_1", "clutter_2", "clutter_3", "A"}) scene.removeBody(c);
    for (const handey::BenchPart& part :
         handey::loadBundledParts(std::string(HANDEY_MODELS_DIR) + "/parts")) {
      if (part.name == "part_b") model = part.model;
    }
    truth.linear() = (Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()) *
                      Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitX()))
                         .toRotationMatrix();
    double lowest = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& v : model->vertices()) {
      lowest = std::min(lowest, (truth.linear() * v).z());
    }
    truth.translation() = Eigen::Vector3d(0.49, 0.06, -lowest);
    handey::Body body;
    body.name = "P";
    body.role = handey::BodyRole::Part;
    body.shape.kind = handey::Shape::Kind::Mesh;
    body.shape.mesh = std::string(HANDEY_MODELS_DIR) + "/parts/part_b.stl";
    body.pose = truth;
    scene.addBody(body);
    map = handey::renderDepth(scene, handey::CameraModel::fromRangeFinder(scene.range_finder));
    options.noise_sigma = std::max(scene.range_finder.noise_sigma, 5e-4);
    options.use_region = true;
    options.resting_on_support = true;
    options.region = {scene.v_area.min, scene.v_area.max};
  }
};

void BM_LocatePartBGrooveDown(benchmark::State& state) {
  const GrooveDown g;
  const handey::Localizer localizer(g.model);
  size_t alternatives = 0;
  for (auto _ : state) {
    const handey::LocateReport report = localizer.locate(g.map, g.options);
    alternatives = report.alternatives.size();
    benchmark::DoNotOptimize(alternatives);
  }
  state.counters["alternatives"] = static_cast<double>(alternatives);
}
BENCHMARK(BM_LocatePartBGrooveDown)->Unit(benchmark::kMillisecond);

void BM_SecondLookPartBGrooveDown(benchmark::State& state) {
  const GrooveDown g;
  const handey::Localizer localizer(g.model);
  const handey::LocateReport report = localizer.locate(g.map, g.options);
  const std::vector<handey::Pose> candidates = handey::lookCandidates(report);
  handey::SecondLookOptions plan_options;
  plan_options.show_point = handey::showPointAbove(g.map, g.options.region, 0.12);
  plan_options.symmetries = localizer.symmetries();
  plan_options.held =
      handey::gripperHolding(handey::Gripper(g.scene.gripper), *g.model, candidates.front()).solids;
  // The map of the part shown, taken once: the sensor is not what is measured.
  const handey::CameraModel camera = handey::CameraModel::fromRangeFinder(g.scene.range_finder);
  const handey::SecondLookPlan once =
      handey::planSecondLook(localizer, candidates, camera, plan_options);
  std::vector<handey::SimMesh> world = handey::movedBy(plan_options.held, once.motion);
  world.push_back({g.model, once.motion * g.truth, false});
  handey::RangeSimOptions sim;
  sim.noise_sigma = g.scene.range_finder.noise_sigma;
  const handey::DepthMap second =
      handey::RangeFinderSim(world, sim.noise_sigma).render(camera, sim);
  handey::ResolveOptions resolve;
  resolve.noise_sigma = g.options.noise_sigma;
  bool settled = false;
  for (auto _ : state) {
    const handey::SecondLookPlan plan =
        handey::planSecondLook(localizer, candidates, camera, plan_options);
    const handey::SecondLookVerdict verdict = handey::resolveSecondLook(
        localizer, candidates, plan.motion, second, resolve, plan_options.held);
    settled = verdict.decisive;
    benchmark::DoNotOptimize(settled);
  }
  state.counters["candidates"] = static_cast<double>(candidates.size());
  state.counters["settled"] = settled ? 1 : 0;
}
BENCHMARK(BM_SecondLookPartBGrooveDown)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
