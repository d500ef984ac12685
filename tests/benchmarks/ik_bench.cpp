// Inverse kinematics speed: closed form, all branches, for the bundled arm and the UR5 (target
// under 5 us a call), and the numeric solver for comparison. Poses are FK of seeded random
// configurations inside the limits; the solver reuses one IkSolutions (as planners do).

#include <benchmark/benchmark.h>

#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "core/robot/ik.hpp"

namespace {

using handey::ArmModel;
using handey::ArmModelPtr;
using handey::IkSolutions;
using handey::IkSolver;
using handey::IkSolverPtr;
using handey::Pose;

ArmModelPtr load(const std::string& path, const std::string& tool,
                 std::map<std::string, std::string> packages = {}) {
  handey::UrdfOptions options;
  options.tool_link = tool;
  options.packages = std::move(packages);
  options.load_meshes = false;
  return ArmModel::loadUrdf(path, options);
}

std::vector<Pose> randomPoses(const ArmModel& arm, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<Pose> poses;
  for (int k = 0; k < n; ++k) {
    Eigen::VectorXd q(arm.dof());
    for (int i = 0; i < arm.dof(); ++i) {
      const auto& j = arm.joints()[static_cast<size_t>(i)];
      q[i] = std::uniform_real_distribution<double>(j.lower, j.upper)(rng);
    }
    poses.push_back(arm.toolPose(q));
  }
  return poses;
}

void runIk(benchmark::State& state, const ArmModelPtr& arm, const handey::IkOptions& options) {
  const IkSolverPtr solver = IkSolver::create(arm, options);
  const std::vector<Pose> poses = randomPoses(*arm, 1024, 1);
  IkSolutions sols;
  size_t k = 0, solutions = 0, calls = 0;
  for (auto _ : state) {
    solver->solve(poses[k], sols);
    benchmark::DoNotOptimize(sols.solutions.data());
    solutions += sols.size();
    ++calls;
    k = (k + 1) % poses.size();
  }
  state.counters["solutions_per_call"] = double(solutions) / double(calls);
  state.SetLabel(solver->kindName());
}

std::string shared(const std::string& relative) {
  const std::string p = std::string(HANDEY_SHARED_DATA_DIR) + "/" + relative;
  return std::filesystem::exists(p) ? p : std::string();
}

void BM_IkBundledArmAllBranches(benchmark::State& state) {
  runIk(state, load(std::string(HANDEY_MODELS_DIR) + "/robots/puma560/puma560.urdf", "tool0"), {});
}
BENCHMARK(BM_IkBundledArmAllBranches);

void BM_IkUr5AllBranches(benchmark::State& state) {
  const std::string path =
      shared("robots/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf");
  if (path.empty()) {
    state.SkipWithError("../shared/data is absent");
    return;
  }
  runIk(state, load(path, "tool0", {{"example-robot-data", shared("robots/example-robot-data")}}),
        {});
}
BENCHMARK(BM_IkUr5AllBranches);

void BM_IkBundledArmNumeric(benchmark::State& state) {
  handey::IkOptions options;
  options.method = handey::IkOptions::Method::Numeric;
  runIk(state, load(std::string(HANDEY_MODELS_DIR) + "/robots/puma560/puma560.urdf", "tool0"),
        options);
}
BENCHMARK(BM_IkBundledArmNumeric)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
