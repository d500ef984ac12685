// The product-of-exponentials chain the IK solvers work on gives the ArmModel's poses and a
// Jacobian that matches ArmModel::jacobian.

#include <gtest/gtest.h>

#include <random>

#include "core/robot/ik_internal.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

void expectChainMatchesArm(const ArmModelPtr& arm, unsigned seed) {
  const ik_detail::Chain chain = ik_detail::Chain::fromArm(*arm);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-M_PI, M_PI);
  double worst_pose = 0.0, worst_jac = 0.0;
  for (int k = 0; k < 1000; ++k) {
    IkJoints q;
    for (int i = 0; i < 6; ++i) q[i] = u(rng);
    const Eigen::VectorXd qx = q;
    Pose tool;
    ik_detail::Matrix6d jac;
    chain.forwardJacobian(q, tool, jac);
    const Pose world = chain.base * tool;
    const Pose expected = arm->toolPose(qx);
    worst_pose = std::max(worst_pose, (world.matrix() - expected.matrix()).cwiseAbs().maxCoeff());
    worst_pose = std::max(
        worst_pose,
        ((chain.base * chain.forward(q)).matrix() - expected.matrix()).cwiseAbs().maxCoeff());
    // The chain's Jacobian is in the base frame; rotate it into the world.
    ik_detail::Matrix6d world_jac;
    world_jac.topRows<3>() = chain.base.linear() * jac.topRows<3>();
    world_jac.bottomRows<3>() = chain.base.linear() * jac.bottomRows<3>();
    worst_jac = std::max(worst_jac, (world_jac - arm->jacobian(qx)).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst_pose, 1e-14) << arm->name();
  EXPECT_LT(worst_jac, 1e-12) << arm->name();
}

TEST(IkChainTest, BundledArmChainMatchesArmModel) {
  UrdfOptions options;
  options.tool_link = "tool0";
  options.load_meshes = false;
  options.base_pose = poseFromXyzRpy({0.3, -0.2, 0.8}, {0.1, 0.2, 0.7});
  expectChainMatchesArm(ArmModel::loadUrdf(test::modelPath("robots/puma560/puma560.urdf"), options),
                        1);
}

TEST(IkChainTest, RealPuma560ChainMatchesArmModel) {
  HANDEY_SHARED_DATA_OR_SKIP(path, "robots/puma560_description/urdf/puma560_robot.urdf");
  UrdfOptions options;
  options.tool_link = "link7";
  options.load_meshes = false;
  options.packages = {{"puma560_description", test::sharedDataPath("robots/puma560_description")}};
  expectChainMatchesArm(ArmModel::loadUrdf(path, options), 2);
}

}  // namespace
}  // namespace handey
