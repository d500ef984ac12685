// Loading arm models from URDF: real published arms (UR5, PUMA 560, ABB IRB 120), the URDF
// features the loader must understand, and every kind of bad input.

#include "core/robot/arm_model.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/common/error.hpp"
#include "tests/core/robot/robot_test_util.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

namespace fs = std::filesystem;
using test::writeBoxStl;
using test::writeFile;

constexpr char kUr5Urdf[] = "robots/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf";
constexpr char kUr5Srdf[] = "robots/example-robot-data/robots/ur_description/srdf/ur5.srdf";
constexpr char kPumaUrdf[] = "robots/puma560_description/urdf/puma560_robot.urdf";
constexpr char kAbbUrdf[] = "robots/abb_irb120_support/urdf/irb120_3_58.urdf";

UrdfOptions ur5Options(const std::string& tool = "tool0") {
  UrdfOptions options;
  options.packages["example-robot-data"] = test::sharedDataPath("robots/example-robot-data");
  options.tool_link = tool;
  return options;
}

bool anyWarningContains(const ArmModel& arm, const std::string& a, const std::string& b = "") {
  return std::any_of(arm.warnings().begin(), arm.warnings().end(), [&](const std::string& w) {
    return w.find(a) != std::string::npos && w.find(b) != std::string::npos;
  });
}

bool hasPair(const ArmModel& arm, const std::string& a, const std::string& b) {
  for (const auto& [x, y] : arm.disabledPairs()) {
    if ((x == a && y == b) || (x == b && y == a)) return true;
  }
  return false;
}

/// Throws the InputError of `f` or fails; returns its message.
template <class F>
std::string inputErrorOf(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected InputError, got: " << e.what();
    return "";
  }
  ADD_FAILURE() << "expected InputError, nothing thrown";
  return "";
}

// A two-joint arm with one geometry kind per link, written into a fresh folder.
struct SmallArm {
  std::string dir;
  std::string urdf;
};

SmallArm writeSmallArm(const std::string& body) {
  SmallArm arm;
  arm.dir = test::tempDir();
  arm.urdf = arm.dir + "/arm.urdf";
  writeFile(arm.urdf, "<?xml version=\"1.0\"?>\n<robot name=\"small\">\n" + body + "</robot>\n");
  return arm;
}

const char kTwoLinkBody[] = R"(
  <link name="base"><collision><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="2" velocity="0.5" effort="1"/>
  </joint>
  <link name="l1"><collision><origin xyz="0 0 0.25"/>
    <geometry><cylinder radius="0.05" length="0.5"/></geometry></collision></link>
  <joint name="j2" type="continuous">
    <parent link="l1"/><child link="l2"/><origin xyz="0 0 0.5"/><axis xyz="0 1 0"/>
  </joint>
  <link name="l2"><collision><geometry><sphere radius="0.04"/></geometry></collision></link>
)";

TEST(ArmModelUrdf, Ur5LoadsWithSixJointsAndMeshes) {
  HANDEY_SHARED_DATA_OR_SKIP(urdf, kUr5Urdf);
  const ArmModelPtr arm = ArmModel::loadUrdf(urdf, ur5Options());
  EXPECT_EQ(arm->name(), "ur5");
  ASSERT_EQ(arm->dof(), 6);
  const std::vector<std::string> names = {"shoulder_pan_joint", "shoulder_lift_joint",
                                          "elbow_joint",        "wrist_1_joint",
                                          "wrist_2_joint",      "wrist_3_joint"};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(arm->joints()[i].name, names[i]);
  ASSERT_EQ(arm->links().size(), 7u);
  // The empty "world" root is merged with base_link and named after it.
  EXPECT_EQ(arm->links()[0].name, "base_link");
  EXPECT_EQ(arm->linkIndex("world"), 0);
  EXPECT_EQ(arm->links()[2].name, "upper_arm_link");
  EXPECT_EQ(arm->toolLink(), "tool0");
  // Every link carries its real collision mesh (binary STL, hundreds of triangles), in
  // metres: the upper arm is about half a metre long.
  for (const Link& link : arm->links()) {
    ASSERT_FALSE(link.collision.empty()) << link.name;
    EXPECT_GT(link.collision[0].shape->triangles().size(), 50u) << link.name;
  }
  const double upper_arm = arm->links()[2].collision[0].shape->bounds().sizes().maxCoeff();
  EXPECT_GT(upper_arm, 0.4);
  EXPECT_LT(upper_arm, 0.7);
  // The visual .dae files are not shipped: collision geometry is shown instead, with a
  // warning that names the missing file.
  EXPECT_TRUE(anyWarningContains(*arm, "base.dae", "collision geometry shown instead"));
  EXPECT_FALSE(arm->links()[1].visual.empty());
  EXPECT_EQ(arm->joints()[0].lower, -6.28318530718);
  EXPECT_EQ(arm->joints()[2].upper, 3.14159265359);
  EXPECT_DOUBLE_EQ(arm->joints()[3].max_velocity, 3.2);
}

