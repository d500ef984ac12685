// Speed of the collision world: one full check (arm links, gripper, held part A against the
// modelled Figure-1 workcell, self-collision included), clearance, and segment checks; the
// bundled PUMA-class arm and the UR5 with its real meshes in the same workcell; the
// MotionBenchMaker UR5 (Robotiq hand merged into its last link) in one of its problems; and
// the cost of building a world when one for the same arm model exists already.
// Run: ./build/tests/benchmarks/handey_collision_bench (figures are medians of repetitions).

#include <benchmark/benchmark.h>

#include <filesystem>
#include <iostream>
#include <memory>
#include <random>

#include "bench/mbm_import.hpp"
#include "core/collision/collision_world.hpp"
#include "core/world/scene_file.hpp"

namespace handey {
namespace {

constexpr unsigned kSeed = 7;

struct Cell {
  Scene scene;
  std::unique_ptr<CollisionWorld> world;
  HeldPart held;
  std::vector<Eigen::VectorXd> free_configs;  // collision-free with the held part
};

// A held at the grip point, its centre roughly between the fingers.
HeldPart heldA(const CollisionWorld& world) {
  return {"A",
          world.gripper().gripPointInTool() * Pose(Eigen::Translation3d(-0.03, -0.008, -0.02))};
}

void sampleFree(Cell& cell, int count) {
  std::mt19937 rng(kSeed);
  const ArmModel& arm = cell.world->arm();
  int attempts = 0;
  while (static_cast<int>(cell.free_configs.size()) < count && attempts++ < 200000) {
    Eigen::VectorXd q(arm.dof());
    for (int i = 0; i < arm.dof(); ++i) {
      const double lo = std::max(arm.joints()[i].lower, -M_PI);
      const double hi = std::min(arm.joints()[i].upper, M_PI);
      q[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
    }
    if (!cell.world->check(q, 0.04, cell.held).collision) cell.free_configs.push_back(q);
  }
}

Cell& puma() {
  static Cell cell = [] {
    Cell c;
    c.scene = loadScene(std::string(HANDEY_MODELS_DIR) + "/scenes/figure1.scene.json");
    c.world = std::make_unique<CollisionWorld>(makeCollisionWorld(c.scene));
    c.held = heldA(*c.world);
    sampleFree(c, 256);
    return c;
  }();
  return cell;
}

// The UR5 of example-robot-data standing on the pedestal where the PUMA stands; null when
// the external data is absent.
std::unique_ptr<Cell> makeUr5(const CollisionWorldOptions& world_options) {
  const std::string root = std::string(HANDEY_SHARED_DATA_DIR) + "/robots/example-robot-data";
  const std::string urdf = root + "/robots/ur_description/urdf/ur5_robot.urdf";
  if (!std::filesystem::exists(urdf)) return nullptr;
  auto c = std::make_unique<Cell>();
  c->scene = loadScene(std::string(HANDEY_MODELS_DIR) + "/scenes/figure1.scene.json");
  UrdfOptions options;
  options.packages["example-robot-data"] = root;
  options.tool_link = "tool0";
  options.srdf = root + "/robots/ur_description/srdf/ur5.srdf";
  options.base_pose = Pose(Eigen::Translation3d(0.0, 0.0, 0.101));  // on the pedestal top
  c->world = std::make_unique<CollisionWorld>(ArmModel::loadUrdf(urdf, options),
                                              Gripper(c->scene.gripper), c->scene, world_options);
  c->held = heldA(*c->world);
  sampleFree(*c, 256);
  return c;
}

Cell* ur5() {
  static std::unique_ptr<Cell> cell = makeUr5({});
  return cell.get();
}

// The same with every link mesh replaced by its convex hull (CollisionWorldOptions).
Cell* ur5Hulls() {
  static std::unique_ptr<Cell> cell = [] {
    CollisionWorldOptions options;
    options.link_convex_hulls = true;
    return makeUr5(options);
  }();
  return cell.get();
}

Eigen::VectorXd home(const Cell& cell) {
  return Eigen::Map<const Eigen::VectorXd>(cell.scene.robot.home.data(), 6);
}

Eigen::VectorXd graspA() {
  Eigen::VectorXd q(6);
  q << 0.230, 0.227, -3.116, 0.000, -0.253, -0.270;
  return q;
}

void runCheck(benchmark::State& state, const Cell& cell, const std::vector<Eigen::VectorXd>& qs,
              const std::optional<HeldPart>& held, const CollisionQuery& query = {}) {
  size_t i = 0;
  int collisions = 0;
  for (auto _ : state) {
    const CollisionReport r = cell.world->check(qs[i], 0.04, held, query);
    collisions += r.collision;
    benchmark::DoNotOptimize(r);
    if (++i == qs.size()) i = 0;
  }
  state.counters["colliding"] = static_cast<double>(collisions) / state.iterations();
}

void BM_PumaCheckHome(benchmark::State& state) {
  runCheck(state, puma(), {home(puma())}, puma().held);
}
BENCHMARK(BM_PumaCheckHome)->Repetitions(9)->ReportAggregatesOnly(true);

// Gripper down at A on the table, A held 5 mm above its place: the tightest free case.
void BM_PumaCheckAtGraspOfA(benchmark::State& state) {
  Cell& cell = puma();
  const Pose tool = cell.world->arm().toolPose(graspA());
  Pose a = cell.scene.body("A").pose;
  a.translation().z() += 0.005;
  runCheck(state, cell, {graspA()}, HeldPart{"A", tool.inverse() * a});
}
BENCHMARK(BM_PumaCheckAtGraspOfA)->Repetitions(9)->ReportAggregatesOnly(true);

// 256 seeded collision-free configurations, A held (every pair goes through the broad phase
// and nothing exits early).
void BM_PumaCheckRandomFree(benchmark::State& state) {
  runCheck(state, puma(), puma().free_configs, puma().held);
}
BENCHMARK(BM_PumaCheckRandomFree)->Repetitions(9)->ReportAggregatesOnly(true);

// 5000 seeded configurations uniform in the joint limits (clipped to [-pi, pi]), A held:
// colliding ones included, as a sampling planner draws them.
void BM_PumaCheckRandom(benchmark::State& state) {
  static const std::vector<Eigen::VectorXd> configs = [] {
    std::mt19937 rng(kSeed + 1);
    const ArmModel& arm = puma().world->arm();
    std::vector<Eigen::VectorXd> qs;
    for (int k = 0; k < 5000; ++k) {
      Eigen::VectorXd q(arm.dof());
      for (int i = 0; i < arm.dof(); ++i) {
        const double lo = std::max(arm.joints()[i].lower, -M_PI);
        const double hi = std::min(arm.joints()[i].upper, M_PI);
        q[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
      }
      qs.push_back(q);
    }
    return qs;
  }();
  runCheck(state, puma(), configs, puma().held);
}
BENCHMARK(BM_PumaCheckRandom)->Repetitions(9)->ReportAggregatesOnly(true);

void BM_PumaClearanceRandomFree(benchmark::State& state) {
  CollisionQuery query;
  query.want_clearance = true;
  runCheck(state, puma(), puma().free_configs, puma().held, query);
}
BENCHMARK(BM_PumaClearanceRandomFree)->Repetitions(5)->ReportAggregatesOnly(true);

// Free segments of 0.2 rad per joint between seeded free configurations at 5 mm resolution.
void BM_PumaSegment(benchmark::State& state) {
  Cell& cell = puma();
  std::vector<std::pair<Eigen::VectorXd, Eigen::VectorXd>> segments;
  std::mt19937 rng(kSeed);
  std::uniform_real_distribution<double> step(-0.2, 0.2);
  for (const Eigen::VectorXd& q : cell.free_configs) {
    Eigen::VectorXd q_b = q;
    for (int j = 0; j < 6; ++j) q_b[j] += step(rng);
    if (!cell.world->checkSegment(q, q_b, 0.04, cell.held).collision) segments.emplace_back(q, q_b);
  }
  size_t i = 0;
  long checked = 0;
  for (auto _ : state) {
    const SegmentReport r =
        cell.world->checkSegment(segments[i].first, segments[i].second, 0.04, cell.held);
    checked += r.checked;
    benchmark::DoNotOptimize(r);
    if (++i == segments.size()) i = 0;
  }
  state.counters["configs_per_segment"] = static_cast<double>(checked) / state.iterations();
}
BENCHMARK(BM_PumaSegment)->Repetitions(5)->ReportAggregatesOnly(true);

void BM_Ur5CheckRandomFree(benchmark::State& state) {
  Cell* cell = ur5();
  if (!cell) {
    state.SkipWithError("external data ../shared/data/robots/example-robot-data is absent");
    return;
  }
  runCheck(state, *cell, cell->free_configs, cell->held);
}
BENCHMARK(BM_Ur5CheckRandomFree)->Repetitions(9)->ReportAggregatesOnly(true);

void BM_Ur5HullsCheckRandomFree(benchmark::State& state) {
  Cell* cell = ur5Hulls();
  if (!cell) {
    state.SkipWithError("external data ../shared/data/robots/example-robot-data is absent");
    return;
  }
  runCheck(state, *cell, cell->free_configs, cell->held);
}
BENCHMARK(BM_Ur5HullsCheckRandomFree)->Repetitions(9)->ReportAggregatesOnly(true);

void BM_Ur5CheckReadyPose(benchmark::State& state) {
  Cell* cell = ur5();
  if (!cell) {
    state.SkipWithError("external data ../shared/data/robots/example-robot-data is absent");
    return;
  }
  // Upper arm up, forearm forward, tool pointing down over the V-area.
  Eigen::VectorXd q(6);
  q << 0.0, -1.2, 1.2, -1.5707963267948966, -1.5707963267948966, 0.0;
  runCheck(state, *cell, {q}, cell->held);
}
BENCHMARK(BM_Ur5CheckReadyPose)->Repetitions(9)->ReportAggregatesOnly(true);

void BM_Ur5ClearanceRandomFree(benchmark::State& state) {
  Cell* cell = ur5();
  if (!cell) {
    state.SkipWithError("external data ../shared/data/robots/example-robot-data is absent");
    return;
  }
  CollisionQuery query;
  query.want_clearance = true;
  runCheck(state, *cell, cell->free_configs, cell->held, query);
}
BENCHMARK(BM_Ur5ClearanceRandomFree)->Repetitions(3)->ReportAggregatesOnly(true);

// ---- MotionBenchMaker UR5 (../shared/data/motion/mbm_ur5) ---------------------------------

struct MbmCell {
  MbmProblem problem;
  std::unique_ptr<CollisionWorld> world;
  std::vector<Eigen::VectorXd> configs;       // seeded, uniform in [-pi, pi]^6
  std::vector<Eigen::VectorXd> free_configs;  // those of them that are free
};

std::unique_ptr<MbmCell> makeMbm(bool hulls) {
  const std::string dir = std::string(HANDEY_SHARED_DATA_DIR) + "/motion/mbm_ur5";
  if (!std::filesystem::exists(dir + "/problems.tar.bz2")) return nullptr;
  auto c = std::make_unique<MbmCell>();
  for (const MbmProblemRef& ref : listMbmProblems(dir)) {
    if (ref.scenario == "table_pick_ur5" && ref.index == 1) c->problem = loadMbmProblem(ref, dir);
  }
  c->world = std::make_unique<CollisionWorld>(makeMbmWorld(c->problem));
  if (hulls) {
    CollisionWorldOptions options = c->problem.options;
    options.link_convex_hulls = true;
    c->world = std::make_unique<CollisionWorld>(
        c->world->armPtr(), Gripper(c->problem.scene.gripper), c->problem.scene, options);
  }
  std::mt19937 rng(kSeed);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  for (int k = 0; k < 5000; ++k) {
    Eigen::VectorXd q(6);
    for (int j = 0; j < 6; ++j) q[j] = angle(rng);
    c->configs.push_back(q);
    if (!c->world->check(q, -1.0).collision) c->free_configs.push_back(q);
  }
  return c;
}

MbmCell* mbm() {
  static std::unique_ptr<MbmCell> cell = makeMbm(false);
  return cell.get();
}

// The same with every non-convex link mesh replaced by its convex hull (conservative).
MbmCell* mbmHulls() {
  static std::unique_ptr<MbmCell> cell = makeMbm(true);
  return cell.get();
}

#define HANDEY_MBM_OR_SKIP(cell, make)                                            \
  MbmCell* cell = make();                                                         \
  if (!cell) {                                                                    \
    state.SkipWithError("external data ../shared/data/motion/mbm_ur5 is absent"); \
    return;                                                                       \
  }

// table_pick_ur5 problem 1, 5000 seeded configurations (about a third collide).
void BM_MbmCheckRandom(benchmark::State& state) {
  HANDEY_MBM_OR_SKIP(cell, mbm);
  size_t i = 0;
  int collisions = 0;
  for (auto _ : state) {
    const CollisionReport r = cell->world->check(cell->configs[i], -1.0);
    collisions += r.collision;
    benchmark::DoNotOptimize(r);
    if (++i == cell->configs.size()) i = 0;
  }
  state.counters["colliding"] = static_cast<double>(collisions) / state.iterations();
}
BENCHMARK(BM_MbmCheckRandom)->Repetitions(9)->ReportAggregatesOnly(true);

void BM_MbmHullsCheckRandom(benchmark::State& state) {
  HANDEY_MBM_OR_SKIP(cell, mbmHulls);
  size_t i = 0;
  int collisions = 0;
  for (auto _ : state) {
    const CollisionReport r = cell->world->check(cell->configs[i], -1.0);
    collisions += r.collision;
    benchmark::DoNotOptimize(r);
    if (++i == cell->configs.size()) i = 0;
  }
  state.counters["colliding"] = static_cast<double>(collisions) / state.iterations();
}
BENCHMARK(BM_MbmHullsCheckRandom)->Repetitions(9)->ReportAggregatesOnly(true);

void BM_MbmCheckRandomFree(benchmark::State& state) {
  HANDEY_MBM_OR_SKIP(cell, mbm);
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(cell->world->check(cell->free_configs[i], -1.0));
    if (++i == cell->free_configs.size()) i = 0;
  }
}
BENCHMARK(BM_MbmCheckRandomFree)->Repetitions(9)->ReportAggregatesOnly(true);

// Free segments of 0.2 rad per joint at 5 mm resolution, as the planners ask them.
void BM_MbmSegment(benchmark::State& state) {
  HANDEY_MBM_OR_SKIP(cell, mbm);
  std::vector<std::pair<Eigen::VectorXd, Eigen::VectorXd>> segments;
  std::mt19937 rng(kSeed);
  std::uniform_real_distribution<double> step(-0.2, 0.2);
  for (size_t k = 0; k < cell->free_configs.size() && segments.size() < 256; ++k) {
    Eigen::VectorXd q_b = cell->free_configs[k];
    for (int j = 0; j < 6; ++j) q_b[j] += step(rng);
    if (!cell->world->checkSegment(cell->free_configs[k], q_b, -1.0).collision) {
      segments.emplace_back(cell->free_configs[k], q_b);
    }
  }
  size_t i = 0;
  long checked = 0;
  for (auto _ : state) {
    const SegmentReport r = cell->world->checkSegment(segments[i].first, segments[i].second, -1.0);
    checked += r.checked;
    benchmark::DoNotOptimize(r);
    if (++i == segments.size()) i = 0;
  }
  state.counters["configs_per_segment"] = static_cast<double>(checked) / state.iterations();
}
BENCHMARK(BM_MbmSegment)->Repetitions(5)->ReportAggregatesOnly(true);

// A world for the problem when one for the same (shared) arm model was built before: what
// the motion benchmark pays for every scenario.
void BM_MbmWorldBuild(benchmark::State& state) {
  HANDEY_MBM_OR_SKIP(cell, mbm);
  for (auto _ : state) benchmark::DoNotOptimize(makeMbmWorld(cell->problem));
}
BENCHMARK(BM_MbmWorldBuild)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true)
    ->Unit(benchmark::kMillisecond);

void BM_PumaWorldBuild(benchmark::State& state) {
  Cell& cell = puma();
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        CollisionWorld(cell.world->armPtr(), cell.world->gripper(), cell.scene));
  }
}
BENCHMARK(BM_PumaWorldBuild)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace handey

BENCHMARK_MAIN();
