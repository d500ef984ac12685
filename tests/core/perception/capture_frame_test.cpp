// A world frame built on the support plane of a capture that has none: on a simulated map of
// the Figure-1 cell with its camera pose forgotten, the frame puts the table at z = 0 with z
// up, the camera at its true height above the table, and the parts inside the V-area; a map
// with no plane (points scattered in a cube) and an empty table are refused with the reason.
// On the real milk-carton capture the frame is built where the data is present.

#include "core/perception/capture_frame.hpp"

#include <gtest/gtest.h>

#include <random>

#include "core/perception/depth_io.hpp"
#include "core/perception/range_finder_sim.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

// The map as another program would save it: the same depths, the camera at the origin.
DepthMap forgetPose(DepthMap map) {
  map.setCameraPose(Pose::Identity());
  return map;
}

TEST(CaptureFrame, TheTableBecomesZZeroAndThePartsLieInTheVArea) {
  const Scene scene = loadScene(test::modelPath("scenes/figure1.scene.json"));
  RangeSimOptions sim;
  sim.seed = 5;
  const DepthMap truth_map =
      renderDepth(scene, CameraModel::fromRangeFinder(scene.range_finder), sim);
  const DepthMap lost = forgetPose(truth_map);
  EXPECT_TRUE(lost.camera().pose.isApprox(Pose::Identity(), 1e-12));

  const CaptureFrame frame = frameFromSupport(lost);
  ASSERT_TRUE(frame.found) << frame.reason;
  EXPECT_LT(frame.plane.rms, 0.003);
  const DepthMap placed = inCaptureFrame(lost, frame);
  // The table's top is z = 0 in the scene: the camera is as high above it here as there, and
  // looks down as it does there.
  const Pose& camera = placed.camera().pose;
  const Pose& real = truth_map.camera().pose;
  EXPECT_NEAR(camera.translation().z(), real.translation().z(), 0.003);
  EXPECT_NEAR(camera.linear().col(2).z(), real.linear().col(2).z(), 0.01);
  // Every pixel of the table lies on z = 0 in the new frame.
  double worst = 0.0;
  for (int i : frame.plane.inliers) {
    const int u = i % placed.width(), v = i / placed.width();
    worst = std::max(worst, std::abs(placed.pointWorld(u, v).z()));
  }
  EXPECT_LT(worst, 0.015);
  // The parts, carried into the new frame by the same rigid motion, lie in the V-area.
  const Pose scene_to_frame = camera * real.inverse();
  for (const char* part : {"A", "B"}) {
    const Body& body = scene.body(part);
    const Eigen::Vector3d c = scene_to_frame * (body.pose * body.geometry->bounds().center());
    EXPECT_TRUE(frame.v_area.contains(c))
        << part << " at " << c.transpose() << " not in " << frame.v_area.min.transpose() << " .. "
        << frame.v_area.max.transpose();
  }
  EXPECT_EQ(frame.v_area.min.z(), 0.0);
  EXPECT_GT(frame.object_points, 1000);
}

TEST(CaptureFrame, NoPlaneAndNothingOnItAreRefusedWithTheReason) {
  CameraModel camera;
  camera.width = 64;
  camera.height = 48;
  camera.fx = camera.fy = 60.0;
  camera.cx = 31.5;
  camera.cy = 23.5;
  // Depths scattered between 0.5 and 2.5 m: no plane holds a tenth of them.
  DepthMap scattered(camera);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> depth(0.5f, 2.5f);
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) scattered.at(u, v) = depth(rng);
  const CaptureFrame none = frameFromSupport(scattered);
  EXPECT_FALSE(none.found);
  EXPECT_NE(none.reason.find("no support plane"), std::string::npos) << none.reason;
  // A bare wall 1 m ahead: a plane, with nothing standing on it.
  DepthMap wall(camera);
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) wall.at(u, v) = 1.0f;
  const CaptureFrame bare = frameFromSupport(wall);
  EXPECT_FALSE(bare.found);
  EXPECT_NE(bare.reason.find("nothing stands"), std::string::npos) << bare.reason;
  const CaptureFrame empty = frameFromSupport(DepthMap(camera));
  EXPECT_FALSE(empty.found);
}

TEST(CaptureFrame, TheRealMilkCaptureGetsATableFrame) {
  HANDEY_SHARED_DATA_OR_SKIP(path, "depth/pcl_milk/milk_cartoon_all_small_clorox.pcd");
  const DepthMap map = readPcd(path);
  const CaptureFrame frame = frameFromSupport(map);
  ASSERT_TRUE(frame.found) << frame.reason;
  const DepthMap placed = inCaptureFrame(map, frame);
  // A Kinect on a tripod looking down at a table: well above it, looking down.
  EXPECT_GT(placed.camera().pose.translation().z(), 0.2);
  EXPECT_LT(placed.camera().pose.translation().z(), 1.5);
  EXPECT_LT(placed.camera().pose.linear().col(2).z(), -0.2);
  EXPECT_LT(frame.plane.rms, 0.006);
}

}  // namespace
}  // namespace handey