TEST(ArmModelUrdf, Ur5FixedJointsAreFoldedIntoTheLastLink) {
  HANDEY_SHARED_DATA_OR_SKIP(urdf, kUr5Urdf);
  const ArmModelPtr arm = ArmModel::loadUrdf(urdf, ur5Options());
  // wrist_3_link -> tool0: xyz (0, 0.0823, 0), rpy (-pi/2, 0, 0).
  const Pose expected =
      poseFromXyzRpy(Eigen::Vector3d(0, 0.0823, 0), Eigen::Vector3d(-1.57079632679, 0, 0));
  EXPECT_LT(test::poseError(arm->toolOffset(), expected), 1e-12);
  // ee_link's box (at x = -0.01 in ee_link, which is turned 90 degrees about z and shifted
  // 0.0823 along y) is re-expressed in wrist_3_link: centre (0, 0.0723, 0).
  const Link& last = arm->links().back();
  EXPECT_EQ(last.name, "wrist_3_link");
  EXPECT_NE(std::find(last.urdf_links.begin(), last.urdf_links.end(), "ee_link"),
            last.urdf_links.end());
  EXPECT_EQ(arm->linkIndex("tool0"), 6);
  bool found_box = false;
  for (const auto& g : last.collision) {
    if ((g.origin.translation() - Eigen::Vector3d(0, 0.0723, 0)).norm() < 1e-9 &&
        g.shape->triangles().size() == 12) {
      found_box = true;
    }
  }
  EXPECT_TRUE(found_box);
}

TEST(ArmModelUrdf, Ur5SrdfGivesItsDisabledPairs) {
  HANDEY_SHARED_DATA_OR_SKIP(urdf, kUr5Urdf);
  HANDEY_SHARED_DATA_OR_SKIP(srdf, kUr5Srdf);
  const ArmModelPtr plain = ArmModel::loadUrdf(urdf, ur5Options());
  UrdfOptions options = ur5Options();
  options.srdf = srdf;
  const ArmModelPtr arm = ArmModel::loadUrdf(urdf, options);
  // Adjacent links are always disabled; the four non-adjacent SRDF pairs only with the SRDF.
  for (const ArmModelPtr& model : {plain, arm}) {
    for (size_t i = 0; i + 1 < model->links().size(); ++i) {
      EXPECT_TRUE(hasPair(*model, model->links()[i].name, model->links()[i + 1].name));
    }
  }
  const std::vector<std::pair<std::string, std::string>> extra = {{"base_link", "upper_arm_link"},
                                                                  {"forearm_link", "wrist_2_link"},
                                                                  {"forearm_link", "wrist_3_link"},
                                                                  {"wrist_1_link", "wrist_3_link"}};
  for (const auto& [a, b] : extra) {
    EXPECT_FALSE(hasPair(*plain, a, b)) << a << " " << b;
    EXPECT_TRUE(hasPair(*arm, a, b)) << a << " " << b;
  }
  EXPECT_EQ(plain->disabledPairs().size(), 6u);
  EXPECT_EQ(arm->disabledPairs().size(), 10u);
  EXPECT_FALSE(hasPair(*arm, "base_link", "wrist_1_link"));
}

