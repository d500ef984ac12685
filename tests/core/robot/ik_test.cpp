// Inverse kinematics: round trips on the bundled arm and three real arms (every branch
// reproduces the pose, the producing configuration is among the branches), the numeric
// solver on an arm without closed form, singular poses, and bad input.

#include "core/robot/ik.hpp"

#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <sstream>
#include <string>
#include <thread>

#include "core/common/error.hpp"
#include "tests/core/robot/robot_test_util.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

constexpr double kPoseTolerance = 1e-9;  // m and rad
constexpr double kSameConfig = 1e-6;     // rad
// Configurations whose Jacobian's smallest singular value is below this are near a
// singularity: their branches still reproduce the pose, but the producing configuration is
// one of a continuum there and need not be the one returned.
constexpr double kNearSingular = 1e-5;

ArmModelPtr loadArm(const std::string& path, const std::string& tool_link,
                    std::map<std::string, std::string> packages = {},
                    const Pose& base = Pose::Identity()) {
  UrdfOptions options;
  options.tool_link = tool_link;
  options.packages = std::move(packages);
  options.base_pose = base;
  options.load_meshes = false;
  return ArmModel::loadUrdf(path, options);
}

Eigen::VectorXd randomWithinLimits(const ArmModel& arm, std::mt19937& rng) {
  Eigen::VectorXd q(arm.dof());
  for (int i = 0; i < arm.dof(); ++i) {
    const Joint& j = arm.joints()[static_cast<size_t>(i)];
    q[i] = std::uniform_real_distribution<double>(j.lower, j.upper)(rng);
  }
  return q;
}

double smallestSingularValue(const ArmModel& arm, const Eigen::VectorXd& q) {
  const Eigen::MatrixXd j = arm.jacobian(q);
  return Eigen::JacobiSVD<Eigen::MatrixXd>(j).singularValues().minCoeff();
}

struct RoundTrip {
  int poses = 0;
  int failures = 0;       // pose not solved, a branch off the pose, or producing q missing
  int near_singular = 0;  // producing q not required among the branches
  size_t branches = 0;    // total over all poses
  double worst_position = 0.0;
  double worst_rotation = 0.0;
  std::string first_failure;
};

RoundTrip roundTrip(const ArmModel& arm, const IkSolver& solver, int n, unsigned seed) {
  std::mt19937 rng(seed);
  RoundTrip r;
  IkSolutions sols;
  auto fail = [&r](const std::string& what) {
    if (r.failures++ == 0) r.first_failure = what;
  };
  for (int k = 0; k < n; ++k) {
    const Eigen::VectorXd q = randomWithinLimits(arm, rng);
    const Pose target = arm.toolPose(q);
    solver.solve(target, sols);
    ++r.poses;
    std::ostringstream where;
    where << "pose " << k << " from q = [" << q.transpose() << "]: ";
    if (!sols.ok() || sols.solutions.size() != sols.singularity.size()) {
      fail(where.str() + "status " + toString(sols.status) + " " + sols.reason);
      continue;
    }
    r.branches += sols.size();
    bool found = false;
    bool bad_branch = false;
    for (const IkJoints& s : sols.solutions) {
      const Eigen::VectorXd sx = s;
      if (!arm.withinLimits(sx)) {
        bad_branch = true;
        continue;
      }
      const Pose reached = arm.toolPose(sx);
      const double dp = (reached.translation() - target.translation()).norm();
      const double dr = rotationDistance(reached, target);
      r.worst_position = std::max(r.worst_position, dp);
      r.worst_rotation = std::max(r.worst_rotation, dr);
      if (dp > kPoseTolerance || dr > kPoseTolerance) bad_branch = true;
      if ((sx - q).cwiseAbs().maxCoeff() < kSameConfig) found = true;
    }
    if (bad_branch) {
      fail(where.str() + "a branch is outside the limits or off the pose");
    } else if (!found) {
      if (smallestSingularValue(arm, q) < kNearSingular) {
        ++r.near_singular;
      } else {
        fail(where.str() + "the producing configuration is not among the " +
             std::to_string(sols.size()) + " branches");
      }
    }
  }
  return r;
}

