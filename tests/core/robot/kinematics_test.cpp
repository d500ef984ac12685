// Forward kinematics and the Jacobian against independent references: the published DH
// tables of the UR5 and the PUMA 560, and finite differences of the forward kinematics.

#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "core/robot/arm_model.hpp"
#include "tests/core/robot/robot_test_util.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

constexpr unsigned kSeed = 20240603;
constexpr int kConfigurations = 1000;

ArmModelPtr loadUr5(const std::string& urdf) {
  UrdfOptions options;
  options.packages["example-robot-data"] = test::sharedDataPath("robots/example-robot-data");
  options.tool_link = "tool0";
  options.load_meshes = false;  // kinematics only
  return ArmModel::loadUrdf(urdf, options);
}

// Largest FK error over kConfigurations random configurations, after solving the constant
// base and tool transforms.
double dhAgreement(const ArmModel& arm, const test::DhTable& dh, test::BaseTool* solved) {
  std::mt19937 rng(kSeed);
  const test::BaseTool bt = test::solveBaseTool(arm, dh, rng);
  double worst = 0.0;
  for (int k = 0; k < kConfigurations; ++k) {
    const Eigen::VectorXd q = test::randomQ(rng, arm.dof());
    const Pose expected = bt.base * test::dhForward(dh, q) * bt.tool;
    worst = std::max(worst, test::poseError(arm.toolPose(q), expected));
  }
  if (solved != nullptr) *solved = bt;
  return worst;
}

TEST(ArmKinematics, Ur5AgreesWithThePublishedDhTable) {
  HANDEY_SHARED_DATA_OR_SKIP(urdf,
                             "robots/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf");
  const ArmModelPtr arm = loadUr5(urdf);
  test::BaseTool bt;
  const double worst = dhAgreement(*arm, test::ur5Dh(), &bt);
  std::cout << "seed " << kSeed << ": UR5 worst FK deviation from DH " << worst << "\n";
  EXPECT_LT(worst, 1e-9);
  // The constants found are the ones the URDF documents: its "base" link (the UR
  // controller's base frame, i.e. the DH base) is base_link turned by pi about z, and tool0
  // is the DH flange frame.
  const Pose documented_base =
      poseFromXyzRpy(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, -3.14159265359));
  EXPECT_LT(test::poseError(bt.base, documented_base), 1e-9);
  EXPECT_LT(test::poseError(bt.tool, Pose::Identity()), 1e-9);
}

TEST(ArmKinematics, BundledPuma560AgreesWithItsDhTable) {
  const std::string urdf = test::modelPath("robots/puma560/puma560.urdf");
  if (!std::filesystem::exists(urdf)) GTEST_SKIP() << urdf << " not written yet; skipping";
  UrdfOptions options;
  options.load_meshes = false;
  const ArmModelPtr arm = ArmModel::loadUrdf(urdf, options);
  ASSERT_EQ(arm->dof(), 6);
  const double worst = dhAgreement(*arm, test::puma560Dh(), nullptr);
  std::cout << "seed " << kSeed << ": bundled PUMA worst FK deviation from DH " << worst << "\n";
  EXPECT_LT(worst, 1e-9);
}

TEST(ArmKinematics, LinkPosesEndAtTheToolPose) {
  HANDEY_SHARED_DATA_OR_SKIP(urdf,
                             "robots/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf");
  const ArmModelPtr arm = loadUr5(urdf);
  std::mt19937 rng(kSeed);
  std::vector<Pose> reused;
  for (int k = 0; k < 100; ++k) {
    const Eigen::VectorXd q = test::randomQ(rng, 6);
    const std::vector<Pose> poses = arm->linkPoses(q);
    ASSERT_EQ(poses.size(), 7u);
    EXPECT_LT(test::poseError(poses[0], arm->basePose()), 1e-15);
    EXPECT_LT(test::poseError(poses.back() * arm->toolOffset(), arm->toolPose(q)), 1e-12);
    arm->linkPoses(q, reused);
    EXPECT_LT(test::poseError(reused[3], poses[3]), 1e-15);
  }
  // At q = 0 the shoulder sits 0.089159 above the base and the elbow 0.425 further along.
  const std::vector<Pose> zero = arm->linkPoses(Eigen::VectorXd::Zero(6));
  EXPECT_NEAR(zero[1].translation().z(), 0.089159, 1e-12);
  EXPECT_NEAR((zero[3].translation() - zero[2].translation()).norm(), std::hypot(0.425, 0.1197),
              1e-12);
}

TEST(ArmKinematics, BasePoseMovesEverything) {
  HANDEY_SHARED_DATA_OR_SKIP(urdf,
                             "robots/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf");
  UrdfOptions options;
  options.packages["example-robot-data"] = test::sharedDataPath("robots/example-robot-data");
  options.load_meshes = false;
  options.tool_link = "tool0";
  options.base_pose =
      poseFromXyzRpy(Eigen::Vector3d(0.3, -0.2, 0.75), Eigen::Vector3d(0.1, 0.2, 0.3));
  const ArmModelPtr moved = ArmModel::loadUrdf(urdf, options);
  const ArmModelPtr plain = loadUr5(urdf);
  std::mt19937 rng(kSeed);
  const Eigen::VectorXd q = test::randomQ(rng, 6);
  EXPECT_LT(test::poseError(moved->toolPose(q), options.base_pose * plain->toolPose(q)), 1e-12);
}