TEST(ArmModelUrdf, Puma560InInchesUsesVisualForCollision) {
  HANDEY_SHARED_DATA_OR_SKIP(urdf, kPumaUrdf);
  UrdfOptions options;
  options.packages["puma560_description"] = test::sharedDataPath("robots/puma560_description");
  const ArmModelPtr arm = ArmModel::loadUrdf(urdf, options);
  ASSERT_EQ(arm->dof(), 6);
  EXPECT_EQ(arm->toolLink(), "link7");
  EXPECT_TRUE(anyWarningContains(*arm, "visual geometry is used for collision", "link1"));
  EXPECT_TRUE(anyWarningContains(*arm, "link7"));
  // puma_link1.stl is 23.45 units tall: 0.596 m once the 0.0254 scale is applied.
  const Link& base = arm->links()[0];
  ASSERT_EQ(base.collision.size(), 1u);
  const Eigen::Vector3d size = base.collision[0].shape->bounds().sizes();
  EXPECT_NEAR(size.z(), 23.45 * 0.0254, 1e-4);
  EXPECT_LT(size.maxCoeff(), 1.0);
  // velocity="0" means no limit was given.
  EXPECT_DOUBLE_EQ(arm->joints()[0].max_velocity, 1.0);
  EXPECT_TRUE(anyWarningContains(*arm, "no velocity limit"));
  // Colours come from the named materials.
  EXPECT_NEAR(base.visual[0].color.y(), 0.8, 1e-6);
}

TEST(ArmModelUrdf, AbbIrb120LoadsItsJointLimits) {
  HANDEY_SHARED_DATA_OR_SKIP(urdf, kAbbUrdf);
  UrdfOptions options;
  options.packages["abb_irb120_support"] = test::sharedDataPath("robots/abb_irb120_support");
  options.tool_link = "tool0";
  const ArmModelPtr arm = ArmModel::loadUrdf(urdf, options);
  ASSERT_EQ(arm->dof(), 6);
  const double lower[6] = {-2.87979, -1.91986, -1.91986, -2.79253, -2.094395, -6.98132};
  const double upper[6] = {2.87979, 1.91986, 1.22173, 2.79253, 2.094395, 6.98132};
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(arm->joints()[i].lower, lower[i]) << i;
    EXPECT_EQ(arm->joints()[i].upper, upper[i]) << i;
    EXPECT_FALSE(arm->joints()[i].continuous);
  }
  EXPECT_DOUBLE_EQ(arm->joints()[5].max_velocity, 7.33038);
  EXPECT_TRUE(arm->lowerLimits().isApprox(Eigen::Map<const Eigen::VectorXd>(lower, 6)));
  Eigen::VectorXd q = Eigen::VectorXd::Zero(6);
  EXPECT_TRUE(arm->withinLimits(q));
  q[2] = 1.3;  // above joint 3's upper limit 1.22173
  EXPECT_FALSE(arm->withinLimits(q));
  // Visual and collision meshes are distinct files.
  EXPECT_NE(arm->links()[1].visual[0].shape, arm->links()[1].collision[0].shape);
  EXPECT_TRUE(arm->warnings().empty()) << arm->warnings().front();
}