void expectRoundTrip(const ArmModelPtr& arm_ptr, IkKind expected_kind, int n, unsigned seed) {
  const ArmModel& arm = *arm_ptr;
  const IkSolverPtr solver = IkSolver::create(arm_ptr);
  EXPECT_EQ(solver->kind(), expected_kind) << solver->description();
  const RoundTrip r = roundTrip(arm, *solver, n, seed);
  std::cout << "[ seed " << seed << " ] " << arm.name() << " (" << solver->kindName()
            << "): " << r.poses << " poses, " << double(r.branches) / r.poses
            << " branches per pose, worst error " << r.worst_position << " m, " << r.worst_rotation
            << " rad, near-singular skipped " << r.near_singular << "\n"
            << "  " << solver->description() << "\n";
  EXPECT_EQ(r.failures, 0) << r.first_failure;
  EXPECT_LE(r.near_singular, n / 1000);  // a handful at most
  EXPECT_LE(r.worst_position, kPoseTolerance);
  EXPECT_LE(r.worst_rotation, kPoseTolerance);
}

std::map<std::string, std::string> ur5Packages() {
  return {{"example-robot-data", test::sharedDataPath("robots/example-robot-data")}};
}

TEST(IkTest, BundledArmRoundTripAllBranches) {
  const Pose base = poseFromXyzRpy({0.3, -0.2, 0.8}, {0.0, 0.0, 0.7});
  const ArmModelPtr arm =
      loadArm(test::modelPath("robots/puma560/puma560.urdf"), "tool0", {}, base);
  expectRoundTrip(arm, IkKind::SphericalWrist, 10000, 1);
}

TEST(IkTest, Ur5RoundTripAllBranches) {
  HANDEY_SHARED_DATA_OR_SKIP(path,
                             "robots/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf");
  const ArmModelPtr arm = loadArm(path, "tool0", ur5Packages());
  expectRoundTrip(arm, IkKind::UrType, 10000, 2);
}

TEST(IkTest, Puma560RoundTripAllBranches) {
  HANDEY_SHARED_DATA_OR_SKIP(path, "robots/puma560_description/urdf/puma560_robot.urdf");
  const ArmModelPtr arm = loadArm(
      path, "link7", {{"puma560_description", test::sharedDataPath("robots/puma560_description")}});
  expectRoundTrip(arm, IkKind::SphericalWrist, 10000, 3);
}

TEST(IkTest, AbbIrb120RoundTripAllBranches) {
  HANDEY_SHARED_DATA_OR_SKIP(path, "robots/abb_irb120_support/urdf/irb120_3_58.urdf");
  const ArmModelPtr arm = loadArm(
      path, "tool0", {{"abb_irb120_support", test::sharedDataPath("robots/abb_irb120_support")}});
  expectRoundTrip(arm, IkKind::SphericalWrist, 10000, 4);
}