// Central differences of FK: the linear rows against d(position)/dq, the angular rows against
// the rotation vector of R(q + h) R(q - h)^T / 2h (world frame).
void expectJacobianMatchesFiniteDifferences(const ArmModel& arm, std::mt19937& rng) {
  const double h = 1e-6;
  for (int k = 0; k < 50; ++k) {
    const Eigen::VectorXd q = test::randomQ(rng, arm.dof());
    const Eigen::MatrixXd j = arm.jacobian(q);
    ASSERT_EQ(j.rows(), 6);
    ASSERT_EQ(j.cols(), arm.dof());
    for (int i = 0; i < arm.dof(); ++i) {
      Eigen::VectorXd qp = q, qm = q;
      qp[i] += h;
      qm[i] -= h;
      const Pose tp = arm.toolPose(qp);
      const Pose tm = arm.toolPose(qm);
      const Eigen::Vector3d v = (tp.translation() - tm.translation()) / (2 * h);
      const Eigen::AngleAxisd delta(tp.linear() * tm.linear().transpose());
      const Eigen::Vector3d w = delta.axis() * delta.angle() / (2 * h);
      EXPECT_LT((j.block<3, 1>(0, i) - v).norm(), 1e-7) << "joint " << i;
      EXPECT_LT((j.block<3, 1>(3, i) - w).norm(), 1e-7) << "joint " << i;
    }
  }
}

TEST(ArmKinematics, Ur5JacobianMatchesFiniteDifferences) {
  HANDEY_SHARED_DATA_OR_SKIP(urdf,
                             "robots/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf");
  const ArmModelPtr arm = loadUr5(urdf);
  std::mt19937 rng(kSeed);
  expectJacobianMatchesFiniteDifferences(*arm, rng);
}

// An arm with general (not axis-aligned) joint axes and rotated origins exercises the other
// FK branch; a base pose too.
TEST(ArmKinematics, GeneralAxesJacobianMatchesFiniteDifferences) {
  const std::string dir = test::tempDir();
  test::writeFile(dir + "/skew.urdf", R"(<robot name="skew">
  <link name="a"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0.1 0 0.2" rpy="0.3 -0.2 0.1"/><axis xyz="0.3 -0.5 0.8"/>
    <limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <link name="b"/>
  <joint name="fixed" type="fixed"><parent link="b"/><child link="c"/>
    <origin xyz="0 0.3 0" rpy="0 0.4 0"/></joint>
  <link name="c"/>
  <joint name="j2" type="continuous"><parent link="c"/><child link="d"/>
    <origin xyz="0.2 0.1 0.05" rpy="1.0 0 0.5"/><axis xyz="0 -1 0"/></joint>
  <link name="d"/>
  <joint name="j3" type="revolute"><parent link="d"/><child link="e"/>
    <origin xyz="0 0 0.4"/><axis xyz="1 1 0"/>
    <limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <link name="e"/>
  <joint name="tip" type="fixed"><parent link="e"/><child link="f"/>
    <origin xyz="0.05 0.02 0.1" rpy="0.2 0.2 0.2"/></joint>
  <link name="f"/>
</robot>)");
  UrdfOptions options;
  options.base_pose = poseFromXyzRpy(Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(0.5, 0, -0.3));
  const ArmModelPtr arm = ArmModel::loadUrdf(dir + "/skew.urdf", options);
  ASSERT_EQ(arm->dof(), 3);
  EXPECT_EQ(arm->toolLink(), "f");
  std::mt19937 rng(kSeed);
  expectJacobianMatchesFiniteDifferences(*arm, rng);

  // FK against a plain product of the URDF transforms.
  const Eigen::VectorXd q = test::randomQ(rng, 3);
  auto rpy = [](double x, double y, double z, double r, double p, double w) {
    return poseFromXyzRpy(Eigen::Vector3d(x, y, z), Eigen::Vector3d(r, p, w));
  };
  const Pose expected = options.base_pose * rpy(0.1, 0, 0.2, 0.3, -0.2, 0.1) *
                        Eigen::AngleAxisd(q[0], Eigen::Vector3d(0.3, -0.5, 0.8).normalized()) *
                        rpy(0, 0.3, 0, 0, 0.4, 0) * rpy(0.2, 0.1, 0.05, 1.0, 0, 0.5) *
                        Eigen::AngleAxisd(q[1], -Eigen::Vector3d::UnitY()) *
                        rpy(0, 0, 0.4, 0, 0, 0) *
                        Eigen::AngleAxisd(q[2], Eigen::Vector3d(1, 1, 0).normalized()) *
                        rpy(0.05, 0.02, 0.1, 0.2, 0.2, 0.2);
  EXPECT_LT(test::poseError(arm->toolPose(q), expected), 1e-12);
}

}  // namespace
}  // namespace handey
