// The world model: bodies, frames, expressing poses, affix/unfix.

#include "core/world/scene.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "core/common/error.hpp"

namespace handey {
namespace {

Body boxBody(const std::string& name, BodyRole role, const Pose& pose) {
  Body b;
  b.name = name;
  b.role = role;
  b.shape.kind = Shape::Kind::Box;
  b.shape.box = Eigen::Vector3d(0.1, 0.2, 0.3);
  b.pose = pose;
  return b;
}

Pose xyzRpy(double x, double y, double z, double roll, double pitch, double yaw) {
  return poseFromXyzRpy(Eigen::Vector3d(x, y, z), Eigen::Vector3d(roll, pitch, yaw));
}

double poseError(const Pose& a, const Pose& b) {
  return (a.matrix() - b.matrix()).cwiseAbs().maxCoeff();
}

TEST(Scene, AddBodyRejectsEmptyAndTakenNames) {
  Scene s;
  const Body& table = s.addBody(boxBody("table", BodyRole::Obstacle, Pose::Identity()));
  ASSERT_TRUE(table.geometry) << "box geometry is built when absent";
  EXPECT_EQ(s.bodies().size(), 1u);
  EXPECT_THROW(s.addBody(boxBody("table", BodyRole::Part, Pose::Identity())), InputError);
  EXPECT_THROW(s.addBody(boxBody("", BodyRole::Part, Pose::Identity())), InputError);
  EXPECT_THROW(s.addBody(boxBody("world", BodyRole::Part, Pose::Identity())), InputError);
  s.addFrame({"corner", "table", Pose::Identity()});
  EXPECT_THROW(s.addBody(boxBody("corner", BodyRole::Part, Pose::Identity())), InputError);
  Pose nan_pose = Pose::Identity();
  nan_pose.translation().x() = std::nan("");
  EXPECT_THROW(s.addBody(boxBody("b", BodyRole::Part, nan_pose)), InputError);
  EXPECT_EQ(s.bodies().size(), 1u);
  EXPECT_EQ(s.body("table").name, "table");
  EXPECT_EQ(s.findBody("nope"), nullptr);
  try {
    s.body("nope");
    FAIL() << "no error for an unknown body";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown body 'nope'"), std::string::npos);
  }
}

TEST(Scene, AddFrameChecksNameAndParent) {
  Scene s;
  s.addBody(boxBody("a", BodyRole::Part, Pose::Identity()));
  EXPECT_THROW(s.addFrame({"f", "ghost", Pose::Identity()}), InputError);
  EXPECT_THROW(s.addFrame({"a", "world", Pose::Identity()}), InputError);
  EXPECT_THROW(s.addFrame({"world", "world", Pose::Identity()}), InputError);
  s.addFrame({"f", "a", Pose::Identity()});
  EXPECT_THROW(s.addFrame({"f", "world", Pose::Identity()}), InputError);
  s.addFrame({"g", "f", Pose::Identity()});  // a frame on a frame
  EXPECT_EQ(s.frames().size(), 2u);
}

TEST(Scene, PoseOfAndExpressWithFramesOnBodies) {
  Scene s;
  const Pose body_pose = xyzRpy(1.0, 2.0, 0.5, 0.0, 0.0, M_PI / 2);
  s.addBody(boxBody("fixture", BodyRole::Obstacle, body_pose));
  const Pose corner_in_body = xyzRpy(0.1, 0.0, 0.0, 0.0, 0.0, 0.0);
  s.addFrame({"corner", "fixture", corner_in_body});
  s.addFrame({"tip", "corner", xyzRpy(0.0, 0.0, 0.2, M_PI, 0.0, 0.0)});
  s.addFrame({"station", "world", xyzRpy(-1, 0, 0, 0, 0, 0)});

  EXPECT_LE(poseError(s.poseOf("world"), Pose::Identity()), 0.0);
  EXPECT_LE(poseError(s.poseOf("fixture"), body_pose), 0.0);
  // Body turned 90 degrees about z: its x axis is the world's y.
  EXPECT_TRUE(s.poseOf("corner").translation().isApprox(Eigen::Vector3d(1.0, 2.1, 0.5), 1e-12));
  EXPECT_TRUE(s.poseOf("tip").translation().isApprox(Eigen::Vector3d(1.0, 2.1, 0.7), 1e-12));
  EXPECT_THROW(s.poseOf("nowhere"), InputError);

  // A world pose expressed in a frame and mapped back is the same pose.
  const Pose p = xyzRpy(0.3, -0.2, 1.1, 0.2, -0.4, 0.9);
  for (const char* frame : {"world", "fixture", "corner", "tip", "station"}) {
    EXPECT_LE(poseError(s.poseOf(frame) * s.express(p, frame), p), 1e-12) << frame;
  }
  // The corner expressed in its body is the frame's own offset.
  EXPECT_LE(poseError(s.express(s.poseOf("corner"), "fixture"), corner_in_body), 1e-12);

  // Frames move with their body.
  const Pose moved = xyzRpy(0, 0, 0, 0, 0, 0);
  s.setPose("fixture", moved);
  EXPECT_TRUE(s.poseOf("corner").translation().isApprox(Eigen::Vector3d(0.1, 0, 0), 1e-12));
}

TEST(Scene, RemoveBodyTakesItsFramesAlong) {
  Scene s;
  s.addBody(boxBody("a", BodyRole::Part, Pose::Identity()));
  s.addBody(boxBody("b", BodyRole::Obstacle, Pose::Identity()));
  s.addFrame({"fa", "a", Pose::Identity()});
  s.addFrame({"fa2", "fa", Pose::Identity()});
  s.addFrame({"fb", "b", Pose::Identity()});
  s.affix("a");
  s.removeBody("a");
  EXPECT_EQ(s.findBody("a"), nullptr);
  ASSERT_EQ(s.frames().size(), 1u);
  EXPECT_EQ(s.frames()[0].name, "fb");
  EXPECT_FALSE(s.held().has_value());
  EXPECT_THROW(s.removeBody("a"), InputError);
}

TEST(Scene, SetPoseRejectsNonFiniteAndAffixed) {
  Scene s;
  s.addBody(boxBody("a", BodyRole::Part, Pose::Identity()));
  Pose bad = Pose::Identity();
  bad.translation().y() = INFINITY;
  EXPECT_THROW(s.setPose("a", bad), InputError);
  EXPECT_THROW(s.setPose("ghost", Pose::Identity()), InputError);
  const Pose p = xyzRpy(1, 2, 3, 0, 0, 0);
  s.setPose("a", p);
  EXPECT_LE(poseError(s.body("a").pose, p), 0.0);
  s.affix("a");
  EXPECT_THROW(s.setPose("a", Pose::Identity()), InputError);
  EXPECT_THROW(s.setToolPose(bad), InputError);
}

TEST(Scene, AffixedPartFollowsTheToolAndStaysAfterUnfix) {
  Scene s;
  s.addBody(boxBody("part", BodyRole::Part, xyzRpy(0.5, 0.1, 0.02, 0, 0, 0.3)));
  s.addBody(boxBody("other", BodyRole::Part, xyzRpy(0.7, 0.1, 0.02, 0, 0, 0)));
  s.setToolPose(xyzRpy(0.5, 0.1, 0.2, M_PI, 0, 0));
  const Pose part_in_tool = s.toolPose().inverse() * s.body("part").pose;
  s.affix("part");
  ASSERT_EQ(s.held(), std::optional<std::string>("part"));
  EXPECT_LE(poseError(s.heldInTool(), part_in_tool), 1e-15);

  const Pose tools[] = {xyzRpy(0.2, -0.3, 0.6, M_PI, 0.2, 1.0),
                        xyzRpy(-0.4, 0.4, 0.3, 2.0, 0.1, -1), xyzRpy(0.0, 0.6, 0.9, 0.0, 0.0, 0.0)};
  for (const Pose& tool : tools) {
    s.setToolPose(tool);
    // The part keeps its pose relative to the tool ...
    EXPECT_LE(poseError(s.toolPose().inverse() * s.body("part").pose, part_in_tool), 1e-12);
    // ... and really moved in the world.
    EXPECT_LE(poseError(s.body("part").pose, tool * part_in_tool), 1e-15);
  }
  // The other part is not carried along.
  EXPECT_TRUE(s.body("other").pose.translation().isApprox(Eigen::Vector3d(0.7, 0.1, 0.02)));

  // A second part while holding one, or something that is not a part, is refused.
  EXPECT_THROW(s.affix("other"), InputError);
  s.addBody(boxBody("table", BodyRole::Obstacle, Pose::Identity()));
  s.addBody(boxBody("junk", BodyRole::Clutter, Pose::Identity()));
  EXPECT_THROW(s.unfix("other"), InputError);

  const Pose released = s.body("part").pose;
  s.unfix("part");
  EXPECT_FALSE(s.held().has_value());
  s.setToolPose(xyzRpy(1, 1, 1, 0, 0, 0));
  EXPECT_LE(poseError(s.body("part").pose, released), 0.0) << "stays put after unfix";
  EXPECT_THROW(s.unfix("part"), InputError);
  EXPECT_THROW(s.affix("table"), InputError);
  EXPECT_THROW(s.affix("junk"), InputError);
  s.setPose("part", Pose::Identity());  // movable again
}

TEST(Scene, AffixAtKeepsThePartAndPlacesTheTool) {
  Scene s;
  const Pose part_world = xyzRpy(0.4, 0.2, 0.1, 0, 0, 0.5);
  s.addBody(boxBody("part", BodyRole::Part, part_world));
  const Pose grasp = xyzRpy(0, 0, 0.05, M_PI, 0, 0);
  s.affixAt("part", grasp);
  EXPECT_LE(poseError(s.body("part").pose, part_world), 0.0);
  EXPECT_LE(poseError(s.toolPose() * grasp, part_world), 1e-15);
}

TEST(Scene, ResolvePath) {
  Scene s;
  s.base_dir = "/data/cell";
  s.robot.packages["arm"] = "/opt/arm_pkg";
  EXPECT_EQ(s.resolvePath("meshes/a.stl"), "/data/cell/meshes/a.stl");
  EXPECT_EQ(s.resolvePath("../robots/x.urdf"), "/data/robots/x.urdf");
  EXPECT_EQ(s.resolvePath("/abs/./b.stl"), "/abs/b.stl");
  EXPECT_EQ(s.resolvePath("package://arm/urdf/arm.urdf"), "/opt/arm_pkg/urdf/arm.urdf");
  EXPECT_THROW(s.resolvePath("package://nope/x"), InputError);
  EXPECT_EQ(s.resolvePath(""), "");
}

TEST(Scene, ApproxEqualSaysWhatDiffers) {
  Scene a;
  a.addBody(boxBody("a", BodyRole::Part, Pose::Identity()));
  Scene b = a;
  std::string why;
  EXPECT_TRUE(approxEqual(a, b, 1e-9, &why)) << why;
  b.setPose("a", xyzRpy(0, 0, 1e-6, 0, 0, 0));
  EXPECT_FALSE(approxEqual(a, b, 1e-9, &why));
  EXPECT_NE(why.find("bodies[0].pose"), std::string::npos) << why;
  EXPECT_TRUE(approxEqual(a, b, 1e-5));
  b = a;
  b.range_finder.fx += 1;
  EXPECT_FALSE(approxEqual(a, b, 1e-9, &why));
  EXPECT_NE(why.find("range_finder.fx"), std::string::npos) << why;
  b = a;
  b.addFrame({"f", "a", Pose::Identity()});
  EXPECT_FALSE(approxEqual(a, b, 1e-9, &why));
}

TEST(Scene, RoleNames) {
  for (BodyRole r : {BodyRole::Obstacle, BodyRole::Part, BodyRole::Clutter}) {
    EXPECT_EQ(bodyRoleFromString(toString(r)), r);
  }
  EXPECT_FALSE(bodyRoleFromString("Part").has_value());
  EXPECT_FALSE(bodyRoleFromString("fixture").has_value());
}

}  // namespace
}  // namespace handey