TEST(IkTest, Ur5ReturnsEightBranchesAndTheirTwoPiCopies) {
  HANDEY_SHARED_DATA_OR_SKIP(path,
                             "robots/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf");
  const ArmModelPtr arm = loadArm(path, "tool0", ur5Packages());
  const IkSolverPtr solver = IkSolver::create(arm);
  Eigen::VectorXd q(6);
  q << 0.4, -1.2, 1.1, -0.7, 0.9, 0.3;  // every joint but the elbow (+-pi) has range 4 pi
  const IkSolutions sols = solver->solve(arm->toolPose(q));
  ASSERT_TRUE(sols.ok()) << sols.reason;
  // Count the distinct branches modulo 2 pi and check the copies.
  std::vector<IkJoints> distinct;
  for (const IkJoints& s : sols.solutions) {
    bool seen = false;
    for (const IkJoints& d : distinct) {
      IkJoints diff = s - d;
      for (int i = 0; i < 6; ++i) diff[i] = std::remainder(diff[i], 2 * M_PI);
      if (diff.cwiseAbs().maxCoeff() < 1e-9) seen = true;
    }
    if (!seen) distinct.push_back(s);
  }
  EXPECT_EQ(distinct.size(), 8u);
  IkJoints shifted = q;
  shifted[0] -= 2 * M_PI;
  shifted[5] -= 2 * M_PI;
  bool copy_found = false;
  for (const IkJoints& s : sols.solutions) copy_found |= (s - shifted).cwiseAbs().maxCoeff() < 1e-9;
  EXPECT_TRUE(copy_found) << "q with q1 - 2 pi and q6 - 2 pi (both inside the limits) missing";
  EXPECT_EQ(sols.size(), 8u * 32u);  // 8 branches x 2 copies of each of 5 joints
  EXPECT_FALSE(sols.singular);
}

// A UR5 whose wrist is twisted and offset: neither axes 2-4 parallel with 5 and 6 meeting, nor
// a spherical wrist.
std::string writeTwistedArm(const std::string& robot_name = "twisted6") {
  const std::string path = test::tempDir() + "/" + robot_name + ".urdf";
  const char* joints[6][4] = {
      // origin xyz, origin rpy, axis
      {"0 0 0.089", "0 0 0", "0 0 1", ""},        {"0 0.136 0", "0 1.5708 0", "0 1 0", ""},
      {"0 -0.12 0.425", "0.15 0 0", "0 1 0", ""}, {"0 0 0.392", "0 1.5708 0", "0 1 0", ""},
      {"0.02 0.093 0", "0 0.2 0", "0 0 1", ""},   {"0 0.01 0.095", "0 0 0", "0 1 0", ""},
  };
  std::ostringstream u;
  u << "<?xml version=\"1.0\"?>\n<robot name=\"" << robot_name << "\">\n  <link name=\"l0\"/>\n";
  for (int i = 0; i < 6; ++i) {
    u << "  <link name=\"l" << i + 1 << "\"/>\n"
      << "  <joint name=\"j" << i + 1 << "\" type=\"revolute\">\n"
      << "    <parent link=\"l" << i << "\"/><child link=\"l" << i + 1 << "\"/>\n"
      << "    <origin xyz=\"" << joints[i][0] << "\" rpy=\"" << joints[i][1] << "\"/>\n"
      << "    <axis xyz=\"" << joints[i][2] << "\"/>\n"
      << "    <limit lower=\"-3.14159\" upper=\"3.14159\" effort=\"1\" velocity=\"1\"/>\n"
      << "  </joint>\n";
  }
  u << "  <link name=\"tool\"/>\n  <joint name=\"jt\" type=\"fixed\">\n"
    << "    <parent link=\"l6\"/><child link=\"tool\"/>\n"
    << "    <origin xyz=\"0 0.08 0\" rpy=\"-1.5708 0 0\"/>\n  </joint>\n</robot>\n";
  test::writeFile(path, u.str());
  return path;
}