TEST(ArmModelUrdf, PrimitivesLimitsAndContinuousJoints) {
  const SmallArm small = writeSmallArm(kTwoLinkBody);
  const ArmModelPtr arm = ArmModel::loadUrdf(small.urdf);
  ASSERT_EQ(arm->dof(), 2);
  EXPECT_EQ(arm->toolLink(), "l2");  // default: the end of the longest chain
  EXPECT_EQ(arm->joints()[0].lower, -1.0);
  EXPECT_EQ(arm->joints()[0].upper, 2.0);
  EXPECT_EQ(arm->joints()[0].max_velocity, 0.5);
  EXPECT_TRUE(arm->joints()[1].continuous);
  EXPECT_DOUBLE_EQ(arm->joints()[1].lower, -2 * M_PI);
  EXPECT_DOUBLE_EQ(arm->joints()[1].upper, 2 * M_PI);
  const auto box = arm->links()[0].collision.at(0).shape->bounds().sizes();
  EXPECT_TRUE(box.isApprox(Eigen::Vector3d(0.2, 0.2, 0.1), 1e-12));
  // Cylinder along z, length 0.5, placed by its origin.
  const auto& cyl = arm->links()[1].collision.at(0);
  EXPECT_NEAR(cyl.shape->bounds().sizes().z(), 0.5, 1e-12);
  EXPECT_NEAR(cyl.shape->bounds().sizes().x(), 0.1, 1e-3);
  EXPECT_NEAR(cyl.origin.translation().z(), 0.25, 1e-12);
  EXPECT_NEAR(arm->links()[2].collision.at(0).shape->bounds().sizes().maxCoeff(), 0.08, 2e-3);
  // No visual elements and collision present: nothing to warn about.
  EXPECT_TRUE(arm->links()[1].visual.empty());
}

TEST(ArmModelUrdf, MeshPathsRelativePackageFileAndSearchPath) {
  const std::string dir = test::tempDir();
  fs::create_directories(dir + "/pkgs/mypkg/meshes");
  fs::create_directories(dir + "/robot/meshes");
  writeBoxStl(dir + "/pkgs/mypkg/meshes/a.stl", Eigen::Vector3d(1, 2, 3));
  writeBoxStl(dir + "/robot/meshes/b.stl", Eigen::Vector3d(1, 1, 1));
  writeBoxStl(dir + "/c.stl", Eigen::Vector3d(2, 2, 2));
  const std::string urdf = dir + "/robot/arm.urdf";
  writeFile(urdf, R"(<robot name="m">
  <link name="base"><collision><geometry>
    <mesh filename="package://mypkg/meshes/a.stl" scale="0.1 0.1 0.01"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
  <link name="l1">
    <collision><geometry><mesh filename="meshes/b.stl" scale="0.5 0.5 0.5"/></geometry></collision>
    <collision><geometry><mesh filename="file://)" +
                      dir + R"(/c.stl"/></geometry></collision>
    <collision><geometry><mesh filename="meshes/b.stl" scale="0.5 0.5 0.5"/></geometry></collision>
  </link>
</robot>)");
  UrdfOptions options;
  options.package_search_path = {dir + "/nothing-here", dir + "/pkgs"};
  const ArmModelPtr arm = ArmModel::loadUrdf(urdf, options);
  const auto a = arm->links()[0].collision.at(0).shape->bounds().sizes();
  EXPECT_TRUE(a.isApprox(Eigen::Vector3d(0.1, 0.2, 0.03), 1e-9)) << a.transpose();
  const auto& l1 = arm->links()[1].collision;
  ASSERT_EQ(l1.size(), 3u);
  EXPECT_NEAR(l1[0].shape->bounds().sizes().x(), 0.5, 1e-9);
  EXPECT_NEAR(l1[1].shape->bounds().sizes().x(), 2.0, 1e-9);
  // The same file at the same scale is loaded once and shared.
  EXPECT_EQ(l1[0].shape, l1[2].shape);

  // The package map wins over the search path.
  fs::create_directories(dir + "/other/meshes");
  writeBoxStl(dir + "/other/meshes/a.stl", Eigen::Vector3d(5, 5, 5));
  options.packages["mypkg"] = dir + "/other";
  const ArmModelPtr mapped = ArmModel::loadUrdf(urdf, options);
  EXPECT_NEAR(mapped->links()[0].collision.at(0).shape->bounds().sizes().x(), 0.5, 1e-9);

  // Without loading meshes the kinematics are still there.
  options.load_meshes = false;
  const ArmModelPtr bare = ArmModel::loadUrdf(urdf, options);
  EXPECT_EQ(bare->dof(), 1);
  EXPECT_TRUE(bare->links()[0].collision.empty());
}

