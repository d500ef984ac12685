// The gripper model (core/robot/gripper.hpp); here because the collision world is its main
// user and its tests folder is this one.
#include "core/robot/gripper.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "core/common/error.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

// The sizes of models/README.md ("The gripper").
GripperSpec figure1Spec() {
  GripperSpec spec;
  spec.force_sensor = Eigen::Vector3d(0.06, 0.06, 0.03);
  spec.cross_piece = Eigen::Vector3d(0.03, 0.12, 0.02);
  spec.finger = Eigen::Vector3d(0.02, 0.012, 0.06);
  spec.opening_min = 0.0;
  spec.opening_max = 0.08;
  spec.grip_depth = 0.02;
  return spec;
}

double minZ(const GripperBox& b) { return b.pose.translation().z() - 0.5 * b.size.z(); }
double maxZ(const GripperBox& b) { return b.pose.translation().z() + 0.5 * b.size.z(); }

TEST(Gripper, BoxesAreStackedAlongTheApproachAndFingersFaceEachOther) {
  const Gripper gripper(figure1Spec());
  const auto boxes = gripper.boxes(0.05);
  EXPECT_EQ(boxes[Gripper::kForceSensor].name, "gripper/force_sensor");
  EXPECT_EQ(boxes[Gripper::kCrossPiece].name, "gripper/cross_piece");
  EXPECT_EQ(boxes[Gripper::kFingerLeft].name, "gripper/finger_left");
  EXPECT_EQ(boxes[Gripper::kFingerRight].name, "gripper/finger_right");
  // Force sensor on the flange, then the cross-piece, then the fingers.
  EXPECT_NEAR(minZ(boxes[Gripper::kForceSensor]), 0.0, 1e-15);
  EXPECT_NEAR(maxZ(boxes[Gripper::kForceSensor]), minZ(boxes[Gripper::kCrossPiece]), 1e-15);
  EXPECT_NEAR(maxZ(boxes[Gripper::kCrossPiece]), minZ(boxes[Gripper::kFingerLeft]), 1e-15);
  EXPECT_NEAR(maxZ(boxes[Gripper::kFingerLeft]), gripper.length(), 1e-15);
  EXPECT_NEAR(gripper.length(), 0.03 + 0.02 + 0.06, 1e-15);
  // Inner faces at +-opening/2, the left finger on +y; everything centred in x.
  const GripperBox& left = boxes[Gripper::kFingerLeft];
  const GripperBox& right = boxes[Gripper::kFingerRight];
  EXPECT_NEAR(left.pose.translation().y() - 0.5 * left.size.y(), 0.025, 1e-15);
  EXPECT_NEAR(right.pose.translation().y() + 0.5 * right.size.y(), -0.025, 1e-15);
  for (const GripperBox& b : boxes) {
    EXPECT_EQ(b.pose.translation().x(), 0.0);
    EXPECT_TRUE(b.pose.linear().isIdentity());
  }
  EXPECT_EQ(left.size, Eigen::Vector3d(0.02, 0.012, 0.06));
}

TEST(Gripper, GripPointIsGripDepthAboveTheFingerTips) {
  GripperSpec spec = figure1Spec();
  const Gripper gripper(spec);
  EXPECT_NEAR(gripper.gripPoint().translation().z(), 0.11 - 0.02, 1e-15);
  EXPECT_NEAR(gripper.gripPoint().translation().head<2>().norm(), 0.0, 1e-15);
  // With a mount pose, the grip point in the tool frame goes through it.
  spec.mount_pose = poseFromXyzRpy(Eigen::Vector3d(0.01, 0.02, 0.03), Eigen::Vector3d(0, 0, 0.5));
  const Gripper mounted(spec);
  EXPECT_TRUE(mounted.gripPointInTool().isApprox(spec.mount_pose * mounted.gripPoint(), 1e-15));
  EXPECT_TRUE(mounted.mountPose().isApprox(spec.mount_pose));
}

TEST(Gripper, TheBundledWorkcellsGripperBuilds) {
  const Scene scene = loadScene(test::modelPath("scenes/figure1.scene.json"));
  const Gripper gripper(scene.gripper);
  EXPECT_NEAR(gripper.gripPoint().translation().z(),
              gripper.fingerTipZ() - scene.gripper.grip_depth, 1e-15);
  EXPECT_GT(gripper.openingMax(), gripper.openingMin());
}

TEST(Gripper, OpeningIsClampedOrValidated) {
  const Gripper gripper(figure1Spec());
  EXPECT_EQ(gripper.clampOpening(0.2), 0.08);
  EXPECT_EQ(gripper.clampOpening(-1.0), 0.08);  // negative: fully open (scene convention)
  EXPECT_EQ(gripper.clampOpening(0.03), 0.03);
  EXPECT_TRUE(gripper.boxes(0.2)[Gripper::kFingerLeft].pose.isApprox(
      gripper.boxes(0.08)[Gripper::kFingerLeft].pose));
  EXPECT_THROW(gripper.clampOpening(std::nan("")), InputError);
  EXPECT_EQ(gripper.validatedOpening(0.08 + 1e-12), 0.08);
  try {
    gripper.validatedOpening(0.2, "--gripper");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "--gripper");
    EXPECT_NE(std::string(e.what()).find("0.2"), std::string::npos);
  }
  EXPECT_THROW(gripper.validatedOpening(INFINITY), InputError);
}

TEST(Gripper, BadSpecsNameTheField) {
  auto fieldOf = [](const GripperSpec& spec) {
    try {
      Gripper g(spec);
    } catch (const InputError& e) {
      return e.field();
    }
    return std::string("no error");
  };
  GripperSpec spec;
  spec.finger.y() = -0.01;
  EXPECT_EQ(fieldOf(spec), "gripper.finger[1]");
  spec = GripperSpec{};
  spec.opening_min = 0.1;
  EXPECT_EQ(fieldOf(spec), "gripper.opening");
  spec = GripperSpec{};
  spec.grip_depth = 1.0;
  EXPECT_EQ(fieldOf(spec), "gripper.grip_depth");
  spec = GripperSpec{};
  spec.mount_pose.translation().x() = std::nan("");
  EXPECT_EQ(fieldOf(spec), "gripper.mount_pose");
  spec = GripperSpec{};
  spec.force_sensor.z() = INFINITY;
  EXPECT_EQ(fieldOf(spec), "gripper.force_sensor[2]");
  EXPECT_EQ(fieldOf(GripperSpec{}), "no error");
}

}  // namespace
}  // namespace handey
