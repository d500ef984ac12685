// One jog control step in the Figure-1 cell: a Cartesian step in free space
// (damped least squares, the segment's clearance samples), a Cartesian step at the wrist
// singularity, a joint step, and a step toward the table cut short at the stop distance (the
// bisection). A control step of 20-50 ms must cost well under that.

#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <string>

#include "core/exec/jog.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/ik.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/world/scene_file.hpp"

namespace handey {
namespace {

Scene figure1At(const Eigen::Vector3d& grip_point, bool wrist_singular) {
  Scene scene = loadScene(std::string(HANDEY_MODELS_DIR) + "/scenes/figure1.scene.json");
  const ArmModelPtr arm = loadSceneArm(scene, false);
  const IkSolverPtr ik = IkSolver::create(arm);
  Pose grip = Pose::Identity();
  grip.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  grip.translation() = grip_point;
  const Pose tool = grip * Gripper(scene.gripper).gripPointInTool().inverse();
  Eigen::VectorXd near(6);
  near << 0.23, 0.26, -3.14, 0.0, -0.26, -0.27;
  IkSolutions s;
  ik->solve(tool, near, s);
  Eigen::VectorXd q = Eigen::VectorXd(s.solutions.front());
  double best = 1e300;
  for (const IkJoints& b : s.solutions) {
    if ((Eigen::VectorXd(b) - near).norm() < best) {
      best = (Eigen::VectorXd(b) - near).norm();
      q = b;
    }
  }
  if (wrist_singular) q(4) = 0.0;
  scene.state.q.assign(q.data(), q.data() + q.size());
  return scene;
}

void BM_CartesianStepFree(benchmark::State& state) {
  Jogger jogger(figure1At(Eigen::Vector3d(0.45, -0.25, 0.25), false));
  JogTwist twist;
  twist.linear = Eigen::Vector3d(0.05, 0.0, 0.0);
  twist.frame = JogFrame::World;
  double sign = 1.0;
  for (auto _ : state) {
    twist.linear.x() = 0.05 * sign;
    sign = -sign;  // back and forth, staying in free space
    benchmark::DoNotOptimize(jogger.jogCartesian(twist, 0.04));
  }
}
BENCHMARK(BM_CartesianStepFree)->Unit(benchmark::kMillisecond);

void BM_CartesianStepWristSingular(benchmark::State& state) {
  const Scene scene = figure1At(Eigen::Vector3d(0.45, -0.25, 0.25), true);
  JogTwist twist;
  twist.angular = Eigen::Vector3d(0.2, 0.2, 0.0);
  twist.frame = JogFrame::World;
  for (auto _ : state) {
    state.PauseTiming();
    Jogger jogger(scene);
    state.ResumeTiming();
    benchmark::DoNotOptimize(jogger.jogCartesian(twist, 0.04));
  }
}
BENCHMARK(BM_CartesianStepWristSingular)->Unit(benchmark::kMillisecond)->Iterations(20);

void BM_JointStep(benchmark::State& state) {
  Jogger jogger(figure1At(Eigen::Vector3d(0.45, -0.25, 0.25), false));
  double sign = 1.0;
  for (auto _ : state) {
    sign = -sign;
    benchmark::DoNotOptimize(jogger.jogJoint(0, 0.3 * sign, 0.04));
  }
}
BENCHMARK(BM_JointStep)->Unit(benchmark::kMillisecond);

void BM_StepCutShortAtTheStopDistance(benchmark::State& state) {
  // 7 mm above the table, a 4 mm step down: cut to the stop distance by bisection.
  const Scene scene = figure1At(Eigen::Vector3d(0.45, -0.25, 0.08), false);
  Jogger probe(scene);
  JogTwist down;
  down.linear = Eigen::Vector3d(0.0, 0.0, -0.1);
  down.frame = JogFrame::World;
  Scene near = scene;
  for (int k = 0; k < 200; ++k) {
    const JogResult r = probe.jogCartesian(down, 0.04);
    if (r.clearance < 0.009) break;
    const Eigen::VectorXd q = r.q;
    near.state.q.assign(q.data(), q.data() + q.size());
  }
  for (auto _ : state) {
    state.PauseTiming();
    Jogger jogger(near);
    state.ResumeTiming();
    benchmark::DoNotOptimize(jogger.jogCartesian(down, 0.04));
  }
}
BENCHMARK(BM_StepCutShortAtTheStopDistance)->Unit(benchmark::kMillisecond)->Iterations(20);

}  // namespace
}  // namespace handey

BENCHMARK_MAIN();