TEST(ArmModelUrdf, MimicJointsAndOffChainJointsAreWarnedAbout) {
  const SmallArm small = writeSmallArm(std::string(kTwoLinkBody) + R"(
  <joint name="finger_a" type="prismatic"><parent link="l2"/><child link="fa"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="0.04" velocity="1" effort="1"/></joint>
  <link name="fa"><collision><geometry><box size="0.01 0.01 0.05"/></geometry></collision></link>
  <joint name="finger_b" type="prismatic"><parent link="l2"/><child link="fb"/>
    <axis xyz="-1 0 0"/><limit lower="0" upper="0.04" velocity="1" effort="1"/>
    <mimic joint="finger_a"/></joint>
  <link name="fb"/>
  <joint name="flange" type="fixed"><parent link="l2"/><child link="tool"/>
    <origin xyz="0 0 0.1" rpy="0 1.5707963267948966 0"/></joint>
  <link name="tool"><collision><origin xyz="0 0 0.01"/>
    <geometry><box size="0.02 0.02 0.02"/></geometry></collision></link>
)");
  UrdfOptions options;
  options.tool_link = "tool";
  const ArmModelPtr arm = ArmModel::loadUrdf(small.urdf, options);
  EXPECT_EQ(arm->dof(), 2);
  EXPECT_TRUE(anyWarningContains(*arm, "mimic", "finger_b"));
  EXPECT_TRUE(anyWarningContains(*arm, "not part of the arm model", "fa (beyond prismatic"));
  EXPECT_EQ(arm->linkIndex("fa"), -1);
  EXPECT_EQ(arm->linkIndex("tool"), 2);
  // The tool's box sits 0.1 along z then 0.01 along the tool's z (= l2's x).
  const auto& last = arm->links()[2].collision;
  ASSERT_EQ(last.size(), 2u);
  EXPECT_TRUE(last[1].origin.translation().isApprox(Eigen::Vector3d(0.01, 0, 0.1), 1e-12));
  EXPECT_EQ(arm->jointIndex("j2"), 1);
  EXPECT_EQ(arm->jointIndex("finger_a"), -1);
}

// ---- bad input: one test each ----

TEST(ArmModelBadInput, UrdfThatDoesNotParse) {
  const std::string dir = test::tempDir();
  writeFile(dir + "/broken.urdf", "<robot name=\"x\"><link name=\"a\"></robot>");
  const std::string message = inputErrorOf([&] { ArmModel::loadUrdf(dir + "/broken.urdf"); });
  EXPECT_NE(message.find(dir + "/broken.urdf"), std::string::npos) << message;
  EXPECT_NE(message.find("does not parse"), std::string::npos) << message;

  const std::string missing = inputErrorOf([&] { ArmModel::loadUrdf(dir + "/absent.urdf"); });
  EXPECT_NE(missing.find("absent.urdf"), std::string::npos) << missing;
  EXPECT_NE(missing.find("not found"), std::string::npos) << missing;
}

TEST(ArmModelBadInput, MissingMeshNamesThePath) {
  const SmallArm small = writeSmallArm(R"(
  <link name="base"><collision><geometry><mesh filename="meshes/nowhere.stl"/></geometry>
  </collision></link>)");
  const std::string message = inputErrorOf([&] { ArmModel::loadUrdf(small.urdf); });
  EXPECT_NE(message.find(small.dir + "/meshes/nowhere.stl"), std::string::npos) << message;
  EXPECT_NE(message.find("link 'base'"), std::string::npos) << message;
  EXPECT_NE(message.find(small.urdf), std::string::npos) << message;
}

