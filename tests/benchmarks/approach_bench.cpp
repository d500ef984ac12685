// One approach plan in the grasp plane (target: under 20 ms): part A of the Figure-1
// workcell grasped from above by its long sides, obstacles the whole 640x480 depth map
// (300k points), and the same grasp with a bar across the way that forces a detour.
// Run: handey_approach_bench.

#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <cmath>
#include <string>

#include "core/perception/range_finder_sim.hpp"
#include "core/planning/approach_planner.hpp"
#include "core/world/scene_file.hpp"

namespace {

handey::ApproachRequest figure1Request() {
  const handey::Scene scene =
      handey::loadScene(std::string(HANDEY_MODELS_DIR) + "/scenes/figure1.scene.json");
  const handey::DepthMap map =
      handey::renderDepth(scene, handey::CameraModel::fromRangeFinder(scene.range_finder));
  handey::ApproachRequest rq;
  rq.gripper = scene.gripper;
  rq.points = handey::depthMapPoints(map);
  const handey::Pose a = scene.body("A").pose;
  const double yaw = std::atan2(a.linear()(1, 0), a.linear()(0, 0));
  rq.grasp = handey::Pose::Identity();
  rq.grasp.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                      Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  rq.grasp.translation() = a * Eigen::Vector3d(0.030, 0.008, 0.030);
  rq.opening = 0.052;
  rq.region = scene.v_area;
  return rq;
}

void report(benchmark::State& state, const handey::ApproachRequest& rq) {
  handey::ApproachReport r;
  for (auto _ : state) {
    r = handey::planApproach(rq);
    benchmark::DoNotOptimize(r.ok);
  }
  state.counters["ok"] = r.ok ? 1 : 0;
  state.counters["points"] = static_cast<double>(rq.points.size());
  state.counters["slab_points"] = r.obstacle_points;
  state.counters["path"] = static_cast<double>(r.path.size());
  state.counters["escapes"] = r.escapes;
}

void BM_ApproachFigure1(benchmark::State& state) { report(state, figure1Request()); }
BENCHMARK(BM_ApproachFigure1)->Unit(benchmark::kMillisecond);

void BM_ApproachFigure1AroundABar(benchmark::State& state) {
  handey::ApproachRequest rq = figure1Request();
  // A bar 2 cm wide floating across the grasp plane 12 cm above the grasp.
  const Eigen::Vector3d above = rq.grasp.translation() + Eigen::Vector3d(0, 0, 0.12);
  const Eigen::Vector3d along = rq.grasp.linear().col(1);  // the plane's normal
  const Eigen::Vector3d across = rq.grasp.linear().col(0);
  for (double s = -0.1; s <= 0.1; s += 0.002)
    for (double t = -0.01; t <= 0.01; t += 0.002)
      for (double h = 0.0; h <= 0.02; h += 0.01)
        rq.points.push_back(above + s * along + t * across + Eigen::Vector3d(0, 0, h));
  report(state, rq);
}
BENCHMARK(BM_ApproachFigure1AroundABar)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