TEST(IkTest, NumericSolverOnArmWithoutClosedForm) {
  const std::string path = writeTwistedArm();
  const ArmModelPtr arm = loadArm(path, "tool");
  EXPECT_FALSE(IkSolver::closedFormObstacle(*arm).empty());
  const IkSolverPtr solver = IkSolver::create(arm);
  ASSERT_EQ(solver->kind(), IkKind::Numeric) << solver->description();
  std::mt19937 rng(7);
  IkSolutions sols;
  int solved = 0, producing_found = 0;
  size_t branches = 0;
  double worst = 0.0;
  for (int k = 0; k < 200; ++k) {
    const Eigen::VectorXd q = randomWithinLimits(*arm, rng);
    const Pose target = arm->toolPose(q);
    solver->solve(target, sols);
    if (!sols.ok()) continue;
    ++solved;
    branches += sols.size();
    bool found = false;
    for (const IkJoints& s : sols.solutions) {
      const Eigen::VectorXd sx = s;
      const Pose reached = arm->toolPose(sx);
      worst = std::max({worst, (reached.translation() - target.translation()).norm(),
                        rotationDistance(reached, target)});
      found |= (sx - q).cwiseAbs().maxCoeff() < kSameConfig;
    }
    producing_found += found;
  }
  std::cout << "[ seed 7 ] numeric: " << solved << "/200 poses solved, producing configuration "
            << "found in " << producing_found << ", " << double(branches) / std::max(solved, 1)
            << " distinct solutions per pose, worst error " << worst << "\n";
  EXPECT_EQ(solved, 200);
  EXPECT_LE(worst, kPoseTolerance);
  EXPECT_GE(producing_found, 190);  // not complete, but the restarts find nearly every branch
}

