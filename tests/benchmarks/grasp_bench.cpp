// Grasp planning: every candidate of a part with every check (opposite face, mutual
// visibility, width, the grasping range at 2 degrees against the part and a table, an IK hook).

#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "core/planning/grasp_planner.hpp"

namespace handey {
namespace {

// A 20-face part: an eight-step staircase profile (18 vertices, 160 x 80 mm, steps 20 mm
// deep and 10 mm high) extruded 30 mm.
PolyhedronPtr staircase() {
  std::vector<Eigen::Vector2d> profile = {{0.0, 0.0}, {0.16, 0.0}};
  for (int i = 1; i <= 8; ++i) {
    profile.emplace_back(0.16 - 0.02 * (i - 1), 0.01 * i);
    profile.emplace_back(0.16 - 0.02 * i, 0.01 * i);
  }
  return std::make_shared<const Polyhedron>(Polyhedron::extrudedPolygon(profile, 0.03));
}

GraspRequest benchRequest(const std::string& mesh) {
  GraspRequest request;
  request.part = mesh.empty() ? staircase()
                              : std::make_shared<const Polyhedron>(Polyhedron::loadMesh(
                                    std::string(HANDEY_MODELS_DIR) + "/" + mesh));
  // Standing on its bottom face (the profile's y = 0 side for the staircase).
  const Pose orientation(mesh.empty() ? Eigen::AngleAxisd(0.5 * M_PI, Eigen::Vector3d::UnitX())
                                      : Eigen::AngleAxisd::Identity());
  const double lift = -request.part->transformed(orientation).bounds().min().z();
  request.part_pose = Pose(Eigen::Translation3d(0.5, 0.0, lift)) * orientation;
  request.gripper.opening_max = 0.08;
  request.obstacles.push_back(
      {"table", std::make_shared<const Polyhedron>(Polyhedron::box({1.0, 1.0, 0.02})),
       Pose(Eigen::Translation3d(0.5, 0.0, -0.01))});
  request.reachable = [](const Pose& g) { return g.translation().norm() < 0.9; };
  return request;
}

void planAll(benchmark::State& state, const std::string& mesh) {
  const GraspRequest request = benchRequest(mesh);
  int valid = 0, total = 0;
  for (auto _ : state) {
    const GraspReport report = planGrasps(request);
    valid = report.valid_count;
    total = static_cast<int>(report.grasps.size());
    benchmark::DoNotOptimize(report.grasps.data());
  }
  state.counters["faces"] = static_cast<double>(request.part->faces().size());
  state.counters["candidates"] = total;
  state.counters["valid"] = valid;
}

void BM_GraspsStaircase20Faces(benchmark::State& state) { planAll(state, ""); }
void BM_GraspsTBlock(benchmark::State& state) { planAll(state, "parts/t_block.stl"); }
void BM_GraspsPartA(benchmark::State& state) { planAll(state, "parts/part_a.stl"); }
void BM_GraspsPartB(benchmark::State& state) { planAll(state, "parts/part_b.stl"); }
void BM_GraspsLBracket(benchmark::State& state) { planAll(state, "parts/l_bracket.stl"); }

BENCHMARK(BM_GraspsStaircase20Faces)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GraspsTBlock)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GraspsPartA)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GraspsPartB)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GraspsLBracket)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace handey

BENCHMARK_MAIN();
