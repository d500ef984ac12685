// Geometry benchmarks: mesh import with face and edge extraction, face extraction alone,
// convex hull, mesh-mesh collision. Target: load + faces of featuretype.STL (3,476
// triangles) under 20 ms. Run: handey_geometry_bench (reports mean, median, stddev).

#include <benchmark/benchmark.h>

#include <filesystem>
#include <memory>
#include <string>

#include "core/collision/mesh_collision.hpp"
#include "core/geometry/polyhedron.hpp"

namespace {

std::string featureTypePath() {
  return std::string(HANDEY_SHARED_DATA_DIR) + "/parts/trimesh/featuretype.STL";
}

bool haveData(benchmark::State& state) {
  if (std::filesystem::exists(featureTypePath())) return true;
  state.SkipWithError(("external data absent: " + featureTypePath()).c_str());
  return false;
}

// Reading the STL with assimp, welding, faces, outlines, edges, mass properties.
void BM_LoadFeatureType(benchmark::State& state) {
  if (!haveData(state)) return;
  std::size_t faces = 0;
  for (auto _ : state) {
    const handey::Polyhedron part = handey::Polyhedron::loadMesh(featureTypePath());
    faces = part.faces().size();
    benchmark::DoNotOptimize(faces);
  }
  state.counters["faces"] = static_cast<double>(faces);
}
BENCHMARK(BM_LoadFeatureType)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(9)
    ->ReportAggregatesOnly(true);

// Face, outline and edge extraction alone (transformed() rebuilds them from the triangles).
void BM_FacesFeatureType(benchmark::State& state) {
  if (!haveData(state)) return;
  const handey::Polyhedron part = handey::Polyhedron::loadMesh(featureTypePath());
  for (auto _ : state) {
    const handey::Polyhedron again = part.transformed(handey::Pose::Identity());
    benchmark::DoNotOptimize(again.edges().data());
  }
}
BENCHMARK(BM_FacesFeatureType)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(9)
    ->ReportAggregatesOnly(true);

void BM_ConvexHullFeatureType(benchmark::State& state) {
  if (!haveData(state)) return;
  const handey::Polyhedron part = handey::Polyhedron::loadMesh(featureTypePath());
  for (auto _ : state) {
    const handey::Polyhedron hull = part.convexHull();
    benchmark::DoNotOptimize(hull.faces().data());
  }
}
BENCHMARK(BM_ConvexHullFeatureType)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(9)
    ->ReportAggregatesOnly(true);

// Includes building both bounding-volume hierarchies, as meshesCollide caches nothing.
void BM_MeshesCollideFeatureType(benchmark::State& state) {
  if (!haveData(state)) return;
  const handey::Polyhedron part = handey::Polyhedron::loadMesh(featureTypePath());
  handey::Pose moved = handey::Pose::Identity();
  moved.translation().x() = 0.3 * part.bounds().sizes().x();
  for (auto _ : state) {
    benchmark::DoNotOptimize(handey::meshesCollide(part, handey::Pose::Identity(), part, moved));
  }
}
BENCHMARK(BM_MeshesCollideFeatureType)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(9)
    ->ReportAggregatesOnly(true);

// The same query with both hierarchies built beforehand.
void BM_CollisionMeshFeatureType(benchmark::State& state) {
  if (!haveData(state)) return;
  const auto part =
      std::make_shared<const handey::Polyhedron>(handey::Polyhedron::loadMesh(featureTypePath()));
  const handey::CollisionMesh mesh(part);
  handey::Pose moved = handey::Pose::Identity();
  moved.translation().x() = 0.3 * part->bounds().sizes().x();
  for (auto _ : state) {
    benchmark::DoNotOptimize(mesh.collides(handey::Pose::Identity(), mesh, moved));
  }
}
BENCHMARK(BM_CollisionMeshFeatureType)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(9)
    ->ReportAggregatesOnly(true);

}  // namespace

BENCHMARK_MAIN();
