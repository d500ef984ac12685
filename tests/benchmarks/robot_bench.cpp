// Arm kinematics benchmarks: tool pose, all link poses and the Jacobian of the UR5 (its
// published URDF) and of the bundled PUMA 560. Target: toolPose under 1 us on a 6-dof arm.
// Also the time to load the UR5 with its meshes. Run: handey_robot_bench.

#include <benchmark/benchmark.h>

#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "core/robot/arm_model.hpp"

namespace {

using handey::ArmModel;
using handey::ArmModelPtr;

std::string ur5Path() {
  return std::string(HANDEY_SHARED_DATA_DIR) +
         "/robots/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf";
}

std::string pumaPath() { return std::string(HANDEY_MODELS_DIR) + "/robots/puma560/puma560.urdf"; }

ArmModelPtr loadArm(const std::string& which, bool meshes = false) {
  handey::UrdfOptions options;
  options.load_meshes = meshes;
  if (which == "ur5") {
    if (!std::filesystem::exists(ur5Path())) return nullptr;
    options.packages["example-robot-data"] =
        std::string(HANDEY_SHARED_DATA_DIR) + "/robots/example-robot-data";
    options.tool_link = "tool0";
    return ArmModel::loadUrdf(ur5Path(), options);
  }
  if (!std::filesystem::exists(pumaPath())) return nullptr;
  return ArmModel::loadUrdf(pumaPath(), options);
}

// 1024 seeded configurations, cycled through so the branch predictor sees varied angles.
std::vector<Eigen::VectorXd> configurations(int dof) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  std::vector<Eigen::VectorXd> qs(1024, Eigen::VectorXd(dof));
  for (auto& q : qs) {
    for (int i = 0; i < dof; ++i) q[i] = u(rng);
  }
  return qs;
}

ArmModelPtr armOrSkip(benchmark::State& state, const std::string& which) {
  ArmModelPtr arm = loadArm(which);
  if (!arm)
    state.SkipWithError(("model absent: " + (which == "ur5" ? ur5Path() : pumaPath())).c_str());
  return arm;
}

void BM_ToolPose(benchmark::State& state, const std::string& which) {
  const ArmModelPtr arm = armOrSkip(state, which);
  if (!arm) return;
  const auto qs = configurations(arm->dof());
  size_t k = 0;
  for (auto _ : state) {
    handey::Pose pose = arm->toolPose(qs[k++ & 1023]);
    benchmark::DoNotOptimize(pose);
  }
}

void BM_LinkPoses(benchmark::State& state, const std::string& which) {
  const ArmModelPtr arm = armOrSkip(state, which);
  if (!arm) return;
  const auto qs = configurations(arm->dof());
  std::vector<handey::Pose> poses;
  size_t k = 0;
  for (auto _ : state) {
    arm->linkPoses(qs[k++ & 1023], poses);  // reused buffer: what a collision checker does
    benchmark::DoNotOptimize(poses.data());
  }
}

void BM_LinkPosesAllocating(benchmark::State& state, const std::string& which) {
  const ArmModelPtr arm = armOrSkip(state, which);
  if (!arm) return;
  const auto qs = configurations(arm->dof());
  size_t k = 0;
  for (auto _ : state) {
    std::vector<handey::Pose> poses = arm->linkPoses(qs[k++ & 1023]);
    benchmark::DoNotOptimize(poses.data());
  }
}

void BM_Jacobian(benchmark::State& state, const std::string& which) {
  const ArmModelPtr arm = armOrSkip(state, which);
  if (!arm) return;
  const auto qs = configurations(arm->dof());
  size_t k = 0;
  for (auto _ : state) {
    Eigen::MatrixXd j = arm->jacobian(qs[k++ & 1023]);
    benchmark::DoNotOptimize(j.data());
  }
}

void BM_LoadUr5WithMeshes(benchmark::State& state) {
  if (!std::filesystem::exists(ur5Path())) {
    state.SkipWithError(("model absent: " + ur5Path()).c_str());
    return;
  }
  for (auto _ : state) {
    ArmModelPtr arm = loadArm("ur5", true);
    benchmark::DoNotOptimize(arm.get());
  }
}

BENCHMARK_CAPTURE(BM_ToolPose, ur5, std::string("ur5"));
BENCHMARK_CAPTURE(BM_ToolPose, puma560, std::string("puma560"));
BENCHMARK_CAPTURE(BM_LinkPoses, ur5, std::string("ur5"));
BENCHMARK_CAPTURE(BM_LinkPoses, puma560, std::string("puma560"));
BENCHMARK_CAPTURE(BM_LinkPosesAllocating, ur5, std::string("ur5"));
BENCHMARK_CAPTURE(BM_Jacobian, ur5, std::string("ur5"));
BENCHMARK_CAPTURE(BM_Jacobian, puma560, std::string("puma560"));
BENCHMARK(BM_LoadUr5WithMeshes)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