TEST(ArmModelBadInput, UnknownPackageNamesTheUriAndTheLink) {
  const SmallArm small = writeSmallArm(R"(
  <link name="base"><visual><geometry><mesh filename="package://ghost/m.stl"/></geometry>
  </visual></link>)");
  const std::string message = inputErrorOf([&] { ArmModel::loadUrdf(small.urdf); });
  EXPECT_NE(message.find("package://ghost/m.stl"), std::string::npos) << message;
  EXPECT_NE(message.find("link 'base'"), std::string::npos) << message;
}

TEST(ArmModelBadInput, UnknownToolLinkNamesFileAndLink) {
  const SmallArm small = writeSmallArm(kTwoLinkBody);
  UrdfOptions options;
  options.tool_link = "gripper_tip";
  const std::string message = inputErrorOf([&] { ArmModel::loadUrdf(small.urdf, options); });
  EXPECT_NE(message.find(small.urdf), std::string::npos) << message;
  EXPECT_NE(message.find("tool_link"), std::string::npos) << message;
  EXPECT_NE(message.find("gripper_tip"), std::string::npos) << message;
}

TEST(ArmModelBadInput, PrismaticJointOnTheChain) {
  const SmallArm small = writeSmallArm(R"(
  <link name="base"/>
  <joint name="slide" type="prismatic"><parent link="base"/><child link="l1"/>
    <limit lower="0" upper="1" velocity="1" effort="1"/></joint>
  <link name="l1"/>)");
  UrdfOptions options;
  options.tool_link = "l1";
  const std::string message = inputErrorOf([&] { ArmModel::loadUrdf(small.urdf, options); });
  EXPECT_NE(message.find("joint 'slide'"), std::string::npos) << message;
  EXPECT_NE(message.find("prismatic"), std::string::npos) << message;
}

TEST(ArmModelBadInput, MalformedSrdf) {
  const SmallArm small = writeSmallArm(kTwoLinkBody);
  writeFile(small.dir + "/bad.srdf", "<robot><disable_collisions link1=\"base\"/></robot>");
  UrdfOptions options;
  options.srdf = small.dir + "/bad.srdf";
  const std::string message = inputErrorOf([&] { ArmModel::loadUrdf(small.urdf, options); });
  EXPECT_NE(message.find("bad.srdf"), std::string::npos) << message;
  EXPECT_NE(message.find("link2"), std::string::npos) << message;

  writeFile(small.dir + "/broken.srdf", "<robot><disable_collisions link1=\"a\" </robot>");
  options.srdf = small.dir + "/broken.srdf";
  const std::string broken = inputErrorOf([&] { ArmModel::loadUrdf(small.urdf, options); });
  EXPECT_NE(broken.find("does not parse"), std::string::npos) << broken;
}

TEST(ArmModelBadInput, JointVectorOfWrongLengthOrNaN) {
  const SmallArm small = writeSmallArm(kTwoLinkBody);
  const ArmModelPtr arm = ArmModel::loadUrdf(small.urdf);
  const Eigen::VectorXd three = Eigen::VectorXd::Zero(3);
  Eigen::VectorXd nan_q = Eigen::VectorXd::Zero(2);
  nan_q[1] = std::nan("");
  EXPECT_FALSE(arm->withinLimits(three));
  EXPECT_FALSE(arm->withinLimits(nan_q));
  EXPECT_TRUE(arm->withinLimits(Eigen::VectorXd::Zero(2)));
  for (const Eigen::VectorXd& q : {three, nan_q}) {
    for (const std::string& message :
         {inputErrorOf([&] { arm->toolPose(q); }), inputErrorOf([&] { arm->linkPoses(q); }),
          inputErrorOf([&] { arm->jacobian(q); })}) {
      EXPECT_EQ(message.rfind("q: ", 0), 0u) << message;
    }
  }
  EXPECT_NE(inputErrorOf([&] { arm->toolPose(three); }).find("got 3"), std::string::npos);
  EXPECT_NE(inputErrorOf([&] { arm->toolPose(nan_q); }).find("q[1]"), std::string::npos);
}

}  // namespace
}  // namespace handey