TEST(IkTest, NumericSolverStartsFromTheSeed) {
  const ArmModelPtr arm = loadArm(writeTwistedArm(), "tool");
  IkOptions options;
  options.restarts = 1;  // only the seed
  const IkSolverPtr solver = IkSolver::create(arm, options);
  Eigen::VectorXd q(6);
  q << 0.3, -0.8, 1.2, 0.4, -0.6, 1.0;
  Eigen::VectorXd seed = q;
  seed.array() += 0.05;
  IkSolutions sols;
  solver->solve(arm->toolPose(q), seed, sols);
  ASSERT_TRUE(sols.ok()) << sols.reason;
  ASSERT_EQ(sols.size(), 1u);
  EXPECT_LT((Eigen::VectorXd(sols.solutions[0]) - q).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(IkTest, ClosedFormSolverChosenFromGeometryNotName) {
  // The twisted arm renamed "ur5" still gets the numeric solver; forcing the closed form on
  // it is an error naming the file and the missing structure.
  const std::string path = writeTwistedArm("ur5");
  const ArmModelPtr arm = loadArm(path, "tool");
  EXPECT_EQ(IkSolver::create(arm)->kind(), IkKind::Numeric);
  IkOptions closed;
  closed.method = IkOptions::Method::ClosedForm;
  try {
    IkSolver::create(arm, closed);
    FAIL() << "closed form accepted for an arm without one";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), arm->source());
    EXPECT_NE(std::string(e.what()).find("ur5.urdf"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("not parallel"), std::string::npos) << e.what();
  }
}

TEST(IkTest, ClosedFormOnChainThatIsNotSixJointsIsInputError) {
  const std::string path = test::tempDir() + "/five.urdf";
  std::ostringstream u;
  u << "<?xml version=\"1.0\"?>\n<robot name=\"five\">\n  <link name=\"l0\"/>\n";
  for (int i = 0; i < 5; ++i) {
    u << "  <link name=\"l" << i + 1 << "\"/>\n  <joint name=\"j" << i + 1
      << "\" type=\"revolute\">\n    <parent link=\"l" << i << "\"/><child link=\"l" << i + 1
      << "\"/>\n    <origin xyz=\"0 0 0.2\" rpy=\"0 0 0\"/>\n    <axis xyz=\""
      << (i % 2 ? "0 1 0" : "0 0 1")
      << "\"/>\n    <limit lower=\"-3\" upper=\"3\" effort=\"1\" velocity=\"1\"/>\n  </joint>\n";
  }
  u << "</robot>\n";
  test::writeFile(path, u.str());
  const ArmModelPtr arm = loadArm(path, "l5");
  ASSERT_EQ(arm->dof(), 5);
  IkOptions closed;
  closed.method = IkOptions::Method::ClosedForm;
  try {
    IkSolver::create(arm, closed);
    FAIL() << "IK accepted a five-joint chain";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("five.urdf"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("six revolute joints"), std::string::npos) << e.what();
  }
  EXPECT_THROW(IkSolver::create(arm), InputError);
  EXPECT_FALSE(IkSolver::closedFormObstacle(*arm).empty());
}

ArmModelPtr bundledArm() {
  return loadArm(test::modelPath("robots/puma560/puma560.urdf"), "tool0");
}

TEST(IkTest, PoseWithNanIsInputError) {
  const IkSolverPtr solver = IkSolver::create(bundledArm());
  Pose pose = Pose::Identity();
  pose.translation() << 0.3, std::nan(""), 0.2;
  try {
    solver->solve(pose);
    FAIL() << "NaN pose accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "pose");
  }
  Pose skew = Pose::Identity();
  skew.linear()(0, 1) = 0.5;
  EXPECT_THROW(solver->solve(skew), InputError);
  IkSolutions sols;
  EXPECT_THROW(solver->solve(Pose::Identity(), Eigen::VectorXd::Zero(5), sols), InputError);
}

TEST(IkTest, UnreachablePoseGivesNoSolutionAndAReason) {
  const IkSolverPtr solver = IkSolver::create(bundledArm());
  const IkSolutions far = solver->solve(poseFromXyzRpy({3.0, 0.0, 0.0}, {0, 0, 0}));
  EXPECT_EQ(far.status, IkSolutions::Status::Unreachable);
  EXPECT_TRUE(far.solutions.empty());
  EXPECT_NE(far.reason.find("out of reach"), std::string::npos) << far.reason;
  // Inside the cylinder of radius d3 around axis 1, the offset shoulder cannot reach.
  const IkSolutions inside = solver->solve(poseFromXyzRpy({0.0, 0.01, 0.3}, {0, 0, 0}));
  EXPECT_TRUE(inside.solutions.empty());
  EXPECT_FALSE(inside.reason.empty());
}

TEST(IkTest, PoseReachedOnlyOutsideTheLimitsSaysSo) {
  const ArmModelPtr arm = bundledArm();
  const IkSolverPtr solver = IkSolver::create(arm);
  std::mt19937 rng(11);
  int outside = 0;
  for (int k = 0; k < 2000 && outside == 0; ++k) {
    Eigen::VectorXd q(6);
    for (int i = 0; i < 6; ++i) q[i] = std::uniform_real_distribution<double>(-M_PI, M_PI)(rng);
    const IkSolutions sols = solver->solve(arm->toolPose(q));
    if (sols.status == IkSolutions::Status::OutsideLimits) {
      ++outside;
      EXPECT_TRUE(sols.solutions.empty());
      EXPECT_NE(sols.reason.find("joint limits"), std::string::npos);
    }
  }
  EXPECT_EQ(outside, 1) << "no pose reachable only outside the limits in 2000 tries";
}

void expectReproduces(const ArmModel& arm, const IkSolutions& sols, const Pose& target) {
  ASSERT_TRUE(sols.ok()) << sols.reason;
  for (const IkJoints& s : sols.solutions) {
    ASSERT_TRUE(s.allFinite());
    const Pose reached = arm.toolPose(Eigen::VectorXd(s));
    EXPECT_LE((reached.translation() - target.translation()).norm(), kPoseTolerance);
    EXPECT_LE(rotationDistance(reached, target), kPoseTolerance);
  }
}

TEST(IkTest, WristSingularityIsReportedWithTheSeedsAngle) {
  const ArmModelPtr arm = bundledArm();
  const IkSolverPtr solver = IkSolver::create(arm);
  Eigen::VectorXd q(6);
  q << 0.3, 0.9, -2.0, 0.5, 0.0, -0.4;  // theta5 = 0: joints 4 and 6 aligned
  const Pose target = arm->toolPose(q);
  const IkSolutions sols = solver->solve(target);
  expectReproduces(*arm, sols, target);
  EXPECT_TRUE(sols.singular);
  bool wrist_flagged = false, four_is_zero = false;
  for (size_t i = 0; i < sols.size(); ++i) {
    if (sols.singularity[i] & kIkWristSingular) {
      wrist_flagged = true;
      four_is_zero |= std::abs(sols.solutions[i][3]) < 1e-12;
    }
  }
  EXPECT_TRUE(wrist_flagged);
  EXPECT_TRUE(four_is_zero) << "at the singularity joint 4 takes 0 without a seed";
  // With the producing configuration as seed, joint 4 keeps its angle: q itself comes back.
  IkSolutions seeded;
  solver->solve(target, q, seeded);
  expectReproduces(*arm, seeded, target);
  bool q_found = false;
  for (const IkJoints& s : seeded.solutions) {
    q_found |= (Eigen::VectorXd(s) - q).cwiseAbs().maxCoeff() < 1e-9;
  }
  EXPECT_TRUE(q_found);
}

TEST(IkTest, ShoulderSingularityIsReported) {
  HANDEY_SHARED_DATA_OR_SKIP(path, "robots/abb_irb120_support/urdf/irb120_3_58.urdf");
  const ArmModelPtr arm = loadArm(
      path, "tool0", {{"abb_irb120_support", test::sharedDataPath("robots/abb_irb120_support")}});
  const IkSolverPtr solver = IkSolver::create(arm);
  // Forearm turned so the wrist centre (0.302 m along x, 0.07 m up from joint 3) is straight
  // above joint 1's axis.
  Eigen::VectorXd q(6);
  q << 0.7, 0.0, std::atan2(-0.302, 0.07), 0.4, 0.8, -0.3;
  const Pose target = arm->toolPose(q);
  IkSolutions sols;
  solver->solve(target, q, sols);
  expectReproduces(*arm, sols, target);
  ASSERT_FALSE(sols.solutions.empty());
  bool shoulder = true, q_found = false;
  for (size_t i = 0; i < sols.size(); ++i) {
    shoulder &= (sols.singularity[i] & kIkShoulderSingular) != 0;
    q_found |= (Eigen::VectorXd(sols.solutions[i]) - q).cwiseAbs().maxCoeff() < 1e-9;
  }
  EXPECT_TRUE(shoulder);
  EXPECT_TRUE(q_found) << "joint 1 takes the seed's angle at the shoulder singularity";
}

TEST(IkTest, ElbowAtFullStretchIsReported) {
  HANDEY_SHARED_DATA_OR_SKIP(path,
                             "robots/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf");
  const ArmModelPtr arm = loadArm(path, "tool0", ur5Packages());
  const IkSolverPtr solver = IkSolver::create(arm);
  Eigen::VectorXd q(6);
  q << 0.2, -0.9, 0.0, -1.0, 1.2, 0.5;  // elbow straight
  const Pose target = arm->toolPose(q);
  const IkSolutions sols = solver->solve(target);
  expectReproduces(*arm, sols, target);
  bool elbow = false;
  for (size_t i = 0; i < sols.size(); ++i) elbow |= (sols.singularity[i] & kIkElbowSingular) != 0;
  EXPECT_TRUE(elbow);
  EXPECT_TRUE(sols.singular);
}

TEST(IkTest, SharedSolverGivesTheSameAnswersFromSeveralThreads) {
  const ArmModelPtr arm = bundledArm();
  const IkSolverPtr solver = IkSolver::create(arm);
  std::vector<Pose> targets;
  std::mt19937 rng(5);
  for (int k = 0; k < 200; ++k) targets.push_back(arm->toolPose(randomWithinLimits(*arm, rng)));
  std::vector<size_t> counts[2];
  std::vector<std::thread> threads;
  for (int t = 0; t < 2; ++t) {
    threads.emplace_back([&, t] {
      IkSolutions sols;
      for (const Pose& p : targets) {
        solver->solve(p, sols);
        counts[t].push_back(sols.size());
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(counts[0], counts[1]);
  EXPECT_GT(std::accumulate(counts[0].begin(), counts[0].end(), size_t{0}), 200u);
}

}  // namespace
}  // namespace handey
